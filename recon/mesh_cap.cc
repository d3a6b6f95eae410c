#include "recon/mesh_cap.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

namespace footscan {
namespace {

using HalfedgeHandle = TriMesh::HalfedgeHandle;
using VertexHandle = TriMesh::VertexHandle;

// Shared intersection vertices of the edges crossing the plane.
class EdgeCuts {
 public:
  EdgeCuts(std::vector<Eigen::Vector3d>& points, double height) : points_(points), h_(height) {}

  int At(int a, int b) {
    const std::pair<int, int> key = std::minmax(a, b);
    const auto found = cuts_.find(key);
    if (found != cuts_.end()) return found->second;
    const Eigen::Vector3d& pa = points_[static_cast<size_t>(key.first)];
    const Eigen::Vector3d& pb = points_[static_cast<size_t>(key.second)];
    const double t = (h_ - pa.z()) / (pb.z() - pa.z());
    Eigen::Vector3d p = pa + t * (pb - pa);
    p.z() = h_;
    points_.push_back(p);
    const int index = static_cast<int>(points_.size()) - 1;
    cuts_.emplace(key, index);
    return index;
  }

 private:
  std::vector<Eigen::Vector3d>& points_;
  double h_;
  std::map<std::pair<int, int>, int> cuts_;
};

// One boundary loop as vertex handles in the order of its boundary halfedges.
std::vector<std::vector<VertexHandle>> BoundaryLoopVertices(const TriMesh& mesh) {
  std::vector<std::vector<VertexHandle>> loops;
  std::vector<char> seen(mesh.n_halfedges(), 0);
  for (const auto h : mesh.halfedges()) {
    if (!mesh.is_boundary(h) || seen[h.idx()]) continue;
    std::vector<VertexHandle> loop;
    HalfedgeHandle g = h;
    do {
      seen[g.idx()] = 1;
      loop.push_back(mesh.from_vertex_handle(g));
      g = mesh.next_halfedge_handle(g);
    } while (g != h && !seen[g.idx()] && loop.size() <= mesh.n_halfedges());
    loops.push_back(std::move(loop));
  }
  return loops;
}

using Polygon = std::vector<Eigen::Vector2d>;

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double SignedArea(const Polygon& polygon) {
  double area = 0.0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    area += Cross(polygon[i], polygon[(i + 1) % polygon.size()]);
  }
  return 0.5 * area;
}

// Even-odd rule (Shimrat 1962).
bool Inside(const Polygon& polygon, const Eigen::Vector2d& p) {
  bool inside = false;
  for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

// Inside or on the border (a vertex on an edge blocks the ear too); the corners themselves
// do not count.
bool InTriangle(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                const Eigen::Vector2d& c, double orientation) {
  if (p == a || p == b || p == c) return false;
  return orientation * Cross(b - a, p - a) >= 0.0 && orientation * Cross(c - b, p - b) >= 0.0 &&
         orientation * Cross(a - c, p - c) >= 0.0;
}

// Ear clipping; triangles as polygon indices in the polygon's own order (so they keep its
// orientation). When no proper ear is left (a degenerate polygon) a convex corner, or any,
// is clipped, so it always terminates with n - 2 triangles.
std::vector<std::array<size_t, 3>> EarClip(const Polygon& polygon) {
  const size_t n = polygon.size();
  const double orientation = SignedArea(polygon) >= 0.0 ? 1.0 : -1.0;
  std::vector<size_t> next(n), prev(n);
  for (size_t i = 0; i < n; ++i) {
    next[i] = (i + 1) % n;
    prev[i] = (i + n - 1) % n;
  }
  const auto convex = [&](size_t i) {
    return orientation * Cross(polygon[i] - polygon[prev[i]], polygon[next[i]] - polygon[i]) > 0.0;
  };
  const auto ear = [&](size_t i) {
    if (!convex(i)) return false;
    const size_t a = prev[i], c = next[i];
    for (size_t j = next[c]; j != a; j = next[j]) {
      if (InTriangle(polygon[j], polygon[a], polygon[i], polygon[c], orientation)) return false;
    }
    return true;
  };
  std::vector<std::array<size_t, 3>> triangles;
  size_t remaining = n, current = 0;
  while (remaining > 3) {
    size_t candidate = current, tried = 0;
    while (tried < remaining && !ear(candidate)) {
      candidate = next[candidate];
      ++tried;
    }
    if (tried == remaining) {  // degenerate: the first convex corner, else the current one
      candidate = current;
      for (size_t k = 0; k < remaining && !convex(candidate); ++k) candidate = next[candidate];
    }
    triangles.push_back({prev[candidate], candidate, next[candidate]});
    next[prev[candidate]] = next[candidate];
    prev[next[candidate]] = prev[candidate];
    current = next[candidate];
    --remaining;
  }
  triangles.push_back({prev[current], current, next[current]});
  return triangles;
}

}  // namespace

CutMesh CutMeshAbove(const VertexMatrix& vertices, const FaceMatrix& faces, double height_m,
                     double snap_m) {
  std::vector<Eigen::Vector3d> points(static_cast<size_t>(vertices.rows()));
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    points[static_cast<size_t>(v)] = vertices.row(v).transpose();
    if (std::abs(points[static_cast<size_t>(v)].z() - height_m) <= snap_m) {
      points[static_cast<size_t>(v)].z() = height_m;
    }
  }
  const auto above = [&](int v) { return points[static_cast<size_t>(v)].z() > height_m; };
  EdgeCuts cuts(points, height_m);
  CutMesh result;
  std::vector<std::array<int, 3>> kept;
  kept.reserve(static_cast<size_t>(faces.rows()));
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const std::array<int, 3> face = {faces(f, 0), faces(f, 1), faces(f, 2)};
    const int num_above = above(face[0]) + above(face[1]) + above(face[2]);
    if (num_above == 0) {
      kept.push_back(face);
      continue;
    }
    if (num_above == 3) {
      ++result.removed_faces;
      continue;
    }
    ++result.cut_faces;
    // Sutherland-Hodgman against the half space z <= h: a convex polygon of 3 or 4 corners.
    std::vector<int> polygon;
    for (int c = 0; c < 3; ++c) {
      const int a = face[static_cast<size_t>(c)], b = face[static_cast<size_t>((c + 1) % 3)];
      if (!above(a)) polygon.push_back(a);
      if (above(a) == above(b)) continue;
      const int below = above(a) ? b : a;
      const int cut = points[static_cast<size_t>(below)].z() == height_m ? below : cuts.At(a, b);
      if (polygon.empty() || polygon.back() != cut) polygon.push_back(cut);
    }
    if (polygon.size() > 1 && polygon.front() == polygon.back()) polygon.pop_back();
    for (size_t k = 1; k + 1 < polygon.size(); ++k) {
      kept.push_back({polygon[0], polygon[k], polygon[k + 1]});
    }
  }
  // Only the vertices still used, in their old order.
  std::vector<int> remap(points.size(), -1);
  for (const auto& face : kept)
    for (int v : face) remap[static_cast<size_t>(v)] = 0;
  int count = 0;
  for (int& r : remap)
    if (r == 0) r = count++;
  result.vertices.resize(count, 3);
  for (size_t v = 0; v < points.size(); ++v) {
    if (remap[v] >= 0) result.vertices.row(remap[v]) = points[v].transpose();
  }
  result.faces.resize(static_cast<Eigen::Index>(kept.size()), 3);
  for (size_t f = 0; f < kept.size(); ++f) {
    for (int c = 0; c < 3; ++c) {
      result.faces(static_cast<Eigen::Index>(f), c) = remap[static_cast<size_t>(kept[f][static_cast<size_t>(c)])];
    }
  }
  return result;
}

