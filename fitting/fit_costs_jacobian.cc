// The analytic Jacobian of the fit's world vertices (fit_costs.h, FootVertexJacobian).
//
// With the forward pass of supr_forward.h (G_i the global joint transforms, R^g_i their
// rotations, t^g_i their translations, J_i the rest joints, p_v the posed rest vertex):
//   y_vi = R^g_i (p_v - J_i) + t^g_i,  M_v = sum_i w_vi y_vi,  x_v = Q M_v + t,  Q = R(omega) W.
// Pose theta_k (component a) rotates every point of the subtree of joint k about the posed
// joint t^g_k: d(G_i y) = L_ka (G_i y - t^g_k), L_ka = R^g_p dR_k/da R_k^T R^g_p^T (p the
// parent of k; exact because R_k is orthonormal), and moves the pose correctives:
//   dM_v/dtheta_ka = L_ka sum_{i in sub(k)} w_vi (y_vi - t^g_k) + B_v P_vk df_k/da,
// with B_v = sum_i w_vi R^g_i and P_vk the vertex's 3 x 4 posedirs block of joint k.
// Shape beta_b moves p_v by S_vb and the joints by dJ_i = (J_regressor S)_ib:
//   dM_v/dbeta_b = B_v S_vb + sum_i w_vi (dt^g_i - R^g_i dJ_i),
//   dt^g_i = R^g_p (dJ_i - dJ_p) + dt^g_p (dt^g_root = dJ_root).
// The rotations' own derivatives (13 joints and omega) come from 3-component Jets.
#include <ceres/jet.h>
#include <ceres/rotation.h>

#include <Eigen/SparseCore>

#include <array>

#include "core/error.h"
#include "fitting/fit_costs.h"

