#include "fitting/fit_costs.h"

#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "core/error.h"

namespace footscan {

namespace {

constexpr int kStride = 16;
using Jet = ceres::Jet<double, kStride>;

// The full 3J pose (root zero) from the non-root values.
template <typename T>
std::vector<T> FullPose(const T* pose, int num_joints) {
  std::vector<T> full(static_cast<size_t>(3 * num_joints), T(0.0));
  for (int i = 0; i < 3 * (num_joints - 1); ++i) full[3 + i] = pose[i];
  return full;
}

// x = R(omega) W m + t for every model-frame vertex m.
template <typename T>
void ToWorld(const SuprPoints<T>& model_vertices, const T* omega, const T* t,
             SuprPoints<T>* world) {
  const Eigen::Matrix3d w = WorldFromModelRotation();
  world->resize(model_vertices.rows(), 3);
  for (int v = 0; v < model_vertices.rows(); ++v) {
    T m[3], rotated[3];
    for (int r = 0; r < 3; ++r) {
      m[r] = w(r, 0) * model_vertices(v, 0) + w(r, 1) * model_vertices(v, 1) +
             w(r, 2) * model_vertices(v, 2);
    }
    ceres::AngleAxisRotatePoint(omega, m, rotated);
    for (int r = 0; r < 3; ++r) (*world)(v, r) = rotated[r] + t[r];
  }
}

}  // namespace

FootFitParams FootFitParams::Zero(const SuprModel& model, int num_betas) {
  FootFitParams params;
  params.pose = Eigen::VectorXd::Zero(3 * (model.num_joints() - 1));
  params.betas = Eigen::VectorXd::Zero(num_betas);
  return params;
}

SuprParams FootFitParams::ModelParams() const {
  SuprParams params;
  params.pose = Eigen::VectorXd::Zero(pose.size() + 3);
  params.pose.tail(pose.size()) = pose;
  params.betas = betas;
  return params;
}

Eigen::Matrix3d FootFitParams::WorldFromModelRotation3() const {
  Eigen::Matrix3d r;
  ceres::AngleAxisToRotationMatrix(rotation.data(), ceres::ColumnMajorAdapter3x3(r.data()));
  return r * WorldFromModelRotation();
}

VertexMatrix FootWorldVertices(const SuprEvaluator& evaluator, const FootFitParams& params,
                               const VertexMatrix* rest_offsets) {
  SuprParams model_params = params.ModelParams();
  if (rest_offsets != nullptr) model_params.rest_offsets = *rest_offsets;
  const SuprOutput out = evaluator.Evaluate(model_params);
  const Eigen::Matrix3d r = params.WorldFromModelRotation3();
  VertexMatrix world = (out.vertices * r.transpose()).rowwise() + params.translation.transpose();
  return world;
}

void FootWorldVerticesJacobian(const SuprModel& model, const FootFitParams& params,
                               const bool active[4], VertexMatrix* vertices,
                               Eigen::MatrixXd* jacobian, const VertexMatrix* rest_offsets) {
  const int nj = model.num_joints(), nv = model.num_vertices();
  const int nb = static_cast<int>(params.betas.size());
  const double* blocks[4] = {params.rotation.data(), params.translation.data(), params.pose.data(),
                             params.betas.data()};
  const int sizes[4] = {3, 3, 3 * (nj - 1), nb};
  // Active parameters in order: (block, index).
  std::vector<std::pair<int, int>> active_params;
  for (int b = 0; b < 4; ++b) {
    if (!active[b]) continue;
    for (int i = 0; i < sizes[b]; ++i) active_params.emplace_back(b, i);
  }
  const int num_active = static_cast<int>(active_params.size());
  jacobian->setZero(3 * nv, num_active);
  vertices->resize(nv, 3);
  const int passes = std::max(1, (num_active + kStride - 1) / kStride);
  std::vector<Jet> jets[4];
  for (int b = 0; b < 4; ++b) jets[b].resize(static_cast<size_t>(sizes[b]));
  for (int pass = 0; pass < passes; ++pass) {
    for (int b = 0; b < 4; ++b) {
      for (int i = 0; i < sizes[b]; ++i) jets[b][i] = Jet(blocks[b][i]);
    }
    const int first = pass * kStride, last = std::min(num_active, first + kStride);
    for (int k = first; k < last; ++k) {
      const auto [b, i] = active_params[k];
      jets[b][i].v[k - first] = 1.0;
    }
    const std::vector<Jet> pose = FullPose(jets[2].data(), nj);
    const SuprOutputT<Jet> out =
        SuprForward<Jet>(model, std::span<const Jet>(pose), std::span<const Jet>(jets[3]),
                         std::span<const Jet>(), rest_offsets);
    SuprPoints<Jet> world;
    ToWorld(out.vertices, jets[0].data(), jets[1].data(), &world);
    for (int v = 0; v < nv; ++v) {
      for (int r = 0; r < 3; ++r) {
        if (pass == 0) (*vertices)(v, r) = world(v, r).a;
        for (int k = first; k < last; ++k) (*jacobian)(3 * v + r, k) = world(v, r).v[k - first];
      }
    }
  }
}

FootSurfaceCost::FootSurfaceCost(const SuprModel& model,
                                 std::shared_ptr<const SuprEvaluator> evaluator,
                                 std::vector<SurfaceRow> rows, int num_betas,
                                 double robust_scale_m, VertexMatrix rest_offsets,
                                 std::shared_ptr<const FootVertexJacobian> jacobian)
    : model_(model),
      evaluator_(std::move(evaluator)),
      jacobian_(std::move(jacobian)),
      rows_(std::move(rows)),
      num_betas_(num_betas),
      robust_scale_m_(robust_scale_m),
      rest_offsets_(std::move(rest_offsets)) {
  if (rows_.empty()) throw InvalidArgument("FootSurfaceCost: no residual rows");
  if (rest_offsets_.rows() != 0 && rest_offsets_.rows() != model_.num_vertices()) {
    throw InvalidArgument("FootSurfaceCost: " + std::to_string(rest_offsets_.rows()) +
                          " rest offsets for a " + std::to_string(model_.num_vertices()) +
                          "-vertex model");
  }
  if (!(robust_scale_m_ > 0.0)) throw InvalidArgument("FootSurfaceCost: robust scale must be > 0");
  const int nv = model_.num_vertices();
  if (!jacobian_) jacobian_ = std::make_shared<const FootVertexJacobian>(model_);
  if (jacobian_->num_vertices() != nv) {
    throw InvalidArgument("FootSurfaceCost: the vertex Jacobian is of another model");
  }
  // The rows' matrix in CSR order: each row's vertices sorted, repeated vertices summed.
  offsets_.resize(static_cast<Eigen::Index>(rows_.size()));
  Eigen::VectorXi row_sizes(static_cast<Eigen::Index>(rows_.size()));
  for (size_t i = 0; i < rows_.size(); ++i) {
    const SurfaceRow& row = rows_[i];
    if (row.vertices.size() != row.coefficients.size()) {
      throw InvalidArgument("FootSurfaceCost: row " + std::to_string(i) +
                            " has unequal vertex and coefficient counts");
    }
    for (const int v : row.vertices) {
      if (v < 0 || v >= nv) {
        throw InvalidArgument("FootSurfaceCost: row " + std::to_string(i) + " uses vertex " +
                              std::to_string(v) + " of a " + std::to_string(nv) +
                              "-vertex model");
      }
    }
    row_sizes[static_cast<Eigen::Index>(i)] = 3 * static_cast<int>(row.vertices.size());
    offsets_[static_cast<Eigen::Index>(i)] = row.offset;
  }
  matrix_.resize(static_cast<Eigen::Index>(rows_.size()), 3 * nv);
  matrix_.reserve(row_sizes);
  std::vector<int> order;
  for (size_t i = 0; i < rows_.size(); ++i) {
    const SurfaceRow& row = rows_[i];
    order.resize(row.vertices.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return row.vertices[a] < row.vertices[b]; });
    for (size_t k = 0; k < order.size(); ++k) {
      const int v = row.vertices[order[k]];
      Eigen::Vector3d c = row.coefficients[order[k]];
      while (k + 1 < order.size() && row.vertices[order[k + 1]] == v) {
        c += row.coefficients[order[++k]];
      }
      for (int a = 0; a < 3; ++a) matrix_.insert(static_cast<Eigen::Index>(i), 3 * v + a) = c[a];
    }
  }
  matrix_.makeCompressed();
  set_num_residuals(static_cast<int>(rows_.size()));
  mutable_parameter_block_sizes()->assign({3, 3, 3 * (model_.num_joints() - 1)});
  if (num_betas_ > 0) mutable_parameter_block_sizes()->push_back(num_betas_);
}

