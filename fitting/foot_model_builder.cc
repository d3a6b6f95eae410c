#include "fitting/foot_model_builder.h"

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"
#include "fitting/supr_forward.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>
#include <span>

namespace footscan {
namespace {

// Platform-independent draws: mt19937_64 is fully specified by the standard, the
// distributions are not, so they are written out (Box-Muller for normals).
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double low, double high) { return low + (high - low) * Uniform(); }
  double Normal(double mean, double stddev) {
    const double u1 = 1.0 - Uniform(), u2 = Uniform();
    return mean + stddev * std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
  }
  double Clamped(double mean, double stddev, double low, double high) {
    return std::clamp(Normal(mean, stddev), low, high);
  }

 private:
  std::mt19937_64 engine_;
};

// One synthetic foot. Spreads after Kouchi (2003) and Witana et al. (2006): breadth ratio
// 0.39 +- 0.015, heel ratio following breadth, arch and instep heights correlated.
FootShapeParams SampleFoot(Rng& rng) {
  FootShapeParams p;
  p.length_m = rng.Uniform(0.22, 0.30);
  // A "breadth" factor: broad feet are also thicker, with broader heels and lower legs.
  const double breadth = std::clamp(rng.Normal(0, 1), -2.5, 2.5);
  p.ball_width_ratio = 0.39 + 0.018 * breadth;
  p.heel_width_ratio = std::clamp(0.25 + 0.012 * breadth + rng.Normal(0, 0.005), 0.20, 0.30);
  p.ball_height_ratio = std::clamp(0.145 + 0.005 * breadth + rng.Normal(0, 0.005), 0.11, 0.19);
  p.arch_height_ratio = rng.Clamped(0.06, 0.01, 0.02, 0.10);
  p.instep_height_ratio =
      std::clamp(0.25 + 0.006 * breadth + 0.4 * (p.arch_height_ratio - 0.06) + rng.Normal(0, 0.007),
                 0.20, 0.30);
  const std::array<double, 5> mean_tips = {1.0, 0.975, 0.93, 0.875, 0.815};
  const double greek = rng.Normal(0, 0.012);  // second toe relative to the big toe
  std::array<double, 5> tips{};
  for (int t = 0; t < 5; ++t) {
    tips[t] = mean_tips[t] + (t == 1 ? greek : 0.0) + rng.Normal(0, 0.006);
  }
  const double tip_max = *std::max_element(tips.begin(), tips.end());
  for (int t = 0; t < 5; ++t) p.toe_tip_ratio[t] = std::clamp(tips[t] / tip_max, 0.70, 1.0);
  p.toe_thickness_scale = std::clamp(1.0 + 0.04 * breadth + rng.Normal(0, 0.05), 0.8, 1.25);
  p.hallux_angle_rad = rng.Clamped(0.08, 0.05, -0.05, 0.3);
  p.toe_splay_rad = rng.Clamped(0.04, 0.025, -0.05, 0.15);
  p.ball_obliquity_ratio = rng.Clamped(0.09, 0.012, 0.05, 0.13);
  p.leg_width_ratio = std::clamp(0.26 + 0.01 * breadth + rng.Normal(0, 0.008), 0.21, 0.31);
  p.leg_depth_ratio = std::clamp(0.30 + 0.006 * breadth + rng.Normal(0, 0.008), 0.25, 0.35);
  p.heel_protrusion_ratio = rng.Clamped(0.07, 0.01, 0.04, 0.10);
  p.medial_bulge_ratio = rng.Clamped(0.0, 0.006, -0.02, 0.02);
  p.foot_curve_ratio = rng.Clamped(0.0, 0.008, -0.03, 0.03);
  return p;
}

double Correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::VectorXd ca = a.array() - a.mean(), cb = b.array() - b.mean();
  return ca.dot(cb) / std::sqrt(ca.squaredNorm() * cb.squaredNorm());
}

// The population as columns of vec(vertices) (3V x N) and vec(joints) (3J x N).
struct Population {
  Eigen::MatrixXd vertices, joints;
  Eigen::VectorXd length, breadth;
};

Population BuildPopulation(const std::vector<FootShapeParams>& feet) {
  Population population;
  const int n = static_cast<int>(feet.size());
  population.vertices.resize(3 * kFootNumVertices, n);
  population.joints.resize(3 * kFootNumJoints, n);
  population.length.resize(n);
  population.breadth.resize(n);
  for (int s = 0; s < n; ++s) {
    const FootTemplate foot = BuildFootTemplate(feet[s]);
    population.vertices.col(s) =
        Eigen::Map<const Eigen::VectorXd>(foot.vertices.data(), 3 * kFootNumVertices);
    population.joints.col(s) =
        Eigen::Map<const Eigen::VectorXd>(foot.joints.data(), 3 * kFootNumJoints);
    population.length(s) = feet[s].length_m;
    population.breadth(s) = feet[s].ball_width_ratio;
  }
  return population;
}

