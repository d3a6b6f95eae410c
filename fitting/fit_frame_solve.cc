// The ICP loop of FootFitter: correspondences, the Ceres problem, convergence, residuals.
#include <ceres/ceres.h>
#include <ceres/normal_prior.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "core/error.h"
#include "core/logging.h"
#include "fitting/fit_frame.h"

namespace footscan {

struct FootFitter::Problem {
  const PreparedScan* scan = nullptr;
  FootFitParams params;
  VertexMatrix model_vertices, surface_vertices, surface_normals;
  std::vector<uint8_t> contact;          // model vertices
  std::vector<uint8_t> surface_contact;  // sampled surface vertices (model_sample order)
  std::vector<SurfaceRow> rows;
  std::vector<int> model_sample;         // surface vertices of the model -> scan rows
  const VertexMatrix* rest_offsets = nullptr;  // the deformer stage's (constant), or null
  std::shared_ptr<const MeshClosestPoint> closest;  // on surface_vertices, of the last update
};

namespace {

// One row's coefficient 3-vectors per model vertex: a dense scratch array with the list of
// the vertices touched (a row touches some tens of the model's vertices).
class RowBuilder {
 public:
  explicit RowBuilder(int num_vertices)
      : sum_(static_cast<size_t>(num_vertices), Eigen::Vector3d::Zero()),
        used_(static_cast<size_t>(num_vertices), 0) {}

  // Adds weight * n * (surface vertex s as a combination of model vertices).
  void AddSurfaceVertex(const SubdivisionMap& surface, int s, double weight,
                        const Eigen::Vector3d& n) {
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(surface.fine_from_coarse,
                                                                         s);
         it; ++it) {
      const int v = static_cast<int>(it.col());
      if (!used_[v]) {
        used_[v] = 1;
        touched_.push_back(v);
      }
      sum_[v] += weight * it.value() * n;
    }
  }

  // The row of the accumulated coefficients; the builder is empty again afterwards.
  SurfaceRow Take(double offset, double weight, SurfaceRow::Kind kind) {
    SurfaceRow row;
    row.kind = kind;
    row.weight = weight;
    row.offset = offset;
    row.vertices = touched_;
    row.coefficients.reserve(touched_.size());
    for (const int v : touched_) {
      row.coefficients.push_back(sum_[v]);
      sum_[v].setZero();
      used_[v] = 0;
    }
    touched_.clear();
    return row;
  }

 private:
  std::vector<Eigen::Vector3d> sum_;
  std::vector<uint8_t> used_;
  std::vector<int> touched_;
};

}  // namespace

void FootFitter::UpdateModel(Problem& problem) const {
  problem.model_vertices = FootWorldVertices(*evaluator_, problem.params, problem.rest_offsets);
  problem.surface_vertices = surface_.Apply(problem.model_vertices);
  problem.surface_normals = VertexNormals(problem.surface_vertices, surface_.fine_faces);
  problem.contact = TransferContact(problem.model_vertices, problem.scan->vertices,
                                    problem.scan->contact.labels, options_.contact);
}

