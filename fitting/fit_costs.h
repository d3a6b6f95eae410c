// Cost functions of the SUPR-Foot fit (fit_frame.h builds the problem from them).
//
// Parameters (all in the world frame, z up, glass top z = 0):
//   world vertex x_v = R(omega) W M_v(theta, beta) + t,
// with W = WorldFromModelRotation() (supr_model.h), omega an angle-axis vector, t metres, theta
// the pose of the non-root joints (3 (J - 1) values; the root's rotation would duplicate
// omega and stays zero) and beta the leading shape coefficients.
//
// FootSurfaceCost holds every term that needs the model's vertices, so the forward pass runs
// once per evaluation: rows linear in the vertices, e_i = sum_k c_ik . x_k - b_i (point-to-plane
// data terms in both directions, with surface points as fixed combinations of model vertices),
// each robustified as r_i = w_i psi(e_i), psi(e) = sign(e) sqrt(rho(e^2)) with Cauchy's
// rho(s) = c^2 log(1 + s / c^2) (so sum r_i^2 = sum w_i^2 rho(e_i^2)), and glass rows
// r_i = w_i min(e_i, 0) that push vertices up to the glass top. The Jacobian of the vertices
// is analytic (FootVertexJacobian; SuprForward<ceres::Jet> in FootWorldVerticesJacobian is
// its reference in the tests); the rows' Jacobians follow by the chain rule, skipping rows
// whose derivative is zero (glass rows above the glass). The priors are plain functors (JointLimitCost) or ceres::NormalPrior.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <memory>
#include <vector>

#include "fitting/supr_forward.h"
#include "fitting/supr_model.h"

namespace footscan {

// The fit's parameter blocks, in the order FootSurfaceCost expects them.
struct FootFitParams {
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();     // angle-axis omega, radians
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // t, metres
  Eigen::VectorXd pose;   // 3 (J - 1) axis-angle values of joints 1..J-1, radians
  Eigen::VectorXd betas;  // leading shape coefficients (may be empty)

  static FootFitParams Zero(const SuprModel& model, int num_betas);
  // The model's parameters (full 3J pose with a zero root; no translation) and the placement.
  SuprParams ModelParams() const;
  Eigen::Matrix3d WorldFromModelRotation3() const;  // R(omega) W
};

// World vertices (V x 3) of the parameters, double precision. `rest_offsets`: null or V x 3
// rest-pose offsets added before skinning (the deformation network's, held constant).
VertexMatrix FootWorldVertices(const SuprEvaluator& evaluator, const FootFitParams& params,
                               const VertexMatrix* rest_offsets = nullptr);

// World vertices and their Jacobian (3V x P, rows 3v + axis) with respect to the active blocks
// (rotation, translation, pose, betas in that order; inactive blocks are left out).
void FootWorldVerticesJacobian(const SuprModel& model, const FootFitParams& params,
                               const bool active[4], VertexMatrix* vertices,
                               Eigen::MatrixXd* jacobian,
                               const VertexMatrix* rest_offsets = nullptr);

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The same Jacobian analytically (fit_costs_jacobian.cc gives the formulas): the model's
// sparse skinning weights and posedirs blocks, its joint regressor applied to the shape space,
// precomputed once; one evaluation costs about as much as two forward passes in double (the
// Jet path above is 3-4 passes in 16-component Jets). Row-major (3V x P) for the rows' product.
class FootVertexJacobian {
 public:
  explicit FootVertexJacobian(const SuprModel& model);
  void Evaluate(const FootFitParams& params, const bool active[4], VertexMatrix* vertices,
                RowMajorMatrix* jacobian, const VertexMatrix* rest_offsets = nullptr) const;
  int num_vertices() const { return num_vertices_; }

 private:
  int num_vertices_ = 0;
  std::vector<int> parents_;
  Eigen::VectorXd v_template_;        // 3V
  Eigen::MatrixXd shapedirs_;         // 3V x B
  Eigen::VectorXd joints_template_;   // 3J: J_regressor [vec(T); 1]
  Eigen::MatrixXd joints_shapedirs_;  // 3J x B: J_regressor[:, :3V] S
  std::vector<int> weight_start_, weight_joint_;  // CSR by vertex over the joints
  std::vector<double> weight_val_;
  std::vector<int> pose_start_, pose_joint_;      // CSR by vertex: nonzero posedirs blocks
  std::vector<Eigen::Matrix<double, 3, 4>, Eigen::aligned_allocator<Eigen::Matrix<double, 3, 4>>>
      pose_val_;
};

// One residual row of FootSurfaceCost: e = sum_k coeff_k . x_{vertex_k} - offset.
struct SurfaceRow {
  enum class Kind { kRobust, kGlass };
  Kind kind = Kind::kRobust;
  double weight = 1.0;
  double offset = 0.0;
  std::vector<int> vertices;                 // model vertex ids
  std::vector<Eigen::Vector3d> coefficients;  // one 3-vector per vertex
};

class FootSurfaceCost : public ceres::CostFunction {
 public:
  // `robust_scale_m`: c of the Cauchy loss (metres, > 0). The model must outlive the cost.
  // `rest_offsets`: empty or V x 3 constant rest-pose offsets (the deformer stage's).
  // `jacobian`: the model's FootVertexJacobian to share (null: the cost builds its own).
  FootSurfaceCost(const SuprModel& model, std::shared_ptr<const SuprEvaluator> evaluator,
                  std::vector<SurfaceRow> rows, int num_betas, double robust_scale_m,
                  VertexMatrix rest_offsets = VertexMatrix(),
                  std::shared_ptr<const FootVertexJacobian> jacobian = nullptr);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  // The robust residual psi(e) and its derivative (exposed for tests).
  static void Robust(double e, double scale, double* psi, double* dpsi);

 private:
  const SuprModel& model_;
  std::shared_ptr<const SuprEvaluator> evaluator_;
  std::shared_ptr<const FootVertexJacobian> jacobian_;
  std::vector<SurfaceRow> rows_;
  using SparseRows = Eigen::SparseMatrix<double, Eigen::RowMajor>;
  SparseRows matrix_;  // rows x 3V
  Eigen::VectorXd offsets_;
  int num_betas_;
  double robust_scale_m_;
  VertexMatrix rest_offsets_;
};

// Joint limits of the non-root joints as a soft wall: r = w (max(0, theta - high) +
// min(0, theta - low)) per pose value (radians), zero inside the limits.
struct JointLimitCost {
  JointLimitCost(Eigen::VectorXd low, Eigen::VectorXd high, double weight)
      : low_(std::move(low)), high_(std::move(high)), weight_(weight) {}

  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const {
    const T* pose = parameters[0];
    for (int i = 0; i < low_.size(); ++i) {
      T r = T(0.0);
      if (pose[i] > T(high_[i])) r = pose[i] - T(high_[i]);
      if (pose[i] < T(low_[i])) r = pose[i] - T(low_[i]);
      residuals[i] = T(weight_) * r;
    }
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::VectorXd& low, const Eigen::VectorXd& high,
                                     double weight);

 private:
  Eigen::VectorXd low_, high_;
  double weight_;
};

// Default joint limits (radians) of the non-root joints, by joint name when the model has
// names (ankle, ball, toes), generous otherwise. Model frame axes: x across (flexion),
// y up, z forward.
void DefaultJointLimits(const SuprModel& model, Eigen::VectorXd* low, Eigen::VectorXd* high);

}  // namespace footscan