// Completes unit vectors q_1..q_m (columns of `basis`) to an orthonormal basis of R^B by
// Gram-Schmidt over the coordinate axes in their order.
Eigen::MatrixXd CompleteBasis(Eigen::MatrixXd basis, int dimension) {
  const int fixed = static_cast<int>(basis.cols());
  basis.conservativeResize(dimension, dimension);
  int filled = fixed;
  for (int axis = 0; axis < dimension && filled < dimension; ++axis) {
    Eigen::VectorXd candidate = Eigen::VectorXd::Unit(dimension, axis);
    for (int c = 0; c < filled; ++c) candidate -= basis.col(c).dot(candidate) * basis.col(c);
    if (candidate.norm() > 1e-6) basis.col(filled++) = candidate.normalized();
  }
  return basis;
}

// PCA with unit-variance coefficients, then a rotation within the kept subspace (which keeps
// the span, unit variances and uncorrelated coefficients) so that component 1 is the
// direction most correlated with the foot length and component 2, orthogonal to it, the one
// most correlated with the breadth ratio, both signed positive; the rest keep the PCA order.
void FitShapeSpace(const Population& population, const Eigen::VectorXd& mean, int num_components,
                   Eigen::MatrixXd& shapedirs, FootModelBuildSummary& summary) {
  const Eigen::MatrixXd centered = population.vertices.colwise() - mean;
  const int n = static_cast<int>(centered.cols()), b = num_components;
  Eigen::BDCSVD<Eigen::MatrixXd> svd(centered, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd sigma = svd.singularValues();
  // Unit-variance PCA: S = U_B diag(sigma) / sqrt(n - 1), coefficients sqrt(n - 1) V_B^T.
  Eigen::MatrixXd pca = svd.matrixU().leftCols(b) * sigma.head(b).asDiagonal() / std::sqrt(n - 1.0);
  Eigen::MatrixXd coeffs = std::sqrt(n - 1.0) * svd.matrixV().leftCols(b).transpose();
  for (int k = 0; k < b; ++k) {  // deterministic signs: the largest entry positive
    Eigen::Index largest = 0;
    pca.col(k).cwiseAbs().maxCoeff(&largest);
    if (pca(largest, k) < 0) pca.col(k) *= -1, coeffs.row(k) *= -1;
  }
  const auto standardised = [](const Eigen::VectorXd& x) {
    const Eigen::VectorXd c = x.array() - x.mean();
    return Eigen::VectorXd(c / c.norm());
  };
  // Correlation of each coefficient with a target is proportional to coeffs * target.
  const Eigen::VectorXd q1 = (coeffs * standardised(population.length)).normalized();
  Eigen::VectorXd r2 = coeffs * standardised(population.breadth);
  r2 -= q1.dot(r2) * q1;
  Eigen::MatrixXd fixed(b, 2);
  fixed << q1, r2.normalized();
  const Eigen::MatrixXd rotation = CompleteBasis(fixed, b);
  shapedirs = pca * rotation;
  const Eigen::MatrixXd result = rotation.transpose() * coeffs;
  for (int k = 0; k < b; ++k) {
    summary.component_rms_mm.push_back(1e3 * shapedirs.col(k).norm() /
                                       std::sqrt(static_cast<double>(kFootNumVertices)));
  }
  summary.explained_variance = sigma.head(b).squaredNorm() / sigma.squaredNorm();
  summary.size_correlation = Correlation(result.row(0).transpose(), population.length);
  summary.width_correlation = Correlation(result.row(1).transpose(), population.breadth);
}

// Weights w (sum 1, >= 0) over candidate vertices and a bias b with J ~ sum_k w_k v_k + b for
// every foot: equality-constrained least squares, dropping the most negative weight until
// none is left (an active-set NNLS over a handful of unknowns).
void FitJointRow(const Population& population, const Eigen::VectorXd& mean, int joint,
                 std::vector<int> candidates, Eigen::MatrixXd& regressor) {
  const int n = static_cast<int>(population.vertices.cols());
  Eigen::VectorXd joint_mean = population.joints.middleRows(3 * joint, 3).rowwise().mean();
  while (true) {
    const int k = static_cast<int>(candidates.size());
    // Unknowns w_0..w_{k-2}; w_{k-1} = 1 - sum. Rows: 3 per foot, on deviations from the mean
    // (the bias absorbs the mean). Ridge 1e-8 keeps near-collinear candidates stable.
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(3 * n, std::max(k - 1, 1));
    Eigen::VectorXd rhs(3 * n);
    for (int s = 0; s < n; ++s) {
      for (int axis = 0; axis < 3; ++axis) {
        const auto dev = [&](int v) {
          return population.vertices(3 * v + axis, s) - mean(3 * v + axis);
        };
        const double last = dev(candidates[k - 1]);
        for (int c = 0; c + 1 < k; ++c) a(3 * s + axis, c) = dev(candidates[c]) - last;
        rhs(3 * s + axis) = population.joints(3 * joint + axis, s) - joint_mean(axis) - last;
      }
    }
    Eigen::VectorXd w(k);
    if (k > 1) {
      const Eigen::MatrixXd normal =
          a.transpose() * a + 1e-8 * Eigen::MatrixXd::Identity(k - 1, k - 1);
      const Eigen::VectorXd head = normal.ldlt().solve(a.transpose() * rhs);
      w.head(k - 1) = head;
      w(k - 1) = 1 - head.sum();
    } else {
      w(0) = 1;
    }
    Eigen::Index worst = 0;
    if (w.minCoeff(&worst) < 0 && k > 1) {
      candidates.erase(candidates.begin() + worst);
      continue;
    }
    Eigen::Vector3d bias = joint_mean;
    for (int c = 0; c < k; ++c) bias -= w(c) * mean.segment<3>(3 * candidates[c]);
    for (int axis = 0; axis < 3; ++axis) {
      for (int c = 0; c < k; ++c) regressor(3 * joint + axis, 3 * candidates[c] + axis) = w(c);
      regressor(3 * joint + axis, 3 * kFootNumVertices) = bias(axis);
    }
    return;
  }
}

Eigen::MatrixXd FitJointRegressor(const Population& population, const Eigen::VectorXd& mean,
                                  int num_candidates, FootModelBuildSummary& summary) {
  Eigen::MatrixXd regressor = Eigen::MatrixXd::Zero(3 * kFootNumJoints, 3 * kFootNumVertices + 1);
  for (int j = 0; j < kFootNumJoints; ++j) {
    const Eigen::Vector3d joint = population.joints.middleRows(3 * j, 3).rowwise().mean();
    std::vector<int> order(kFootNumVertices);
    std::iota(order.begin(), order.end(), 0);
    const auto distance = [&](int v) { return (mean.segment<3>(3 * v) - joint).squaredNorm(); };
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return distance(a) < distance(b); });
    order.resize(num_candidates);
    FitJointRow(population, mean, j, order, regressor);
  }
  Eigen::MatrixXd augmented(3 * kFootNumVertices + 1, population.vertices.cols());
  augmented << population.vertices, Eigen::RowVectorXd::Ones(population.vertices.cols());
  const Eigen::MatrixXd error = regressor * augmented - population.joints;
  summary.regressor_rms_error_mm =
      1e3 * std::sqrt(error.squaredNorm() / (kFootNumJoints * population.vertices.cols()));
  return regressor;
}

