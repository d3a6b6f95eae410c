// Registration of a scan in the model's topology and the rest-pose training targets
// (deformer_targets.h).
#include "fitting/deformer_targets.h"

#include <Eigen/SparseCholesky>

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "core/error.h"
#include "core/options.h"
#include "fitting/closest_point.h"

namespace footscan {

void RegistrationOptions::Check() const {
  OptionChecker check("RegistrationOptions");
  check.GreaterEqual("iterations", iterations, 1);
  check.GreaterEqual("max_scan_points", max_scan_points, 10);
  check.GreaterEqual("max_surface_points", max_surface_points, 0);
  check.Greater("max_correspondence_m", max_correspondence_m, 0.0);
  check.Greater("robust_scale_m", robust_scale_m, 0.0);
  check.GreaterEqual("smoothness_weight", smoothness_weight, 0.0);
  check.Greater("damping_weight", damping_weight, 0.0);
  check.GreaterEqual("top_margin_m", top_margin_m, 0.0);
}

void DeformerTargetOptions::Check() const {
  registration.Check();
  fit.Check();
  OptionChecker check("DeformerTargetOptions");
  check.GreaterEqual("num_shape", num_shape, 0);
}

namespace {

using SparseRows = Eigen::SparseMatrix<double, Eigen::RowMajor>;
using Triplets = std::vector<Eigen::Triplet<double>>;

// One data row: n . (sum_k a_k (x_k + d_k)) = n . p, as coefficients over the 3V unknowns.
struct DataRow {
  std::vector<std::pair<int, double>> surface;  // (surface vertex, weight)
  Eigen::Vector3d normal;
  Eigen::Vector3d target;
};

// Residual of a row on the current registered surface.
double RowResidual(const DataRow& row, const VertexMatrix& surface_vertices) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (const auto& [v, w] : row.surface) s += w * surface_vertices.row(v).transpose();
  return row.normal.dot(s - row.target);
}

std::vector<DataRow> Correspondences(const SubdivisionMap& map, const VertexMatrix& surface,
                                     const PreparedScan& scan, const std::vector<int>& scan_sample,
                                     const RegistrationOptions& options) {
  std::vector<DataRow> rows;
  const MeshClosestPoint closest(surface, map.fine_faces, 4);
  const double max_d = options.max_correspondence_m;
  for (int i : scan_sample) {
    const Eigen::Vector3d p = scan.vertices.row(i).transpose();
    const SurfacePoint sp = closest.Query(p);
    if (sp.face < 0 || sp.distance > max_d) continue;
    DataRow row;
    for (int c = 0; c < 3; ++c) row.surface.emplace_back(map.fine_faces(sp.face, c), sp.weights[c]);
    row.normal = scan.normals.row(i).transpose();
    row.target = p;
    rows.push_back(std::move(row));
  }
  const int num_surface = static_cast<int>(surface.rows());
  const int want = std::min(options.max_surface_points, num_surface);
  const double top = scan.max_z_m - options.top_margin_m;
  for (int k = 0; k < want; ++k) {
    const int s = static_cast<int>(static_cast<long>(k) * num_surface / want);
    const Eigen::Vector3d x = surface.row(s).transpose();
    if (x.z() > top) continue;
    double d2 = 0.0;
    const int q = scan.tree->Nearest(x, &d2);
    if (q < 0 || d2 > max_d * max_d || scan.normals.row(q).squaredNorm() < 0.5) continue;
    DataRow row;
    row.surface.emplace_back(s, 1.0);
    row.normal = scan.normals.row(q).transpose();
    row.target = scan.vertices.row(q).transpose();
    rows.push_back(std::move(row));
  }
  return rows;
}

// The coarse mesh's undirected edges.
std::vector<std::pair<int, int>> Edges(const FaceMatrix& faces) {
  std::set<std::pair<int, int>> edges;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int a = faces(f, c), b = faces(f, (c + 1) % 3);
      edges.emplace(std::min(a, b), std::max(a, b));
    }
  }
  return {edges.begin(), edges.end()};
}