void FootFitter::UpdateCorrespondences(Problem& problem) const {
  const PreparedScan& scan = *problem.scan;
  const double sigma = options_.data_sigma_m, max_d = options_.max_correspondence_m;
  problem.rows.clear();
  // Scan -> model surface: closest point on the surface triangles, the surface normal there.
  problem.closest =
      std::make_shared<const MeshClosestPoint>(problem.surface_vertices, surface_.fine_faces, 4);
  const MeshClosestPoint& closest = *problem.closest;
  RowBuilder builder(model_->num_vertices());
  const double scan_weight = 1.0 / (sigma * std::sqrt(std::max<size_t>(1, scan.sample.size())));
  for (int i : scan.sample) {
    const Eigen::Vector3d p = scan.vertices.row(i).transpose();
    const SurfacePoint sp = closest.Query(p);
    if (sp.face < 0 || sp.distance > max_d) continue;
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (int c = 0; c < 3; ++c) {
      n += sp.weights[c] * problem.surface_normals.row(surface_.fine_faces(sp.face, c)).transpose();
    }
    if (n.norm() < 1e-9) continue;
    n.normalize();
    for (int c = 0; c < 3; ++c) {
      builder.AddSurfaceVertex(surface_, surface_.fine_faces(sp.face, c), sp.weights[c], n);
    }
    problem.rows.push_back(builder.Take(n.dot(p), scan_weight, SurfaceRow::Kind::kRobust));
  }
  // Model surface -> scan (below the scan's top cut) and the glass rows outside the contact.
  const double model_weight =
      std::sqrt(options_.model_to_scan_weight) /
      (sigma * std::sqrt(std::max<size_t>(1, problem.model_sample.size())));
  const double glass_weight =
      options_.glass_weight / (sigma * std::sqrt(std::max<size_t>(1, problem.model_sample.size())));
  VertexMatrix sampled(static_cast<int>(problem.model_sample.size()), 3);
  for (size_t k = 0; k < problem.model_sample.size(); ++k) {
    sampled.row(static_cast<int>(k)) = problem.surface_vertices.row(problem.model_sample[k]);
  }
  problem.surface_contact =
      TransferContact(sampled, scan.vertices, scan.contact.labels, options_.contact);
  const double top = scan.max_z_m - 0.005;
  for (size_t k = 0; k < problem.model_sample.size(); ++k) {
    const int s = problem.model_sample[k];
    const Eigen::Vector3d x = problem.surface_vertices.row(s).transpose();
    if (options_.glass_weight > 0 && !problem.surface_contact[k]) {
      builder.AddSurfaceVertex(surface_, s, 1.0, Eigen::Vector3d::UnitZ());
      problem.rows.push_back(
          builder.Take(options_.contact.glass_z_m, glass_weight, SurfaceRow::Kind::kGlass));
    }
    if (options_.model_to_scan_weight <= 0 || x.z() > top) continue;
    double d2 = 0.0;
    const int q = scan.tree->Nearest(x, &d2);
    if (q < 0 || d2 > max_d * max_d) continue;
    const Eigen::Vector3d n = scan.normals.row(q).transpose();
    if (n.squaredNorm() < 0.5) continue;
    builder.AddSurfaceVertex(surface_, s, 1.0, n);
    problem.rows.push_back(builder.Take(n.dot(scan.vertices.row(q).transpose()), model_weight,
                                        SurfaceRow::Kind::kRobust));
  }
}

FitResiduals FootFitter::MeasureResiduals(const Problem& problem) const {
  FitResiduals out;
  const PreparedScan& scan = *problem.scan;
  // The closest-point structure of the last correspondence update (same surface).
  const MeshClosestPoint& closest = *problem.closest;
  double sum = 0, sum2 = 0;
  int inliers = 0;
  for (int i : scan.sample) {
    const double d = closest.Query(scan.vertices.row(i).transpose()).distance;
    sum += d;
    sum2 += d * d;
    inliers += d <= 0.005 ? 1 : 0;
  }
  out.num_scan_points = static_cast<int>(scan.sample.size());
  out.scan_to_model_mean_m = sum / std::max(1, out.num_scan_points);
  out.scan_to_model_rms_m = std::sqrt(sum2 / std::max(1, out.num_scan_points));
  out.inlier_fraction = static_cast<double>(inliers) / std::max(1, out.num_scan_points);
  double model2 = 0;
  const double top = scan.max_z_m - 0.005;
  for (size_t k = 0; k < problem.model_sample.size(); ++k) {
    const Eigen::Vector3d x = problem.surface_vertices.row(problem.model_sample[k]).transpose();
    if (!problem.surface_contact.empty() && !problem.surface_contact[k]) {
      out.below_glass_max_m = std::max(out.below_glass_max_m, options_.contact.glass_z_m - x.z());
    }
    if (x.z() > top) continue;
    double d2 = 0;
    scan.tree->Nearest(x, &d2);
    model2 += d2;
    ++out.num_model_points;
  }
  out.model_to_scan_rms_m = std::sqrt(model2 / std::max(1, out.num_model_points));
  return out;
}