namespace {

// Adds the ear-clipped triangles of a polygon over loop vertices (in loop order, so oriented
// like the mesh around the loop); false if OpenMesh refused one.
bool AddTriangulation(TriMesh& mesh, const std::vector<VertexHandle>& loop, const Polygon& polygon,
                      CapSummary& summary, double* area_m2) {
  bool all_added = true;
  for (const auto& t : EarClip(polygon)) {
    if (!mesh.add_face(loop[t[0]], loop[t[1]], loop[t[2]]).is_valid()) {
      all_added = false;
      continue;
    }
    ++summary.faces_added;
    if (area_m2 != nullptr) {
      *area_m2 += 0.5 * std::abs(Cross(polygon[t[1]] - polygon[t[0]], polygon[t[2]] - polygon[t[0]]));
    }
  }
  return all_added;
}

// The loop projected onto its least-squares plane (smallest principal axis as the normal).
Polygon ProjectOntoBestPlane(const TriMesh& mesh, const std::vector<VertexHandle>& loop) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> points;
  for (const VertexHandle v : loop) {
    points.emplace_back(mesh.point(v)[0], mesh.point(v)[1], mesh.point(v)[2]);
    centre += points.back();
  }
  centre /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) scatter += (p - centre) * (p - centre).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  const Eigen::Vector3d u = solver.eigenvectors().col(2), w = solver.eigenvectors().col(1);
  Polygon polygon;
  for (const Eigen::Vector3d& p : points) polygon.emplace_back((p - centre).dot(u), (p - centre).dot(w));
  return polygon;
}

}  // namespace

