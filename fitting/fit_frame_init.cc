// The scan preparation and the automatic first-frame placement of FootFitter.
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/logging.h"
#include "fitting/fit_frame.h"

namespace footscan {

namespace {

constexpr double kLowPointHeightM = 0.010;  // "sole" points for the footprint axis
constexpr double kMinFootprintAspect = 1.6;  // feet are 2.3-2.8 times as long as wide
constexpr double kFootHeightM = 0.040;       // the foot below the ankle, seen from above

// q-quantile of values (copied).
double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * (values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + static_cast<long>(k), values.end());
  return values[k];
}

// Extent of vertices along the unit 2-D axis (min, max) and their mean across it.
void AxisExtent(const VertexMatrix& v, const Eigen::Vector2d& axis, double max_z, double* lo,
                double* hi, double* across) {
  *lo = 1e9;
  *hi = -1e9;
  double sum = 0.0;
  int count = 0;
  const Eigen::Vector2d normal(-axis.y(), axis.x());
  for (int i = 0; i < v.rows(); ++i) {
    const Eigen::Vector2d p(v(i, 0), v(i, 1));
    if (v(i, 2) > max_z) continue;
    *lo = std::min(*lo, axis.dot(p));
    *hi = std::max(*hi, axis.dot(p));
    sum += normal.dot(p);
    ++count;
  }
  *across = count > 0 ? sum / count : 0.0;
}

// The scan below `top_m` (world z): the faces with all three vertices below it, and their
// vertices, renumbered. A reconstruction includes the leg up to the scan volume's top; the foot
// model ends at its leg cut, so what is above is not data for it.
void CropScanTop(const VertexMatrix& vertices, const FaceMatrix& faces, double top_m,
                 VertexMatrix* out_vertices, FaceMatrix* out_faces) {
  if (!(vertices.col(2).maxCoeff() > top_m)) {
    *out_vertices = vertices;
    *out_faces = faces;
    return;
  }
  // Faces with all three vertices below the top; then only the vertices they use (a vertex
  // without a face has no normal).
  const int num_vertices = static_cast<int>(vertices.rows());
  std::vector<int> kept_faces;
  std::vector<int> index(static_cast<size_t>(num_vertices), -1);
  for (int f = 0; f < faces.rows(); ++f) {
    bool inside = true;
    for (int k = 0; k < 3; ++k) {
      const int v = faces(f, k);
      inside = inside && v >= 0 && v < num_vertices && vertices(v, 2) <= top_m;
    }
    if (!inside) continue;
    kept_faces.push_back(f);
    for (int k = 0; k < 3; ++k) index[static_cast<size_t>(faces(f, k))] = 0;
  }
  int kept = 0;
  for (int& i : index) {
    if (i == 0) i = kept++;
  }
  out_vertices->resize(kept, 3);
  for (int v = 0; v < num_vertices; ++v) {
    const int k = index[static_cast<size_t>(v)];
    if (k >= 0) out_vertices->row(k) = vertices.row(v);
  }
  out_faces->resize(static_cast<int>(kept_faces.size()), 3);
  for (size_t r = 0; r < kept_faces.size(); ++r) {
    for (int k = 0; k < 3; ++k) {
      (*out_faces)(static_cast<int>(r), k) = index[static_cast<size_t>(faces(kept_faces[r], k))];
    }
  }
}

}  // namespace

PreparedScan PrepareScan(const VertexMatrix& vertices, const FaceMatrix& faces,
                         const FitOptions& options) {
  options.Check();
  if (vertices.rows() == 0) throw InvalidArgument("the scan is empty (no vertices)");
  if (faces.rows() == 0) {
    throw InvalidArgument("the scan has " + std::to_string(vertices.rows()) +
                          " vertices but no faces: the fit needs a mesh for its normals");
  }
  if (!vertices.allFinite()) throw InvalidArgument("the scan has non-finite vertex coordinates");
  PreparedScan scan;
  CropScanTop(vertices, faces, options.scan_top_m, &scan.vertices, &scan.faces);
  if (scan.faces.rows() == 0) {
    throw InvalidArgument("the scan has no faces below the leg cut (FitOptions::scan_top_m = " +
                          std::to_string(options.scan_top_m) + " m)");
  }
  scan.normals = VertexNormals(scan.vertices, scan.faces);
  scan.tree = std::make_shared<PointKdTree>(scan.vertices);
  scan.contact = LabelScanContact(scan.vertices, scan.faces, options.contact);
  scan.max_z_m = scan.vertices.col(2).maxCoeff();
  // A fixed, evenly strided subsample of the vertices that have a normal.
  std::vector<int> usable;
  for (int v = 0; v < scan.vertices.rows(); ++v) {
    if (scan.normals.row(v).squaredNorm() > 0.5) usable.push_back(v);
  }
  const size_t n = usable.size(), want = static_cast<size_t>(options.max_scan_points);
  if (n <= want) {
    scan.sample = usable;
  } else {
    for (size_t k = 0; k < want; ++k) scan.sample.push_back(usable[k * n / want]);
  }
  return scan;
}

