#include "fitting/contact_labels.h"

#include <cmath>
#include <numeric>
#include <string>

#include "core/error.h"
#include "core/options.h"
#include "fitting/closest_point.h"

namespace footscan {

void ContactLabelOptions::Check() const {
  OptionChecker check("ContactLabelOptions");
  check.Greater("max_distance_m", max_distance_m, 0.0);
  check.That("max_normal_angle_rad", max_normal_angle_rad,
             max_normal_angle_rad > 0.0 && max_normal_angle_rad <= M_PI, "must be in (0, pi]");
  check.GreaterEqual("min_island_vertices", min_island_vertices, 1);
  check.Greater("transfer_radius_m", transfer_radius_m, 0.0);
  check.Greater("transfer_max_height_m", transfer_max_height_m, 0.0);
  check.GreaterEqual("penetration_contact_m", penetration_contact_m, 0.0);
}

namespace {

// Union-find over vertices for the connected islands of contact vertices.
int Find(std::vector<int>& parent, int v) {
  while (parent[v] != v) v = parent[v] = parent[parent[v]];
  return v;
}

}  // namespace

ScanContact LabelScanContact(const VertexMatrix& vertices, const FaceMatrix& faces,
                             const ContactLabelOptions& options) {
  options.Check();
  const int nv = static_cast<int>(vertices.rows());
  for (int f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (faces(f, k) < 0 || faces(f, k) >= nv) {
        throw InvalidArgument("LabelScanContact: face " + std::to_string(f) + " has vertex " +
                              std::to_string(faces(f, k)) + " of a mesh with " +
                              std::to_string(nv) + " vertices");
      }
    }
  }
  const VertexMatrix normals = VertexNormals(vertices, faces);
  const double min_down = std::cos(options.max_normal_angle_rad);
  ScanContact out;
  out.labels.assign(static_cast<size_t>(nv), 0);
  for (int v = 0; v < nv; ++v) {
    const double distance = vertices(v, 2) - options.glass_z_m;
    out.labels[v] = std::abs(distance) <= options.max_distance_m && -normals(v, 2) >= min_down;
  }
  // Islands: contact vertices joined by the edges of faces whose corners are all in contact.
  std::vector<int> parent(static_cast<size_t>(nv));
  std::iota(parent.begin(), parent.end(), 0);
  for (int f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      if (out.labels[a] && out.labels[b]) parent[Find(parent, a)] = Find(parent, b);
    }
  }
  std::vector<int> island_size(static_cast<size_t>(nv), 0);
  for (int v = 0; v < nv; ++v) {
    if (out.labels[v]) ++island_size[Find(parent, v)];
  }
  for (int v = 0; v < nv; ++v) {
    if (!out.labels[v]) continue;
    const int root = Find(parent, v);
    if (island_size[root] < options.min_island_vertices) {
      out.labels[v] = 0;
      ++out.num_removed;
    } else {
      ++out.num_contact;
      if (root == v) ++out.num_islands;
    }
  }
  return out;
}

std::vector<uint8_t> TransferContact(const VertexMatrix& model_vertices,
                                     const VertexMatrix& scan_vertices,
                                     const std::vector<uint8_t>& scan_labels,
                                     const ContactLabelOptions& options) {
  options.Check();
  if (scan_labels.size() != static_cast<size_t>(scan_vertices.rows())) {
    throw InvalidArgument("TransferContact: " + std::to_string(scan_labels.size()) +
                          " labels for " + std::to_string(scan_vertices.rows()) +
                          " scan vertices");
  }
  int count = 0;
  for (uint8_t label : scan_labels) count += label ? 1 : 0;
  VertexMatrix contact_points(count, 3);
  for (int v = 0, k = 0; v < scan_vertices.rows(); ++v) {
    if (scan_labels[v]) contact_points.row(k++) = scan_vertices.row(v);
  }
  contact_points.col(2).setZero();  // horizontal distances
  std::vector<uint8_t> labels(static_cast<size_t>(model_vertices.rows()), 0);
  if (count == 0) return labels;
  const PointKdTree tree(contact_points);
  const double radius2 = options.transfer_radius_m * options.transfer_radius_m;
  for (int v = 0; v < model_vertices.rows(); ++v) {
    const double height = model_vertices(v, 2) - options.glass_z_m;
    if (height > options.transfer_max_height_m) continue;
    if (height <= -options.penetration_contact_m) {
      labels[v] = 1;
      continue;
    }
    double d2 = 0.0;
    tree.Nearest(Eigen::Vector3d(model_vertices(v, 0), model_vertices(v, 1), 0.0), &d2);
    labels[v] = d2 <= radius2;
  }
  return labels;
}

double ContactIoU(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  if (a.size() != b.size()) {
    throw InvalidArgument("ContactIoU: label vectors of " + std::to_string(a.size()) + " and " +
                          std::to_string(b.size()) + " entries");
  }
  int inter = 0, uni = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    inter += (a[i] && b[i]) ? 1 : 0;
    uni += (a[i] || b[i]) ? 1 : 0;
  }
  return uni == 0 ? 1.0 : static_cast<double>(inter) / uni;
}

}  // namespace footscan