std::vector<FrameFit> FootFitter::FitFrames(const std::vector<const PreparedScan*>& scans,
                                            std::vector<FootFitParams> starts,
                                            const FootFitParams* previous, bool fit_shape,
                                            const VertexMatrix* rest_offsets,
                                            int max_outer_iterations) const {
  const auto t0 = std::chrono::steady_clock::now();
  if (scans.empty() || scans.size() != starts.size()) {
    throw InvalidArgument("FootFitter: " + std::to_string(scans.size()) + " scans and " +
                          std::to_string(starts.size()) + " starting points");
  }
  const int nb = options_.num_betas;
  const int num_surface = surface_.num_fine_vertices();
  std::vector<int> model_sample;
  const int want = std::min(options_.max_model_points, num_surface);
  for (int k = 0; k < want; ++k) {
    model_sample.push_back(static_cast<int>(static_cast<long>(k) * num_surface / want));
  }
  const auto vertex_jacobian = std::make_shared<const FootVertexJacobian>(*model_);
  std::vector<Problem> problems(scans.size());
  Eigen::VectorXd betas = starts[0].betas;
  if (betas.size() != nb) betas = Eigen::VectorXd::Zero(nb);
  for (size_t f = 0; f < scans.size(); ++f) {
    problems[f].scan = scans[f];
    problems[f].params = starts[f];
    problems[f].params.betas = betas;
    problems[f].model_sample = model_sample;
    problems[f].rest_offsets = rest_offsets;
    UpdateModel(problems[f]);
  }
  int outer = 0, solver_iterations = 0;
  double final_cost = 0;
  const int max_outer =
      max_outer_iterations > 0 ? max_outer_iterations : options_.max_outer_iterations;
  for (; outer < max_outer; ++outer) {
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem ceres_problem(problem_options);
    // The first update of a first frame is rigid: the placement may be centimetres off.
    const bool rigid_only = outer == 0 && previous == nullptr && fit_shape;
    for (Problem& problem : problems) {
      UpdateCorrespondences(problem);
      if (problem.rows.empty()) {
        throw NumericalError("no scan point lies within " +
                             std::to_string(options_.max_correspondence_m * 1000) +
                             " mm of the model: the scan does not look like this foot");
      }
      FootFitParams& p = problem.params;
      std::vector<double*> blocks = {p.rotation.data(), p.translation.data(), p.pose.data()};
      if (nb > 0) blocks.push_back(betas.data());
      ceres_problem.AddResidualBlock(
          new FootSurfaceCost(*model_, evaluator_, problem.rows, nb, options_.robust_scale_m,
                              rest_offsets != nullptr ? *rest_offsets : VertexMatrix(),
                              vertex_jacobian),
          nullptr, blocks);
      const int np = static_cast<int>(p.pose.size());
      if (options_.pose_prior_weight > 0) {
        ceres_problem.AddResidualBlock(
            new ceres::NormalPrior(options_.pose_prior_weight * Eigen::MatrixXd::Identity(np, np),
                                   Eigen::VectorXd::Zero(np)),
            nullptr, p.pose.data());
      }
      if (options_.joint_limit_weight > 0) {
        ceres_problem.AddResidualBlock(
            JointLimitCost::Create(limit_low_, limit_high_, options_.joint_limit_weight), nullptr,
            p.pose.data());
      }
      if (previous != nullptr && options_.temporal_weight > 0) {
        ceres_problem.AddResidualBlock(
            new ceres::NormalPrior(options_.temporal_weight * Eigen::MatrixXd::Identity(np, np),
                                   previous->pose),
            nullptr, p.pose.data());
      }
      if (rigid_only) ceres_problem.SetParameterBlockConstant(p.pose.data());
    }
    if (nb > 0) {
      if (options_.shape_prior_weight > 0) {
        ceres_problem.AddResidualBlock(
            new ceres::NormalPrior(options_.shape_prior_weight * Eigen::MatrixXd::Identity(nb, nb),
                                   Eigen::VectorXd::Zero(nb)),
            nullptr, betas.data());
      }
      if (!fit_shape || rigid_only) ceres_problem.SetParameterBlockConstant(betas.data());
    }
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    solver_options.max_num_iterations = options_.max_solver_iterations;
    solver_options.num_threads = 1;
    solver_options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &ceres_problem, &summary);
    solver_iterations += static_cast<int>(summary.iterations.size());
    final_cost = summary.final_cost;
    double moved = 0.0;
    for (Problem& problem : problems) {
      problem.params.betas = betas;
      const VertexMatrix before = problem.model_vertices;
      UpdateModel(problem);
      moved = std::max(moved, (problem.model_vertices - before).rowwise().norm().maxCoeff());
    }
    if (moved < options_.convergence_m && !rigid_only) {
      ++outer;
      break;
    }
  }
  std::vector<FrameFit> fits(problems.size());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (size_t f = 0; f < problems.size(); ++f) {
    Problem& problem = problems[f];
    UpdateCorrespondences(problem);  // final contact labels of the sampled surface
    FrameFit& fit = fits[f];
    fit.params = problem.params;
    fit.model_vertices = problem.model_vertices;
    fit.surface_vertices = problem.surface_vertices;
    fit.contact = problem.contact;
    fit.scan_contact = problem.scan->contact;
    fit.residuals = MeasureResiduals(problem);
    fit.residuals.final_cost = final_cost;
    fit.residuals.outer_iterations = outer;
    fit.residuals.solver_iterations = solver_iterations;
    fit.seconds = seconds / static_cast<double>(problems.size());
    if (fit.residuals.inlier_fraction < 0.7) {
      throw NumericalError("the fitted foot explains only " +
                           std::to_string(static_cast<int>(100 * fit.residuals.inlier_fraction)) +
                           " % of the scan points within 5 mm (RMS " +
                           std::to_string(fit.residuals.scan_to_model_rms_m * 1000).substr(0, 5) +
                           " mm): the scan does not look like a foot of this model");
    }
  }
  return fits;
}

}  // namespace footscan
