#include "sim/fit_eval.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "fitting/closest_point.h"

namespace footscan {

namespace {

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double position = q * static_cast<double>(values.size() - 1);
  const size_t k = static_cast<size_t>(position);
  if (k + 1 >= values.size()) return values.back();
  return values[k] + (position - static_cast<double>(k)) * (values[k + 1] - values[k]);
}

double Mean(const std::vector<double>& values) {
  double sum = 0;
  for (double v : values) sum += v;
  return values.empty() ? 0.0 : sum / static_cast<double>(values.size());
}

}  // namespace

SurfaceError MeasureSurfaceError(const VertexMatrix& fitted, const VertexMatrix& truth_vertices,
                                 const FaceMatrix& truth_faces,
                                 const std::vector<uint8_t>& truth_contact) {
  if (fitted.rows() == 0 || truth_vertices.rows() == 0 || truth_faces.rows() == 0) {
    throw InvalidArgument("MeasureSurfaceError: empty fitted or true mesh");
  }
  if (truth_contact.size() != static_cast<size_t>(truth_vertices.rows())) {
    throw InvalidArgument("MeasureSurfaceError: " + std::to_string(truth_contact.size()) +
                          " contact labels for " + std::to_string(truth_vertices.rows()) +
                          " true vertices");
  }
  const MeshClosestPoint closest(truth_vertices, truth_faces, 6);
  std::vector<double> all, contact;
  for (int v = 0; v < fitted.rows(); ++v) {
    const SurfacePoint sp = closest.Query(fitted.row(v).transpose());
    all.push_back(sp.distance);
    bool in_contact = false;
    for (int c = 0; c < 3; ++c) in_contact = in_contact || truth_contact[truth_faces(sp.face, c)];
    if (in_contact) contact.push_back(sp.distance);
  }
  SurfaceError out;
  out.num_vertices = static_cast<int>(all.size());
  out.num_contact_vertices = static_cast<int>(contact.size());
  out.mean_m = Mean(all);
  out.p95_m = Percentile(all, 0.95);
  out.max_m = *std::max_element(all.begin(), all.end());
  out.contact_mean_m = Mean(contact);
  out.contact_p95_m = Percentile(contact, 0.95);
  return out;
}

}  // namespace footscan