void FootSurfaceCost::Robust(double e, double scale, double* psi, double* dpsi) {
  const double u = e * e / (scale * scale);
  if (u < 1e-12) {  // psi(e) = e (1 - u / 4 + ...), exact to rounding here
    *psi = e;
    *dpsi = 1.0;
    return;
  }
  const double magnitude = scale * std::sqrt(std::log1p(u));
  *psi = e < 0 ? -magnitude : magnitude;
  *dpsi = std::abs(e) / (magnitude * (1.0 + u));
}

bool FootSurfaceCost::Evaluate(double const* const* parameters, double* residuals,
                               double** jacobians) const {
  const int nj = model_.num_joints();
  FootFitParams params;
  params.rotation = Eigen::Map<const Eigen::Vector3d>(parameters[0]);
  params.translation = Eigen::Map<const Eigen::Vector3d>(parameters[1]);
  params.pose = Eigen::Map<const Eigen::VectorXd>(parameters[2], 3 * (nj - 1));
  params.betas = num_betas_ > 0 ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(
                                      parameters[3], num_betas_))
                                : Eigen::VectorXd();
  const int num_blocks = num_betas_ > 0 ? 4 : 3;
  bool active[4] = {false, false, false, false};
  bool any_active = false;
  for (int b = 0; b < num_blocks && jacobians != nullptr; ++b) {
    active[b] = jacobians[b] != nullptr;
    any_active = any_active || active[b];
  }
  VertexMatrix world;
  RowMajorMatrix vertex_jacobian;  // 3V x P
  const VertexMatrix* offsets = rest_offsets_.rows() > 0 ? &rest_offsets_ : nullptr;
  if (any_active) {
    jacobian_->Evaluate(params, active, &world, &vertex_jacobian, offsets);
  } else {
    world = FootWorldVertices(*evaluator_, params, offsets);
  }
  const Eigen::Map<const Eigen::VectorXd> x(world.data(), world.size());
  const Eigen::VectorXd e = matrix_ * x - offsets_;
  const int m = static_cast<int>(rows_.size());
  Eigen::VectorXd scale(m);
  for (int i = 0; i < m; ++i) {
    const SurfaceRow& row = rows_[i];
    double psi = 0.0, dpsi = 0.0;
    if (row.kind == SurfaceRow::Kind::kGlass) {
      psi = std::min(e[i], 0.0);
      dpsi = e[i] < 0.0 ? 1.0 : 0.0;
    } else {
      Robust(e[i], robust_scale_m_, &psi, &dpsi);
    }
    residuals[i] = row.weight * psi;
    scale[i] = row.weight * dpsi;
  }
  if (!any_active) return true;
  // Row i of the Jacobian: scale_i sum_k c_ik J_k (J_k the vertex Jacobian's row 3v + axis).
  const int sizes[4] = {3, 3, 3 * (nj - 1), num_betas_};
  const int num_columns = static_cast<int>(vertex_jacobian.cols());
  Eigen::RowVectorXd j_row(num_columns);
  for (int i = 0; i < m; ++i) {
    j_row.setZero();
    if (scale[i] != 0.0) {
      for (SparseRows::InnerIterator it(matrix_, i); it; ++it) {
        j_row.noalias() += it.value() * vertex_jacobian.row(it.col());
      }
      j_row *= scale[i];
    }
    int column = 0;
    for (int b = 0; b < num_blocks; ++b) {
      if (!active[b]) continue;
      std::copy_n(j_row.data() + column, sizes[b], jacobians[b] + static_cast<long>(i) * sizes[b]);
      column += sizes[b];
    }
  }
  return true;
}