double ScanRms(const VertexMatrix& surface, const FaceMatrix& faces, const PreparedScan& scan,
               const std::vector<int>& sample) {
  const MeshClosestPoint closest(surface, faces, 4);
  double sum2 = 0.0;
  for (int i : sample) sum2 += std::pow(closest.Query(scan.vertices.row(i).transpose()).distance, 2);
  return std::sqrt(sum2 / std::max<size_t>(1, sample.size()));
}

}  // namespace

Registration RegisterScan(const SubdivisionMap& map, const FaceMatrix& model_faces,
                          const VertexMatrix& model_vertices, const PreparedScan& scan,
                          const RegistrationOptions& options) {
  options.Check();
  const int nv = static_cast<int>(model_vertices.rows());
  if (nv != map.num_coarse_vertices) {
    throw InvalidArgument("RegisterScan: " + std::to_string(nv) + " model vertices for a " +
                          std::to_string(map.num_coarse_vertices) + "-vertex surface map");
  }
  std::vector<int> usable, sample;
  for (int v = 0; v < scan.vertices.rows(); ++v) {
    if (scan.normals.row(v).squaredNorm() > 0.5) usable.push_back(v);
  }
  if (usable.empty()) throw InvalidArgument("RegisterScan: the scan has no vertex with a normal");
  const size_t want = std::min(usable.size(), static_cast<size_t>(options.max_scan_points));
  for (size_t k = 0; k < want; ++k) sample.push_back(usable[k * usable.size() / want]);

  // Regularisers, fixed over the rounds: lambda/E sum |d_j - d_k|^2 + mu/V sum |d_k|^2.
  const std::vector<std::pair<int, int>> edges = Edges(model_faces);
  Triplets regular;
  const double edge_w = options.smoothness_weight / std::max<size_t>(1, edges.size());
  for (const auto& [a, b] : edges) {
    for (int c = 0; c < 3; ++c) {
      regular.emplace_back(3 * a + c, 3 * a + c, edge_w);
      regular.emplace_back(3 * b + c, 3 * b + c, edge_w);
      regular.emplace_back(3 * a + c, 3 * b + c, -edge_w);
      regular.emplace_back(3 * b + c, 3 * a + c, -edge_w);
    }
  }
  for (int k = 0; k < 3 * nv; ++k) regular.emplace_back(k, k, options.damping_weight / nv);

  Registration out;
  out.offsets = VertexMatrix::Zero(nv, 3);
  out.model_vertices = model_vertices;
  out.surface_vertices = map.Apply(model_vertices);
  out.scan_rms_before_m = ScanRms(out.surface_vertices, map.fine_faces, scan, sample);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  for (int round = 0; round < options.iterations; ++round) {
    const std::vector<DataRow> rows =
        Correspondences(map, out.surface_vertices, scan, sample, options);
    if (rows.empty()) break;
    // Rows over the 3V unknowns d (the total offsets, so the regularisers act on them):
    // n . sum_k a_k d_k = n . (p - s(x)) + n . sum_k a_k d_k(current) -- i.e. the residual of
    // the fitted (not the registered) surface.
    const double row_w = 1.0 / static_cast<double>(rows.size());
    Triplets a;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(rows.size()));
    Eigen::VectorXd weights(static_cast<Eigen::Index>(rows.size()));
    const VertexMatrix fitted_surface = map.Apply(model_vertices);
    for (size_t i = 0; i < rows.size(); ++i) {
      const DataRow& row = rows[i];
      const double e = RowResidual(row, out.surface_vertices);
      weights[static_cast<Eigen::Index>(i)] =
          row_w / (1.0 + e * e / (options.robust_scale_m * options.robust_scale_m));
      rhs[static_cast<Eigen::Index>(i)] = -RowResidual(row, fitted_surface);
      for (const auto& [s, w] : row.surface) {
        for (SparseRows::InnerIterator it(map.fine_from_coarse, s); it; ++it) {
          for (int c = 0; c < 3; ++c) {
            a.emplace_back(static_cast<int>(i), 3 * static_cast<int>(it.col()) + c,
                           w * it.value() * row.normal[c]);
          }
        }
      }
    }
    Eigen::SparseMatrix<double> A(static_cast<Eigen::Index>(rows.size()), 3 * nv);
    A.setFromTriplets(a.begin(), a.end());
    Eigen::SparseMatrix<double> normal = A.transpose() * weights.asDiagonal() * A;
    Eigen::SparseMatrix<double> reg(3 * nv, 3 * nv);
    reg.setFromTriplets(regular.begin(), regular.end());
    normal += reg;
    const Eigen::VectorXd b = A.transpose() * weights.cwiseProduct(rhs);
    solver.compute(normal);  // the pattern changes with the correspondences
    if (solver.info() != Eigen::Success) {
      throw NumericalError("RegisterScan: the registration's normal equations are singular");
    }
    const Eigen::VectorXd d = solver.solve(b);
    out.offsets = Eigen::Map<const VertexMatrix>(d.data(), nv, 3);
    out.model_vertices = model_vertices + out.offsets;
    out.surface_vertices = map.Apply(out.model_vertices);
    out.num_rows = static_cast<int>(rows.size());
  }
  out.scan_rms_after_m = ScanRms(out.surface_vertices, map.fine_faces, scan, sample);
  return out;
}

