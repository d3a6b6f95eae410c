#include "fitting/supr_forward.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/parallel.h"

namespace footscan {

namespace {

// On x86-64 the shape kernel is also compiled for AVX2 + FMA (x86-64-v3) and chosen at load
// time; the default clone runs on any x86-64.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define FOOTSCAN_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define FOOTSCAN_SIMD_CLONES
#endif

// out = base + columns[:, :count] coeffs, columns column-major with `rows` rows. Blocked over
// rows so the output block stays in L1 while the columns stream through.
FOOTSCAN_SIMD_CLONES void LinearCombination(const double* base, const double* columns, long rows,
                                            int count, const double* coeffs, double* out) {
  constexpr long kBlock = 256;
  for (long start = 0; start < rows; start += kBlock) {
    const long end = std::min(rows, start + kBlock);
    for (long r = start; r < end; ++r) out[r] = base[r];
    for (int b = 0; b < count; ++b) {
      const double c = coeffs[b];
      const double* column = columns + b * rows;
      for (long r = start; r < end; ++r) out[r] += column[r] * c;
    }
  }
}

}  // namespace

SuprParams SuprParams::Zero(const SuprModel& model, int num_betas) {
  SuprParams params;
  params.pose = Eigen::VectorXd::Zero(3 * model.num_joints());
  params.betas = Eigen::VectorXd::Zero(std::clamp(num_betas, 0, model.num_shape_coeffs()));
  return params;
}

SuprOutput SuprForward(const SuprModel& model, const SuprParams& params) {
  return SuprForward<double>(
      model, std::span<const double>(params.pose.data(), params.pose.size()),
      std::span<const double>(params.betas.data(), params.betas.size()),
      std::span<const double>(params.trans.data(), 3),
      params.rest_offsets.rows() > 0 ? &params.rest_offsets : nullptr);
}

SuprEvaluator::SuprEvaluator(const SuprModel& model, const SuprEvaluatorOptions& options)
    : options_(options), num_vertices_(model.num_vertices()), parents_(model.parents) {
  const int nv = num_vertices_, nj = model.num_joints();
  if (model.shapedirs.rows() != 3 * nv || model.posedirs.rows() != 3 * nv ||
      model.posedirs.cols() != 4 * nj || model.weights.rows() != nv ||
      model.weights.cols() != nj || model.j_regressor.rows() != 3 * nj ||
      model.j_regressor.cols() != 3 * nv + 1) {
    throw InvalidArgument(fmt::format("SuprEvaluator: model '{}' has inconsistent array sizes "
                                      "(check it with ValidateSuprModel)",
                                      model.name));
  }
  v_template_.resize(3 * nv);
  for (int v = 0; v < nv; ++v) v_template_.segment<3>(3 * v) = model.v_template.row(v);
  shapedirs_ = model.shapedirs;
  // The regressor is linear, so J = R [T + S b; 1] = (R_v T + r_bias) + (R_v S) b.
  const auto regressor_v = model.j_regressor.leftCols(3 * nv);
  joints_template_ = regressor_v * v_template_ + model.j_regressor.col(3 * nv);
  joints_shapedirs_ = regressor_v * shapedirs_;

  // posedirs per vertex and joint: the 3 x 4 blocks with a non-zero entry.
  const double threshold = options_.sparsity_threshold;
  pose_block_start_.assign(1, 0);
  for (int v = 0; v < nv; ++v) {
    for (int j = 0; j < nj; ++j) {
      const Eigen::Matrix<double, 3, 4> block = model.posedirs.block<3, 4>(3 * v, 4 * j);
      if (block.cwiseAbs().maxCoeff() <= threshold) continue;
      pose_block_joint_.push_back(j);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) pose_block_val_.push_back(block(r, c));
      }
    }
    pose_block_start_.push_back(static_cast<int>(pose_block_joint_.size()));
  }
  weight_row_start_.assign(1, 0);
  for (int v = 0; v < nv; ++v) {
    for (int j = 0; j < nj; ++j) {
      if (std::abs(model.weights(v, j)) <= threshold) continue;
      weight_joint_.push_back(j);
      weight_val_.push_back(model.weights(v, j));
    }
    weight_row_start_.push_back(static_cast<int>(weight_joint_.size()));
    stats_.max_joints_per_vertex =
        std::max(stats_.max_joints_per_vertex, weight_row_start_[v + 1] - weight_row_start_[v]);
  }
  stats_.num_vertices = nv;
  stats_.num_joints = nj;
  stats_.num_shape_coeffs = model.num_shape_coeffs();
  stats_.posedirs_nonzeros = 12 * static_cast<long>(pose_block_joint_.size());
  stats_.weights_nonzeros = static_cast<long>(weight_joint_.size());
}

void SuprEvaluator::CheckParams(const SuprParams& params) const {
  if (params.pose.size() != 3 * num_joints()) {
    throw InvalidArgument(fmt::format("SuprEvaluator: pose has {} values, the model needs 3 x {}",
                                      params.pose.size(), num_joints()));
  }
  if (params.betas.size() > num_shape_coeffs()) {
    throw InvalidArgument(fmt::format("SuprEvaluator: {} shape coefficients, the model has {}",
                                      params.betas.size(), num_shape_coeffs()));
  }
  if (params.rest_offsets.rows() != 0 && params.rest_offsets.rows() != num_vertices_) {
    throw InvalidArgument(fmt::format("SuprEvaluator: {} rest offsets for a {}-vertex model",
                                      params.rest_offsets.rows(), num_vertices_));
  }
}

