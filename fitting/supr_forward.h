// The SUPR / SUPR-Foot forward pass M(theta, beta, trans), exactly as the reference
// (SUPR-FORMAT.md, "Forward pass", steps 1-8):
//   v_shaped = T + S beta;  J = J_regressor [vec(v_shaped); 1];
//   per joint q_j = (cos(a/2), sin(a/2) n), a = |theta_j + 1e-8 (1,1,1)|, n = theta_j / a;
//   features f_j = (sin(a/2) n, cos(a/2) - 1) (scalar last, minus identity, root included);
//   v_posed = v_shaped + P f (+ optional rest-pose offsets D, the deformation network's
//   m ⊙ B_F of paper Eq. 6);  G_i = G_parent(i) [R_i | J_i - J_parent(i)];
//   v = sum_i w_vi [R_i^g | t_i^g - R_i^g J_i] v_posed + trans;  joints = t_i^g + trans.
// Everything stays in the model's own frame (SMPL-X: y up, z forward); WorldFromModelRotation
// (supr_model.h) maps it to the world's z-up frame.
//
// Two implementations of the same formulas:
//  - SuprForward<T>: templated on the scalar, for Ceres autodiff (jets for pose, shape and
//    translation); dense, allocates its output. Plain double works too.
//  - SuprEvaluator: the fast double path. Precomputes once the sparse structure of posedirs
//    and weights and the regressor applied to the shape space; Evaluate() allocates nothing
//    once the caller-owned workspace and output have their size; EvaluateBatch() runs many
//    frames in parallel (core/parallel.h).
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "core/error.h"
#include "fitting/supr_model.h"

namespace footscan {

template <typename T>
using SuprPoints = Eigen::Matrix<T, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Result of one forward pass, in the model's frame (metres).
template <typename T>
struct SuprOutputT {
  SuprPoints<T> vertices;     // V x 3 posed, skinned vertices + trans
  SuprPoints<T> joints;       // J x 3 posed joints (translation of G_i) + trans
  SuprPoints<T> v_shaped;     // V x 3 template + shape blend shapes (step 1)
  SuprPoints<T> v_posed;      // V x 3 v_shaped + pose correctives, rest pose (step 5)
  SuprPoints<T> rest_joints;  // J x 3 joints regressed from v_shaped (step 2)
  // J global joint transforms G_i = [R_i^g | t_i^g] (step 6), model frame without trans.
  std::vector<Eigen::Matrix<T, 3, 4>> joint_transforms;
};
using SuprOutput = SuprOutputT<double>;

// Parameters of one frame for the double paths.
struct SuprParams {
  Eigen::VectorXd pose;   // 3J axis-angle vectors (radians), joint-major, root first
  Eigen::VectorXd betas;  // nb <= B leading shape coefficients (the rest are zero)
  Eigen::Vector3d trans = Eigen::Vector3d::Zero();  // metres, added after skinning
  // Empty, or V x 3 offsets (metres, model rest-pose frame) added to v_posed before skinning
  // (the deformation network's output, paper Eq. 6).
  VertexMatrix rest_offsets;

  // Rest pose, mean shape (num_betas zeros), no translation.
  static SuprParams Zero(const SuprModel& model, int num_betas = 0);
};

// Step 3-4 for one joint: rotation matrix (row-major 3x3, `rotation[3*r+c]`) and the four
// quaternion features (x, y, z, w - 1) of the axis-angle vector theta[0..2].
template <typename T>
void SuprJointRotation(const T* theta, T* rotation, T* features) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T x = theta[0] + T(1e-8), y = theta[1] + T(1e-8), z = theta[2] + T(1e-8);
  const T angle = sqrt(x * x + y * y + z * z);
  const T nx = theta[0] / angle, ny = theta[1] / angle, nz = theta[2] / angle;
  const T s = sin(angle / T(2.0)), c = cos(angle / T(2.0));
  features[0] = s * nx;
  features[1] = s * ny;
  features[2] = s * nz;
  features[3] = c - T(1.0);
  // |n| = |theta| / angle differs from 1 by about 1e-8; like the reference (quat2mat), the
  // rotation is that of the normalized quaternion (c, s n).
  const T norm = sqrt(c * c + s * s * (nx * nx + ny * ny + nz * nz));
  const T qw = c / norm, qx = s * nx / norm, qy = s * ny / norm, qz = s * nz / norm;
  rotation[0] = T(1.0) - T(2.0) * (qy * qy + qz * qz);
  rotation[1] = T(2.0) * (qx * qy - qz * qw);
  rotation[2] = T(2.0) * (qx * qz + qy * qw);
  rotation[3] = T(2.0) * (qx * qy + qz * qw);
  rotation[4] = T(1.0) - T(2.0) * (qx * qx + qz * qz);
  rotation[5] = T(2.0) * (qy * qz - qx * qw);
  rotation[6] = T(2.0) * (qx * qz - qy * qw);
  rotation[7] = T(2.0) * (qy * qz + qx * qw);
  rotation[8] = T(1.0) - T(2.0) * (qx * qx + qy * qy);
}