// Defined in the second half of this file.
Eigen::MatrixXd FitPoseCorrectives(const SuprModel& model);

}  // namespace

FootSide ParseFootSide(const std::string& text) {
  if (text == "right") return FootSide::kRight;
  if (text == "left") return FootSide::kLeft;
  throw InvalidArgument(fmt::format("side '{}': must be 'right' or 'left'", text));
}

const char* FootSideName(FootSide side) { return side == FootSide::kRight ? "right" : "left"; }

void FootModelBuildOptions::Check() const {
  OptionChecker check("FootModelBuildOptions");
  check.InRange("population_size", population_size, 20, 5000);
  check.InRange("num_components", num_components, 2, population_size - 1);
  check.InRange("regressor_vertices", regressor_vertices, 1, 64);
}

std::string FootModelBuildSummary::BriefReport() const {
  return fmt::format(
      "foot model: V {}, F {}, J {}, B {} from {} feet ({:.2f} % of the variance); "
      "corr(beta1, length) {:.3f}, corr(beta2, breadth) {:.3f}; regressor RMS {:.3f} mm; "
      "posedirs non-zeros {}; {:.2f} s",
      num_vertices, num_faces, num_joints, num_shape_coeffs, population_size,
      100 * explained_variance, size_correlation, width_correlation, regressor_rms_error_mm,
      posedirs_nonzeros, build_seconds);
}