namespace footscan {

namespace {

using Jet3 = ceres::Jet<double, 3>;
using Matrix34 = Eigen::Matrix<double, 3, 4>;
using Matrix43 = Eigen::Matrix<double, 4, 3>;

// R_j, its derivatives by the three pose values, the features and their derivatives.
struct JointRotation {
  Eigen::Matrix3d r;
  std::array<Eigen::Matrix3d, 3> dr;
  Eigen::Vector4d f;
  Matrix43 df;
};

JointRotation RotationWithDerivatives(const double* theta) {
  const Jet3 t[3] = {Jet3(theta[0], 0), Jet3(theta[1], 1), Jet3(theta[2], 2)};
  Jet3 rotation[9], features[4];
  SuprJointRotation(t, rotation, features);
  JointRotation out;
  for (int e = 0; e < 9; ++e) {
    out.r(e / 3, e % 3) = rotation[e].a;
    for (int a = 0; a < 3; ++a) out.dr[a](e / 3, e % 3) = rotation[e].v[a];
  }
  for (int c = 0; c < 4; ++c) {
    out.f[c] = features[c].a;
    for (int a = 0; a < 3; ++a) out.df(c, a) = features[c].v[a];
  }
  return out;
}

}  // namespace

FootVertexJacobian::FootVertexJacobian(const SuprModel& model)
    : num_vertices_(model.num_vertices()),
      parents_(model.parents),
      v_template_(Eigen::Map<const Eigen::VectorXd>(model.v_template.data(),
                                                    3 * model.num_vertices())),
      shapedirs_(model.shapedirs) {
  const int nv = num_vertices_, nj = model.num_joints();
  const Eigen::SparseMatrix<double> regressor = model.j_regressor.leftCols(3 * nv).sparseView();
  joints_template_ = regressor * v_template_ + model.j_regressor.col(3 * nv);
  joints_shapedirs_ = regressor * shapedirs_;
  weight_start_.assign(1, 0);
  pose_start_.assign(1, 0);
  for (int v = 0; v < nv; ++v) {
    for (int j = 0; j < nj; ++j) {
      if (model.weights(v, j) != 0.0) {
        weight_joint_.push_back(j);
        weight_val_.push_back(model.weights(v, j));
      }
      const Matrix34 block = model.posedirs.block<3, 4>(3 * v, 4 * j);
      if (block.cwiseAbs().maxCoeff() > 0.0) {
        pose_joint_.push_back(j);
        pose_val_.push_back(block);
      }
    }
    weight_start_.push_back(static_cast<int>(weight_joint_.size()));
    pose_start_.push_back(static_cast<int>(pose_joint_.size()));
  }
}

void FootVertexJacobian::Evaluate(const FootFitParams& params, const bool active[4],
                                  VertexMatrix* vertices, RowMajorMatrix* jacobian,
                                  const VertexMatrix* rest_offsets) const {
  const int nv = num_vertices_, nj = static_cast<int>(parents_.size());
  const int nb = static_cast<int>(params.betas.size());
  if (params.pose.size() != 3 * (nj - 1) || nb > shapedirs_.cols() ||
      (rest_offsets != nullptr && rest_offsets->rows() != nv)) {
    throw InvalidArgument("FootVertexJacobian: parameters or offsets of another model");
  }
  // Column of each active block's first parameter (-1: inactive).
  const int sizes[4] = {3, 3, 3 * (nj - 1), nb};
  int first[4], num_active = 0;
  for (int b = 0; b < 4; ++b) {
    first[b] = active[b] ? num_active : -1;
    num_active += active[b] ? sizes[b] : 0;
  }
  // Shape and rest joints (steps 1-2).
  const Eigen::VectorXd shaped = v_template_ + shapedirs_.leftCols(nb) * params.betas;
  const Eigen::VectorXd joints = joints_template_ + joints_shapedirs_.leftCols(nb) * params.betas;
  // Rotations, features and the kinematic chain (steps 3-6).
  std::vector<JointRotation> local(static_cast<size_t>(nj));
  std::vector<Eigen::Matrix3d> rg(static_cast<size_t>(nj));
  std::vector<Eigen::Vector3d> tg(static_cast<size_t>(nj));
  const double zero[3] = {0.0, 0.0, 0.0};
  for (int j = 0; j < nj; ++j) {
    local[j] = RotationWithDerivatives(j == 0 ? zero : params.pose.data() + 3 * (j - 1));
    const int p = parents_[j];
    const Eigen::Vector3d rest = joints.segment<3>(3 * j);
    if (p < 0) {
      rg[j] = local[j].r;
      tg[j] = rest;
    } else {
      rg[j] = rg[p] * local[j].r;
      tg[j] = rg[p] * (rest - joints.segment<3>(3 * p)) + tg[p];
    }
  }
  // L_ka of the pose derivatives, and c_i = dt^g_i - R^g_i dJ_i of the shape derivatives.
  std::vector<std::array<Eigen::Matrix3d, 3>> l(static_cast<size_t>(nj));
  for (int k = 1; k < nj; ++k) {
    const Eigen::Matrix3d& rp = rg[parents_[k]];
    for (int a = 0; a < 3; ++a) l[k][a] = rp * local[k].dr[a] * local[k].r.transpose() * rp.transpose();
  }
  std::vector<Eigen::Matrix3Xd> dtg(static_cast<size_t>(nj)), c(static_cast<size_t>(nj));
  if (first[3] >= 0) {
    for (int j = 0; j < nj; ++j) {
      const int p = parents_[j];
      const Eigen::Matrix3Xd dj = joints_shapedirs_.block(3 * j, 0, 3, nb);
      dtg[j] = p < 0 ? dj : Eigen::Matrix3Xd(rg[p] * (dj - joints_shapedirs_.block(3 * p, 0, 3, nb)) + dtg[p]);
      c[j] = dtg[j] - rg[j] * dj;
    }
  }
  // World placement and its rotation derivatives.
  Jet3 omega[3] = {Jet3(params.rotation[0], 0), Jet3(params.rotation[1], 1),
                   Jet3(params.rotation[2], 2)};
  Eigen::Matrix<Jet3, 3, 3> rj;
  ceres::AngleAxisToRotationMatrix(omega, ceres::ColumnMajorAdapter3x3(rj.data()));
  const Eigen::Matrix3d w = WorldFromModelRotation();
  Eigen::Matrix3d q;
  std::array<Eigen::Matrix3d, 3> dq;
  for (int e = 0; e < 9; ++e) {
    q(e % 3, e / 3) = rj(e % 3, e / 3).a;
    for (int a = 0; a < 3; ++a) dq[a](e % 3, e / 3) = rj(e % 3, e / 3).v[a];
  }
  for (int a = 0; a < 3; ++a) dq[a] = dq[a] * w;
  q = q * w;

  vertices->resize(nv, 3);
  jacobian->setZero(3 * nv, num_active);
  std::vector<Eigen::Vector3d> acc(static_cast<size_t>(nj));
  std::vector<double> acc_w(static_cast<size_t>(nj));
  Eigen::Matrix3Xd shape_column(3, nb);
  for (int v = 0; v < nv; ++v) {
    // Posed rest vertex (step 5).
    Eigen::Vector3d posed = shaped.segment<3>(3 * v);
    for (int k = pose_start_[v]; k < pose_start_[v + 1]; ++k) {
      posed += pose_val_[k] * local[pose_joint_[k]].f;
    }
    if (rest_offsets != nullptr) posed += rest_offsets->row(v).transpose();
    // Skinning (step 7) with the subtree sums of the pose derivatives.
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    Eigen::Matrix3d blend = Eigen::Matrix3d::Zero();
    std::fill(acc.begin(), acc.end(), Eigen::Vector3d::Zero());
    std::fill(acc_w.begin(), acc_w.end(), 0.0);
    for (int k = weight_start_[v]; k < weight_start_[v + 1]; ++k) {
      const int i = weight_joint_[k];
      const double wi = weight_val_[k];
      const Eigen::Vector3d y = rg[i] * (posed - joints.segment<3>(3 * i)) + tg[i];
      m += wi * y;
      blend += wi * rg[i];
      for (int a = i; a > 0; a = parents_[a]) {
        acc[a] += wi * y;
        acc_w[a] += wi;
      }
    }
    const Eigen::Vector3d qm = q * m;
    vertices->row(v) = (qm + params.translation).transpose();
    auto rows = jacobian->middleRows(3 * v, 3);
    if (first[0] >= 0) {
      for (int a = 0; a < 3; ++a) rows.col(first[0] + a) = dq[a] * m;
    }
    if (first[1] >= 0) rows.middleCols(first[1], 3).setIdentity();
    if (first[2] >= 0) {
      const Eigen::Matrix3d qb = q * blend;
      for (int k = 1; k < nj; ++k) {
        if (acc_w[k] == 0.0) continue;
        const Eigen::Vector3d g = acc[k] - acc_w[k] * tg[k];
        for (int a = 0; a < 3; ++a) rows.col(first[2] + 3 * (k - 1) + a) = q * (l[k][a] * g);
      }
      for (int k = pose_start_[v]; k < pose_start_[v + 1]; ++k) {
        const int j = pose_joint_[k];
        if (j == 0) continue;
        rows.middleCols(first[2] + 3 * (j - 1), 3) += qb * (pose_val_[k] * local[j].df);
      }
    }
    if (first[3] >= 0 && nb > 0) {
      shape_column = blend * shapedirs_.block(3 * v, 0, 3, nb);
      for (int k = weight_start_[v]; k < weight_start_[v + 1]; ++k) {
        shape_column += weight_val_[k] * c[weight_joint_[k]];
      }
      rows.middleCols(first[3], nb) = q * shape_column;
    }
  }
}

}  // namespace footscan