CapSummary CapPlanarLoops(TriMesh& mesh, double height_m, double tolerance_m,
                          size_t max_gap_edges) {
  CapSummary summary;
  const auto in_plane = [&](VertexHandle v) {
    return std::abs(mesh.point(v)[2] - height_m) <= tolerance_m;
  };
  std::vector<std::vector<VertexHandle>> loops;  // the cap polygons' vertices
  std::vector<Polygon> polygons;
  std::vector<char> partial;
  // Chords across the gaps' mouths: consecutive cap vertices not consecutive in their loop.
  std::vector<std::pair<VertexHandle, VertexHandle>> chords;
  for (const auto& loop : BoundaryLoopVertices(mesh)) {
    if (loop.size() < 3) continue;
    std::vector<VertexHandle> cap;
    std::vector<size_t> position;
    for (size_t i = 0; i < loop.size(); ++i) {
      if (in_plane(loop[i])) {
        cap.push_back(loop[i]);
        position.push_back(i);
      }
    }
    if (cap.size() < 3) continue;
    const bool whole = cap.size() == loop.size();
    if (!whole) {
      for (size_t k = 0; k < cap.size(); ++k) {
        const size_t next = (k + 1) % cap.size();
        if ((position[k] + 1) % loop.size() != position[next]) chords.emplace_back(cap[k], cap[next]);
      }
    }
    Polygon polygon;
    for (const VertexHandle v : cap) polygon.emplace_back(mesh.point(v)[0], mesh.point(v)[1]);
    loops.push_back(std::move(cap));
    polygons.push_back(std::move(polygon));
    partial.push_back(!whole);
  }
  // A loop inside another (or holding one) would need a cap with a hole: left open.
  std::vector<char> nested(loops.size(), 0);
  for (size_t i = 0; i < loops.size(); ++i) {
    for (size_t j = 0; j < loops.size(); ++j) {
      if (i != j && Inside(polygons[j], polygons[i].front())) nested[i] = nested[j] = 1;
    }
  }
  bool any_partial = false;
  for (size_t i = 0; i < loops.size(); ++i) {
    if (nested[i]) {
      ++summary.loops_nested;
      continue;
    }
    const bool capped = AddTriangulation(mesh, loops[i], polygons[i], summary, &summary.area_m2);
    summary.loops_capped += capped;
    summary.loops_partial += capped && partial[i];
    any_partial |= partial[i] != 0;
  }
  if (!any_partial) return summary;
  // What is left of the partial loops: each gap, closed by its chord, is a boundary loop now.
  const auto has_chord = [&](const std::vector<VertexHandle>& loop) {
    for (size_t i = 0; i < loop.size(); ++i) {
      const VertexHandle a = loop[i], b = loop[(i + 1) % loop.size()];
      for (const auto& [p, q] : chords) {
        if ((a == p && b == q) || (a == q && b == p)) return true;
      }
    }
    return false;
  };
  for (const auto& loop : BoundaryLoopVertices(mesh)) {
    if (loop.size() < 3 || !has_chord(loop)) continue;
    if (loop.size() > max_gap_edges) {
      ++summary.gaps_open;
      continue;
    }
    summary.gaps_filled += AddTriangulation(mesh, loop, ProjectOntoBestPlane(mesh, loop), summary, nullptr);
  }
  return summary;
}

}  // namespace footscan