VertexMatrix RestPoseOffsets(const SuprModel& model, const SuprEvaluator& evaluator,
                             const FootFitParams& params, const VertexMatrix& world_offsets) {
  const int nv = model.num_vertices(), nj = model.num_joints();
  if (world_offsets.rows() != nv) {
    throw InvalidArgument("RestPoseOffsets: " + std::to_string(world_offsets.rows()) +
                          " offsets for a " + std::to_string(nv) + "-vertex model");
  }
  const SuprOutput out = evaluator.Evaluate(params.ModelParams());
  const Eigen::Matrix3d model_from_world = params.WorldFromModelRotation3().transpose();
  VertexMatrix rest(nv, 3);
  for (int v = 0; v < nv; ++v) {
    Eigen::Matrix3d blended = Eigen::Matrix3d::Zero();
    for (int j = 0; j < nj; ++j) {
      const double w = model.weights(v, j);
      if (w != 0.0) blended += w * out.joint_transforms[j].leftCols<3>();
    }
    const Eigen::PartialPivLU<Eigen::Matrix3d> lu(blended);
    if (!(std::abs(lu.determinant()) > 1e-9)) {
      throw NumericalError("RestPoseOffsets: the skinning matrix of vertex " + std::to_string(v) +
                           " is singular (blended rotations cancel)");
    }
    rest.row(v) = lu.solve(model_from_world * world_offsets.row(v).transpose()).transpose();
  }
  return rest;
}

DeformerSample MakeDeformerSample(const FootFitter& fitter, bool mirrored,
                                  const PreparedScan& scan, const FootFitParams& params,
                                  const std::vector<uint8_t>& contact,
                                  const DeformerTargetOptions& options) {
  options.Check();
  const SuprModel& model = fitter.model();
  if (contact.size() != static_cast<size_t>(model.num_vertices())) {
    throw InvalidArgument("MakeDeformerSample: " + std::to_string(contact.size()) +
                          " contact labels for a " + std::to_string(model.num_vertices()) +
                          "-vertex model");
  }
  const VertexMatrix fitted = FootWorldVertices(fitter.evaluator(), params);
  DeformerSample sample;
  sample.registration =
      RegisterScan(fitter.surface(), model.faces, fitted, scan, options.registration);
  sample.rest_offsets =
      RestPoseOffsets(model, fitter.evaluator(), params, sample.registration.offsets);
  sample.pose = params.ModelParams().pose;
  if (mirrored) {
    for (Eigen::Index j = 0; 3 * j < sample.pose.size(); ++j) sample.pose.segment<2>(3 * j + 1) *= -1;
    sample.rest_offsets.col(0) *= -1.0;
  }
  sample.betas = params.betas;
  sample.contact = contact;
  return sample;
}

}  // namespace footscan