ceres::CostFunction* JointLimitCost::Create(const Eigen::VectorXd& low,
                                            const Eigen::VectorXd& high, double weight) {
  auto* cost = new ceres::DynamicAutoDiffCostFunction<JointLimitCost, 16>(
      new JointLimitCost(low, high, weight));
  cost->AddParameterBlock(static_cast<int>(low.size()));
  cost->SetNumResiduals(static_cast<int>(low.size()));
  return cost;
}

void DefaultJointLimits(const SuprModel& model, Eigen::VectorXd* low, Eigen::VectorXd* high) {
  const int n = model.num_joints() - 1;
  low->resize(3 * n);
  high->resize(3 * n);
  for (int j = 1; j <= n; ++j) {
    const std::string name =
        j < static_cast<int>(model.joint_names.size()) ? model.joint_names[j] : "";
    // (x: flexion, y: abduction, z: inversion) half-ranges in radians.
    Eigen::Vector3d lo(-1.0, -0.6, -0.6), hi(1.0, 0.6, 0.6);
    if (name.find("ankle") != std::string::npos) {
      lo = {-0.9, -0.5, -0.6};
      hi = {0.7, 0.5, 0.6};
    } else if (name.find("ball") != std::string::npos) {
      lo = {-0.5, -0.3, -0.3};
      hi = {0.5, 0.3, 0.3};
    } else if (name.find("toe") != std::string::npos) {
      lo = {-1.2, -0.35, -0.35};
      hi = {1.2, 0.35, 0.35};
    }
    low->segment<3>(3 * (j - 1)) = lo;
    high->segment<3>(3 * (j - 1)) = hi;
  }
}

}  // namespace footscan