FootFitParams FootFitter::Initialize(const PreparedScan& scan, const Eigen::VectorXd* betas) const {
  if (scan.vertices.rows() == 0) throw InvalidArgument("the scan is empty (no vertices)");
  // 1. Footprint: the scan's points near the glass, their principal axis.
  std::vector<Eigen::Vector2d> low;
  for (int v = 0; v < scan.vertices.rows(); ++v) {
    if (scan.vertices(v, 2) < kLowPointHeightM) low.emplace_back(scan.vertices(v, 0), scan.vertices(v, 1));
  }
  if (low.size() < 20) {
    throw NumericalError("no sole on the glass: " + std::to_string(low.size()) + " of " +
                         std::to_string(scan.vertices.rows()) +
                         " scan vertices lie within 10 mm of the glass top (z = 0); is the "
                         "scan in the world frame and in metres, and is a foot standing on it?");
  }
  // The principal axis of the footprint; with the heel raised only the forefoot touches, so
  // then the foot below the ankle (kFootHeightM) gives the axis.
  auto principal = [](const std::vector<Eigen::Vector2d>& points, double* aspect) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : points) mean += p;
    mean /= static_cast<double>(points.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    *aspect = std::sqrt(eig.eigenvalues()[1] / std::max(eig.eigenvalues()[0], 1e-18));
    return Eigen::Vector2d(eig.eigenvectors().col(1).normalized());
  };
  double aspect = 0.0;
  Eigen::Vector2d axis = principal(low, &aspect);
  if (aspect < kMinFootprintAspect) {
    std::vector<Eigen::Vector2d> foot;
    for (int v = 0; v < scan.vertices.rows(); ++v) {
      if (scan.vertices(v, 2) < kFootHeightM) foot.emplace_back(scan.vertices(v, 0), scan.vertices(v, 1));
    }
    axis = principal(foot, &aspect);
  }
  if (aspect < kMinFootprintAspect) {
    throw NumericalError("the footprint on the glass is not elongated (length/width ratio of " +
                         std::to_string(aspect).substr(0, 4) + ", a foot has over 2): the scan "
                         "does not look like a foot");
  }
  // 2. Heel end: the leg stands above the heel, so that end's high points are higher.
  std::vector<double> along(static_cast<size_t>(scan.vertices.rows()));
  double lo = 1e9, hi = -1e9;
  for (int v = 0; v < scan.vertices.rows(); ++v) {
    along[v] = axis.dot(Eigen::Vector2d(scan.vertices(v, 0), scan.vertices(v, 1)));
    lo = std::min(lo, along[v]);
    hi = std::max(hi, along[v]);
  }
  std::vector<double> z_first, z_last;
  for (int v = 0; v < scan.vertices.rows(); ++v) {
    const double f = (along[v] - lo) / std::max(hi - lo, 1e-9);
    if (f < 0.35) z_first.push_back(scan.vertices(v, 2));
    if (f > 0.65) z_last.push_back(scan.vertices(v, 2));
  }
  if (Quantile(z_last, 0.95) > Quantile(z_first, 0.95)) axis = -axis;
  // 3. The mean foot (beta_1 scaled to the scan's length) turned onto the axis and placed.
  FootFitParams params = FootFitParams::Zero(*model_, options_.num_betas);
  params.rotation = Eigen::Vector3d(0, 0, std::atan2(axis.y(), axis.x()));
  double scan_lo, scan_hi, scan_across;
  AxisExtent(scan.vertices, axis, kLowPointHeightM * 4, &scan_lo, &scan_hi, &scan_across);
  auto model_extent = [&](const FootFitParams& p, double* mlo, double* mhi, double* macross) {
    VertexMatrix v = FootWorldVertices(*evaluator_, p);
    const double min_z = v.col(2).minCoeff();
    v.col(2).array() -= min_z;
    AxisExtent(v, axis, kLowPointHeightM * 4, mlo, mhi, macross);
  };
  double mlo, mhi, macross;
  model_extent(params, &mlo, &mhi, &macross);
  if (betas != nullptr) {
    if (betas->size() != options_.num_betas) {
      throw InvalidArgument("FootFitter::Initialize: " + std::to_string(betas->size()) +
                            " shape coefficients given, the fit uses " +
                            std::to_string(options_.num_betas));
    }
    params.betas = *betas;
    model_extent(params, &mlo, &mhi, &macross);
  } else if (options_.num_betas >= 1) {
    FootFitParams longer = params;
    longer.betas[0] = 1.0;
    double llo, lhi, lacross;
    model_extent(longer, &llo, &lhi, &lacross);
    const double per_beta = (lhi - llo) - (mhi - mlo);
    if (std::abs(per_beta) > 1e-6) {
      params.betas[0] = std::clamp(((scan_hi - scan_lo) - (mhi - mlo)) / per_beta, -3.0, 3.0);
      model_extent(params, &mlo, &mhi, &macross);
    }
  }
  const VertexMatrix placed = FootWorldVertices(*evaluator_, params);
  const Eigen::Vector2d normal(-axis.y(), axis.x());
  const Eigen::Vector2d shift =
      axis * (0.5 * (scan_lo + scan_hi) - 0.5 * (mlo + mhi)) + normal * (scan_across - macross);
  params.translation = Eigen::Vector3d(shift.x(), shift.y(), -placed.col(2).minCoeff());
  FOOTSCAN_LOG_DEBUG("fitting", "init: axis ({:.3f}, {:.3f}), footprint aspect {:.2f}, beta_1 {:.2f}",
                     axis.x(), axis.y(), aspect, options_.num_betas > 0 ? params.betas[0] : 0.0);
  return params;
}

}  // namespace footscan
