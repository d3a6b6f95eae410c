#include "sim/fit_eval_scan.h"

#include <random>

#include "core/options.h"
#include "fitting/closest_point.h"

namespace footscan {

void SimulatedScanOptions::Check() const {
  OptionChecker check("SimulatedScanOptions");
  check.GreaterEqual("noise_m", noise_m, 0.0);
  check.GreaterEqual("num_holes", num_holes, 0);
  check.Greater("hole_radius_m", hole_radius_m, 0.0);
  check.Greater("top_cut_m", top_cut_m, 0.0);
}

SimulatedScan MakeSimulatedScan(const VertexMatrix& fine_vertices, const FaceMatrix& fine_faces,
                                const SimulatedScanOptions& options) {
  options.Check();
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> noise(0.0, options.noise_m);
  const int nv = static_cast<int>(fine_vertices.rows());
  const VertexMatrix normals = VertexNormals(fine_vertices, fine_faces);
  std::vector<uint8_t> removed(static_cast<size_t>(nv), 0);
  for (int v = 0; v < nv; ++v) removed[v] = fine_vertices(v, 2) > options.top_cut_m;
  std::uniform_int_distribution<int> pick(0, nv - 1);
  for (int h = 0; h < options.num_holes; ++h) {
    int centre = pick(rng);
    while (removed[centre]) centre = pick(rng);
    for (int v = 0; v < nv; ++v) {
      if ((fine_vertices.row(v) - fine_vertices.row(centre)).norm() < options.hole_radius_m) {
        removed[v] = 1;
      }
    }
  }
  SimulatedScan scan;
  std::vector<int> new_index(static_cast<size_t>(nv), -1);
  std::vector<Eigen::Vector3i> faces;
  for (int f = 0; f < fine_faces.rows(); ++f) {
    if (removed[fine_faces(f, 0)] || removed[fine_faces(f, 1)] || removed[fine_faces(f, 2)]) {
      continue;
    }
    Eigen::Vector3i face;
    for (int k = 0; k < 3; ++k) {
      int& index = new_index[fine_faces(f, k)];
      if (index < 0) {
        index = static_cast<int>(scan.source_vertex.size());
        scan.source_vertex.push_back(fine_faces(f, k));
      }
      face[k] = index;
    }
    faces.push_back(face);
  }
  scan.vertices.resize(static_cast<int>(scan.source_vertex.size()), 3);
  for (size_t i = 0; i < scan.source_vertex.size(); ++i) {
    const int v = scan.source_vertex[i];
    scan.vertices.row(static_cast<int>(i)) = fine_vertices.row(v) + noise(rng) * normals.row(v);
  }
  scan.faces.resize(static_cast<int>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) scan.faces.row(static_cast<int>(f)) = faces[f];
  return scan;
}

SimulatedScanFrame SimulateScanFrame(const Subject& subject, const MotionFrame& motion,
                                     const SimulatedScanOptions& options) {
  SimulatedScanFrame out;
  out.frame = SimulateFootFrame(subject, motion);
  out.scan = MakeSimulatedScan(out.frame.deformation.fine_vertices, subject.subdivision->fine_faces,
                               options);
  return out;
}

}  // namespace footscan