std::vector<FootShapeParams> SampleFootPopulation(uint64_t seed, int count) {
  Rng rng(seed);
  std::vector<FootShapeParams> feet;
  feet.reserve(count);
  for (int k = 0; k < count; ++k) feet.push_back(SampleFoot(rng));
  return feet;
}

FootModelBuild BuildFootModel(const FootModelBuildOptions& options) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  FootModelBuild build;
  FootModelBuildSummary& summary = build.summary;
  const Population population =
      BuildPopulation(SampleFootPopulation(options.seed, options.population_size));
  const Eigen::VectorXd mean = population.vertices.rowwise().mean();

  SuprModel& model = build.model;
  model.name = "footscan-foot-right";
  model.v_template = Eigen::Map<const VertexMatrix>(mean.data(), kFootNumVertices, 3);
  FitShapeSpace(population, mean, options.num_components, model.shapedirs, summary);
  model.j_regressor = FitJointRegressor(population, mean, options.regressor_vertices, summary);
  const FootTemplate rig = BuildFootTemplate();  // the mean foot's weights and connectivity
  model.weights = rig.weights;
  model.faces = rig.faces;
  model.parents = rig.parents;
  model.joint_names = rig.joint_names;
  model.posedirs = Eigen::MatrixXd::Zero(3 * kFootNumVertices, 4 * kFootNumJoints);
  if (options.pose_correctives) model.posedirs = FitPoseCorrectives(model);
  if (options.side == FootSide::kLeft) model = MirrorFootModel(model);

  summary.num_vertices = model.num_vertices();
  summary.num_faces = model.num_faces();
  summary.num_joints = model.num_joints();
  summary.num_shape_coeffs = model.num_shape_coeffs();
  summary.population_size = options.population_size;
  summary.posedirs_nonzeros = (model.posedirs.array() != 0).count();
  summary.build_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  FOOTSCAN_LOG_DEBUG("fitting", "{}", summary.BriefReport());
  return build;
}

SuprModel MirrorFootModel(const SuprModel& model) {
  SuprModel mirrored = model;
  const int nv = model.num_vertices(), nj = model.num_joints();
  mirrored.v_template.col(0) *= -1;
  for (int v = 0; v < nv; ++v) {
    mirrored.shapedirs.row(3 * v) *= -1;
    mirrored.posedirs.row(3 * v) *= -1;
  }
  // Features of the mirrored pose are (q_x, -q_y, -q_z, w - 1): flip those columns too.
  for (int j = 0; j < nj; ++j) {
    mirrored.posedirs.col(4 * j + 1) *= -1;
    mirrored.posedirs.col(4 * j + 2) *= -1;
  }
  for (int j = 0; j < nj; ++j) mirrored.j_regressor(3 * j, 3 * nv) *= -1;
  mirrored.faces.col(1).swap(mirrored.faces.col(2));
  for (auto& name : mirrored.joint_names) {
    if (name.rfind("right_", 0) == 0) {
      name = "left_" + name.substr(6);
    } else if (name.rfind("left_", 0) == 0) {
      name = "right_" + name.substr(5);
    }
  }
  if (mirrored.name.find("right") != std::string::npos) {
    mirrored.name.replace(mirrored.name.find("right"), 5, "left");
  } else if (mirrored.name.find("left") != std::string::npos) {
    mirrored.name.replace(mirrored.name.find("left"), 4, "right");
  }
  return mirrored;
}

// ---------------------------------------------------------------------------------------
// Pose correctives. For each bending joint j (all but the root) and its parent p:
//   mask m_v = min(1, 4 w_vj w_vp): the vertices that blend across the joint;
//   for sample rotations theta_s of joint j alone (about x, y and z, +-0.2 to +-0.6 rad),
//   the LBS volume loss dV_s = V(rest) - V(theta_s) and the offset delta_s along the rest
//   normals n_v, weighted by m_v, that restores it: delta_s = dV_s / sum_v m_v A_v (A_v the
//   vertex area), refined once with the exact volume;
//   k_j = argmin sum_s (delta_s - k . f_j(theta_s))^2, f_j the joint's 4 quaternion features;
//   posedirs[3v + a, 4j + c] = m_v n_v[a] k_j[c].
// Volumes are signed volumes about the centre of the leg cut, which stays fixed (its weights
// are the root's), so the opening contributes nothing.
namespace {

double MeshVolume(const Eigen::Ref<const SuprPoints<double>>& vertices, const FaceMatrix& faces,
                  const Eigen::Vector3d& origin) {
  double volume = 0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0)).transpose() - origin;
    const Eigen::Vector3d b = vertices.row(faces(f, 1)).transpose() - origin;
    const Eigen::Vector3d c = vertices.row(faces(f, 2)).transpose() - origin;
    volume += a.dot(b.cross(c)) / 6;
  }
  return volume;
}