// Steps 1-2: v_shaped and the rest joints, linear in betas.
void SuprEvaluator::ComputeShape(const Eigen::VectorXd& betas, SuprWorkspace& ws) const {
  const int nb = static_cast<int>(betas.size());
  LinearCombination(v_template_.data(), shapedirs_.data(), shapedirs_.rows(), nb, betas.data(),
                    ws.v_shaped.data());
  LinearCombination(joints_template_.data(), joints_shapedirs_.data(), joints_shapedirs_.rows(),
                    nb, betas.data(), ws.rest_joints.data());
}

void SuprEvaluator::Evaluate(const SuprParams& params, SuprWorkspace& ws,
                             SuprOutput& output) const {
  CheckParams(params);
  const int nv = num_vertices_, nj = num_joints();
  if (output.vertices.rows() != nv || output.joints.rows() != nj ||
      output.v_shaped.rows() != nv || output.rest_joints.rows() != nj ||
      output.v_posed.rows() != nv || static_cast<int>(output.joint_transforms.size()) != nj) {
    output.vertices.resize(nv, 3);
    output.v_shaped.resize(nv, 3);
    output.v_posed.resize(nv, 3);
    output.joints.resize(nj, 3);
    output.rest_joints.resize(nj, 3);
    output.joint_transforms.resize(nj);
  }
  if (static_cast<int>(ws.rotations.size()) != nj || ws.v_shaped.size() != 3 * nv) {
    ws.v_shaped.resize(3 * nv);
    ws.rest_joints.resize(3 * nj);
    ws.features.resize(4 * nj);
    ws.rotations.resize(nj);
    ws.skinning.resize(nj);
    ws.cached_betas.resize(num_shape_coeffs());
    ws.shape_valid = false;
  }
  const int nb = static_cast<int>(params.betas.size());
  const bool same_shape = options_.cache_shape && ws.shape_valid && ws.cached_num_betas == nb &&
                          ws.cached_betas.head(nb) == params.betas;
  if (!same_shape) {
    ComputeShape(params.betas, ws);
    ws.cached_betas.head(nb) = params.betas;
    ws.cached_num_betas = nb;
    ws.shape_valid = true;
  }
  std::copy_n(ws.v_shaped.data(), 3 * nv, output.v_shaped.data());
  std::copy_n(ws.rest_joints.data(), 3 * nj, output.rest_joints.data());
  // Steps 3-4.
  for (int j = 0; j < nj; ++j) {
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> rotation;
    SuprJointRotation(params.pose.data() + 3 * j, rotation.data(), ws.features.data() + 4 * j);
    ws.rotations[j] = rotation;
  }
  // Step 6: the chain; step 7's A_i = [R^g | t^g - R^g J_i].
  for (int j = 0; j < nj; ++j) {
    const Eigen::Vector3d rest = output.rest_joints.row(j).transpose();
    Eigen::Matrix<double, 3, 4>& g = output.joint_transforms[j];
    const int p = parents_[j];
    if (p < 0) {
      g.leftCols<3>() = ws.rotations[j];
      g.col(3) = rest;
    } else {
      const Eigen::Matrix<double, 3, 4>& gp = output.joint_transforms[p];
      g.leftCols<3>().noalias() = gp.leftCols<3>() * ws.rotations[j];
      g.col(3).noalias() =
          gp.leftCols<3>() * (rest - output.rest_joints.row(p).transpose()) + gp.col(3);
    }
    ws.skinning[j].leftCols<3>() = g.leftCols<3>();
    ws.skinning[j].col(3).noalias() = g.col(3) - g.leftCols<3>() * rest;
    output.joints.row(j) = (g.col(3) + params.trans).transpose();
  }
  // Steps 5 and 7 in one pass over the vertices: sparse pose correctives, then sparse
  // skinning, translation after skinning.
  const bool has_offsets = params.rest_offsets.rows() == nv;
  const double* shaped = ws.v_shaped.data();
  const double* features = ws.features.data();
  double* posed = output.v_posed.data();
  double* out = output.vertices.data();
  for (int v = 0; v < nv; ++v) {
    Eigen::Vector3d x(shaped[3 * v], shaped[3 * v + 1], shaped[3 * v + 2]);
    for (int k = pose_block_start_[v]; k < pose_block_start_[v + 1]; ++k) {
      const Eigen::Map<const Eigen::Vector4d> f(features + 4 * pose_block_joint_[k]);
      const Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> block(
          pose_block_val_.data() + 12 * k);
      x.noalias() += block * f;
    }
    if (has_offsets) x += params.rest_offsets.row(v).transpose();
    posed[3 * v] = x.x();
    posed[3 * v + 1] = x.y();
    posed[3 * v + 2] = x.z();
    Eigen::Matrix<double, 3, 4> blended = Eigen::Matrix<double, 3, 4>::Zero();
    for (int k = weight_row_start_[v]; k < weight_row_start_[v + 1]; ++k) {
      blended.noalias() += weight_val_[k] * ws.skinning[weight_joint_[k]];
    }
    const Eigen::Vector3d result = blended.leftCols<3>() * x + blended.col(3) + params.trans;
    out[3 * v] = result.x();
    out[3 * v + 1] = result.y();
    out[3 * v + 2] = result.z();
  }
}

SuprOutput SuprEvaluator::Evaluate(const SuprParams& params) const {
  SuprWorkspace workspace;
  SuprOutput output;
  Evaluate(params, workspace, output);
  return output;
}

void SuprEvaluator::EvaluateBatch(std::span<const SuprParams> frames,
                                  std::vector<SuprOutput>& outputs) const {
  for (const SuprParams& params : frames) CheckParams(params);
  outputs.resize(frames.size());
  ParallelForRange(0, frames.size(), [&](size_t begin, size_t end) {
    SuprWorkspace workspace;
    for (size_t i = begin; i < end; ++i) Evaluate(frames[i], workspace, outputs[i]);
  });
}

}  // namespace footscan