// The templated forward pass: pose has 3J entries, betas nb <= B, trans 3 (or empty for
// none), rest_offsets null or V x 3 (constants added to v_posed). Throws InvalidArgument for
// wrong sizes.
template <typename T>
SuprOutputT<T> SuprForward(const SuprModel& model, std::span<const T> pose,
                           std::span<const T> betas, std::span<const T> trans,
                           const VertexMatrix* rest_offsets = nullptr);

// Convenience for double parameters.
SuprOutput SuprForward(const SuprModel& model, const SuprParams& params);

// Options of the fast path.
struct SuprEvaluatorOptions {
  // posedirs / weights entries with |value| <= this are dropped from the sparse structures
  // (0: exact zeros only, the result equals the dense formula up to rounding).
  double sparsity_threshold = 0.0;
  // Reuse v_shaped and the rest joints when betas equal the previous call's (same workspace).
  bool cache_shape = true;
};

// Caller-owned scratch of SuprEvaluator::Evaluate, one per thread.
struct SuprWorkspace {
  Eigen::VectorXd features;                          // 4J quaternion features
  std::vector<Eigen::Matrix3d> rotations;            // J local rotations
  std::vector<Eigen::Matrix<double, 3, 4>> skinning;  // J matrices A_i (step 7)
  // The shape cache: v_shaped (3V) and the rest joints (3J) of cached_betas.
  Eigen::VectorXd v_shaped;
  Eigen::VectorXd rest_joints;
  Eigen::VectorXd cached_betas;
  int cached_num_betas = -1;
  bool shape_valid = false;
};

// Counts that describe the precomputed sparse structures.
struct SuprEvaluatorStats {
  int num_vertices = 0;
  int num_joints = 0;
  int num_shape_coeffs = 0;
  long posedirs_nonzeros = 0;  // entries kept of 3V x 4J (whole 3 x 4 vertex-joint blocks)
  long weights_nonzeros = 0;   // entries kept of V x J
  int max_joints_per_vertex = 0;
};

// The fast double forward pass. Copies what it needs from the model at construction (the
// model may go away afterwards); thread-safe const methods.
class SuprEvaluator {
 public:
  explicit SuprEvaluator(const SuprModel& model, const SuprEvaluatorOptions& options = {});

  // One frame. Resizes workspace and output on first use only; afterwards no allocation.
  void Evaluate(const SuprParams& params, SuprWorkspace& workspace, SuprOutput& output) const;
  // Allocating convenience.
  SuprOutput Evaluate(const SuprParams& params) const;
  // Many frames in parallel; outputs is resized to frames.size() (existing entries reused).
  void EvaluateBatch(std::span<const SuprParams> frames, std::vector<SuprOutput>& outputs) const;

  int num_vertices() const { return num_vertices_; }
  int num_joints() const { return static_cast<int>(parents_.size()); }
  int num_shape_coeffs() const { return static_cast<int>(shapedirs_.cols()); }
  const SuprEvaluatorStats& stats() const { return stats_; }

 private:
  void ComputeShape(const Eigen::VectorXd& betas, SuprWorkspace& workspace) const;
  void CheckParams(const SuprParams& params) const;

  SuprEvaluatorOptions options_;
  int num_vertices_ = 0;
  std::vector<int> parents_;
  Eigen::VectorXd v_template_;  // 3V
  Eigen::MatrixXd shapedirs_;   // 3V x B
  Eigen::VectorXd joints_template_;   // 3J: J_regressor [vec(T); 1]
  Eigen::MatrixXd joints_shapedirs_;  // 3J x B: J_regressor[:, :3V] S
  // posedirs by vertex: CSR over joints; a kept (vertex, joint) block holds the 3 x 4 values
  // (axis-major) that the joint's four features move the vertex by.
  std::vector<int> pose_block_start_;
  std::vector<int> pose_block_joint_;
  std::vector<double> pose_block_val_;
  // weights by vertex: CSR over the joints.
  std::vector<int> weight_row_start_;
  std::vector<int> weight_joint_;
  std::vector<double> weight_val_;
  SuprEvaluatorStats stats_;
};

// ---------------------------------------------------------------------------------------
// Implementation of the templated forward pass (header-only so any scalar type works).