// Area-weighted vertex normals and one third of the adjacent face areas.
void VertexNormalsAndAreas(const VertexMatrix& vertices, const FaceMatrix& faces,
                           VertexMatrix& normals, Eigen::VectorXd& areas) {
  normals = VertexMatrix::Zero(vertices.rows(), 3);
  areas = Eigen::VectorXd::Zero(vertices.rows());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0)).transpose();
    const Eigen::Vector3d n = (vertices.row(faces(f, 1)).transpose() - a)
                                  .cross(vertices.row(faces(f, 2)).transpose() - a);
    for (int k = 0; k < 3; ++k) {
      normals.row(faces(f, k)) += n.transpose();
      areas(faces(f, k)) += n.norm() / 6;
    }
  }
  normals.rowwise().normalize();
}

SuprPoints<double> Pose(const SuprModel& model, int joint, const Eigen::Vector3d& axis_angle) {
  std::vector<double> pose(3 * model.num_joints(), 0.0);
  for (int a = 0; a < 3; ++a) pose[3 * joint + a] = axis_angle(a);
  return SuprForward<double>(model, std::span<const double>(pose), std::span<const double>(),
                             std::span<const double>())
      .vertices;
}

Eigen::MatrixXd FitPoseCorrectives(const SuprModel& model) {
  const int nv = model.num_vertices(), nj = model.num_joints();
  Eigen::MatrixXd posedirs = Eigen::MatrixXd::Zero(3 * nv, 4 * nj);
  VertexMatrix normals;
  Eigen::VectorXd areas;
  VertexNormalsAndAreas(model.v_template, model.faces, normals, areas);
  // The leg cut's centre: the mean of the vertices that follow the root alone.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  int count = 0;
  for (int v = 0; v < nv; ++v) {
    if (model.weights(v, 0) == 1.0) origin += model.v_template.row(v).transpose(), ++count;
  }
  origin /= std::max(count, 1);
  const double rest_volume = MeshVolume(model.v_template, model.faces, origin);
  SuprModel trial = model;
  for (int j = 1; j < nj; ++j) {
    const int parent = model.parents[j];
    Eigen::VectorXd mask(nv);
    for (int v = 0; v < nv; ++v) {
      const double m = std::min(1.0, 4 * model.weights(v, j) * model.weights(v, parent));
      mask(v) = m < 0.02 ? 0.0 : m;
    }
    const double support = mask.dot(areas);
    if (support <= 0) continue;
    std::vector<Eigen::Vector4d> features;
    std::vector<double> deltas;
    for (int axis = 0; axis < 3; ++axis) {
      for (const double angle : {-0.6, -0.4, -0.2, 0.2, 0.4, 0.6}) {
        const Eigen::Vector3d theta = angle * Eigen::Vector3d::Unit(axis);
        trial.posedirs.setZero();
        double delta =
            (rest_volume - MeshVolume(Pose(trial, j, theta), model.faces, origin)) / support;
        // One secant refinement with the exact volume of the corrected pose.
        Eigen::Vector4d f;
        Eigen::Matrix3d unused;
        SuprJointRotation(theta.data(), unused.data(), f.data());
        trial.posedirs.col(4 * j + 3) = Eigen::Map<const Eigen::VectorXd>(
            VertexMatrix((normals.array().colwise() * mask.array()) * delta).data(), 3 * nv);
        trial.posedirs.col(4 * j + 3) /= f(3) != 0 ? f(3) : 1.0;
        const double corrected = MeshVolume(Pose(trial, j, theta), model.faces, origin);
        const double posed = rest_volume - delta * support;
        if (std::abs(corrected - posed) > 1e-12) {
          delta *= (rest_volume - posed) / (corrected - posed);
        }
        features.push_back(f);
        deltas.push_back(delta);
      }
    }
    Eigen::MatrixXd a(features.size(), 4);
    Eigen::VectorXd b(features.size());
    for (size_t s = 0; s < features.size(); ++s)
      a.row(s) = features[s].transpose(), b(s) = deltas[s];
    const Eigen::Vector4d k = (a.transpose() * a).ldlt().solve(a.transpose() * b);
    for (int v = 0; v < nv; ++v) {
      if (mask(v) == 0) continue;
      for (int axis = 0; axis < 3; ++axis) {
        for (int c = 0; c < 4; ++c) {
          posedirs(3 * v + axis, 4 * j + c) = mask(v) * normals(v, axis) * k(c);
        }
      }
    }
  }
  return posedirs;
}

}  // namespace
}  // namespace footscan