template <typename T>
SuprOutputT<T> SuprForward(const SuprModel& model, std::span<const T> pose,
                           std::span<const T> betas, std::span<const T> trans,
                           const VertexMatrix* rest_offsets) {
  const int nv = model.num_vertices(), nj = model.num_joints();
  if (rest_offsets != nullptr && rest_offsets->rows() != nv) {
    throw InvalidArgument("SuprForward: " + std::to_string(rest_offsets->rows()) +
                          " rest offsets for a " + std::to_string(nv) + "-vertex model");
  }
  if (static_cast<int>(pose.size()) != 3 * nj) {
    throw InvalidArgument("SuprForward: pose has " + std::to_string(pose.size()) +
                          " values, the model needs 3 x " + std::to_string(nj) + " joints");
  }
  if (static_cast<int>(betas.size()) > model.num_shape_coeffs()) {
    throw InvalidArgument("SuprForward: " + std::to_string(betas.size()) +
                          " shape coefficients, the model has " +
                          std::to_string(model.num_shape_coeffs()));
  }
  if (!trans.empty() && trans.size() != 3) {
    throw InvalidArgument("SuprForward: trans must have 3 values (or none)");
  }
  const int nb = static_cast<int>(betas.size());
  SuprOutputT<T> out;
  // Step 1: shape blend shapes.
  out.v_shaped.resize(nv, 3);
  for (int r = 0; r < 3 * nv; ++r) {
    T value = T(model.v_template(r / 3, r % 3));
    for (int b = 0; b < nb; ++b) value += model.shapedirs(r, b) * betas[b];
    out.v_shaped(r / 3, r % 3) = value;
  }
  // Step 2: joints regressed from the shaped vertices plus the bias column.
  out.rest_joints.resize(nj, 3);
  for (int k = 0; k < 3 * nj; ++k) {
    T value = T(model.j_regressor(k, 3 * nv));
    for (int c = 0; c < 3 * nv; ++c) {
      const double w = model.j_regressor(k, c);
      if (w != 0.0) value += w * out.v_shaped(c / 3, c % 3);
    }
    out.rest_joints(k / 3, k % 3) = value;
  }
  // Steps 3-4: rotations and quaternion features.
  std::vector<T> rotations(9 * nj), features(4 * nj);
  for (int j = 0; j < nj; ++j) {
    SuprJointRotation(pose.data() + 3 * j, rotations.data() + 9 * j, features.data() + 4 * j);
  }
  // Step 5: pose correctives.
  out.v_posed = out.v_shaped;
  for (int r = 0; r < 3 * nv; ++r) {
    T value = T(0.0);
    for (int c = 0; c < 4 * nj; ++c) {
      const double p = model.posedirs(r, c);
      if (p != 0.0) value += p * features[c];
    }
    if (rest_offsets != nullptr) value += (*rest_offsets)(r / 3, r % 3);
    out.v_posed(r / 3, r % 3) += value;
  }
  // Step 6: kinematic chain, G_i = G_parent [R_i | J_i - J_parent].
  out.joint_transforms.resize(nj);
  for (int j = 0; j < nj; ++j) {
    Eigen::Matrix<T, 3, 4> local;
    const int p = model.parents[j];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) local(r, c) = rotations[9 * j + 3 * r + c];
      local(r, 3) = out.rest_joints(j, r) - (p >= 0 ? out.rest_joints(p, r) : T(0.0));
    }
    if (p < 0) {
      out.joint_transforms[j] = local;
      continue;
    }
    const Eigen::Matrix<T, 3, 4>& g = out.joint_transforms[p];
    Eigen::Matrix<T, 3, 4> composed;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        T value = g(r, 0) * local(0, c) + g(r, 1) * local(1, c) + g(r, 2) * local(2, c);
        if (c == 3) value += g(r, 3);
        composed(r, c) = value;
      }
    }
    out.joint_transforms[j] = composed;
  }
  // Step 7: skinning with A_i = [R_i^g | t_i^g - R_i^g J_i], translation after skinning.
  std::vector<Eigen::Matrix<T, 3, 4>> skinning(nj);
  for (int j = 0; j < nj; ++j) {
    const Eigen::Matrix<T, 3, 4>& g = out.joint_transforms[j];
    skinning[j] = g;
    for (int r = 0; r < 3; ++r) {
      skinning[j](r, 3) = g(r, 3) - (g(r, 0) * out.rest_joints(j, 0) +
                                     g(r, 1) * out.rest_joints(j, 1) +
                                     g(r, 2) * out.rest_joints(j, 2));
    }
  }
  out.vertices.resize(nv, 3);
  for (int v = 0; v < nv; ++v) {
    Eigen::Matrix<T, 3, 4> blended = Eigen::Matrix<T, 3, 4>::Constant(T(0.0));
    for (int j = 0; j < nj; ++j) {
      const double w = model.weights(v, j);
      if (w == 0.0) continue;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) blended(r, c) += w * skinning[j](r, c);
      }
    }
    for (int r = 0; r < 3; ++r) {
      out.vertices(v, r) = blended(r, 0) * out.v_posed(v, 0) + blended(r, 1) * out.v_posed(v, 1) +
                           blended(r, 2) * out.v_posed(v, 2) + blended(r, 3) +
                           (trans.empty() ? T(0.0) : trans[r]);
    }
  }
  // Step 8: posed joints.
  out.joints.resize(nj, 3);
  for (int j = 0; j < nj; ++j) {
    for (int r = 0; r < 3; ++r) {
      out.joints(j, r) = out.joint_transforms[j](r, 3) + (trans.empty() ? T(0.0) : trans[r]);
    }
  }
  return out;
}

}  // namespace footscan
