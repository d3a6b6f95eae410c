#include "recon/glass_snap.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/options.h"
#include "recon/glass_contact.h"

namespace footscan {
namespace {

using VertexHandle = TriMesh::VertexHandle;

// Unnormalised normal of a face (its area vector).
TriMesh::Normal FaceArea(const TriMesh& mesh, TriMesh::FaceHandle f) {
  auto fv = mesh.cfv_iter(f);
  const TriMesh::Point a = mesh.point(*fv);
  const TriMesh::Point b = mesh.point(*++fv);
  const TriMesh::Point c = mesh.point(*++fv);
  return (b - a) % (c - a);
}

// Vertices that may go onto the glass: low, on the underside, in contact.
std::vector<char> SnapCandidates(const TriMesh& mesh, const GlassContactMap& map,
                                 const GlassSnapOptions& options) {
  std::vector<char> candidate(mesh.n_vertices(), 0);
  for (const auto v : mesh.vertices()) {
    const TriMesh::Point& p = mesh.point(v);
    candidate[v.idx()] = p[2] <= options.max_height_m && mesh.normal(v)[2] < 0.0 &&
                         map.InContact(p[0], p[1]);
  }
  return candidate;
}

// Splits every edge from a candidate to a vertex whose x-y is not in contact where the edge
// leaves the contact map (bisection in x-y); the new vertices become candidates. Geometry is
// unchanged: the new vertex lies on the edge.
size_t SplitRimEdges(TriMesh& mesh, const GlassContactMap& map, std::vector<char>& candidate) {
  constexpr int kBisections = 10;
  constexpr double kMinPieceM = 0.00005;  // no split closer than this to an end
  std::vector<TriMesh::EdgeHandle> rim;
  for (const auto e : mesh.edges()) {
    const VertexHandle a = mesh.from_vertex_handle(mesh.halfedge_handle(e, 0));
    const VertexHandle b = mesh.to_vertex_handle(mesh.halfedge_handle(e, 0));
    if (candidate[a.idx()] == candidate[b.idx()]) continue;
    const VertexHandle out = candidate[a.idx()] ? b : a;
    if (!map.InContact(mesh.point(out)[0], mesh.point(out)[1])) rim.push_back(e);
  }
  size_t splits = 0;
  for (const auto e : rim) {
    VertexHandle in = mesh.from_vertex_handle(mesh.halfedge_handle(e, 0));
    VertexHandle out = mesh.to_vertex_handle(mesh.halfedge_handle(e, 0));
    if (!candidate[in.idx()]) std::swap(in, out);
    const TriMesh::Point p = mesh.point(in), q = mesh.point(out);
    double lo = 0.0, hi = 1.0;  // in contact at lo, not at hi
    for (int i = 0; i < kBisections; ++i) {
      const double t = 0.5 * (lo + hi);
      const TriMesh::Point x = p + (q - p) * t;
      (map.InContact(x[0], x[1]) ? lo : hi) = t;
    }
    const double t = 0.5 * (lo + hi);
    const double length = (q - p).norm();
    if (t * length < kMinPieceM || (1.0 - t) * length < kMinPieceM) continue;
    const VertexHandle v = mesh.split(e, p + (q - p) * t);
    candidate.push_back(1);
    for (const auto f : mesh.vf_range(v)) mesh.set_normal(f, mesh.calc_face_normal(f));
    mesh.set_normal(v, mesh.normal(in));
    ++splits;
  }
  return splits;
}

}  // namespace

void GlassSnapOptions::Check() const {
  OptionChecker check("GlassSnapOptions");
  check.InRange("cell_m", cell_m, 0.00005, 0.002);
  check.InRange("neighbourhood_cells", neighbourhood_cells, 0, 4);
  check.InRange("on_glass_m", on_glass_m, 0.0, 0.002);
  check.Greater("window_m", window_m, on_glass_m);
  check.GreaterEqual("min_samples", min_samples, 1);
  check.Greater("max_height_m", max_height_m, 0.0);
}

std::string GlassSnapSummary::BriefReport() const {
  return fmt::format("glass snap: {} vertices onto the glass ({} rim edges split, {} left: a face "
                     "would turn over), contact map of {} cells from {} samples, {:.3f} s",
                     snapped_vertices, split_edges, kept_vertices, contact_cells, samples, seconds);
}

GlassContactMap::GlassContactMap(const std::vector<DepthMap>& depth_maps,
                                 const GlassSnapOptions& options)
    : cell_m_(options.cell_m),
      neighbourhood_(options.neighbourhood_cells),
      min_samples_(static_cast<uint32_t>(options.min_samples)) {
  options.Check();
  std::vector<Eigen::Vector3f> points;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector2d hi = -lo;
  for (const DepthMap& map : depth_maps) {
    for (const DepthSample& s : map.samples) {
      if (!(s.point_in_world.z() < options.window_m) || !s.point_in_world.allFinite() ||
          !IsUnderGlassSample(s)) {
        continue;
      }
      points.push_back(s.point_in_world);
      lo = lo.cwiseMin(s.point_in_world.head<2>().cast<double>());
      hi = hi.cwiseMax(s.point_in_world.head<2>().cast<double>());
    }
  }
  num_samples_ = points.size();
  if (points.empty()) return;
  origin_ = (lo / cell_m_).array().floor() * cell_m_;
  nx_ = static_cast<int>(std::lround((hi.x() - origin_.x()) / cell_m_)) + 1;
  ny_ = static_cast<int>(std::lround((hi.y() - origin_.y()) / cell_m_)) + 1;
  on_glass_.assign(static_cast<size_t>(nx_) * ny_, 0);
  lifted_.assign(on_glass_.size(), 0);
  for (const Eigen::Vector3f& p : points) {
    const long i = std::lround((p.x() - origin_.x()) / cell_m_);
    const long j = std::lround((p.y() - origin_.y()) / cell_m_);
    if (i < 0 || j < 0 || i >= nx_ || j >= ny_) continue;
    const size_t c = static_cast<size_t>(j) * nx_ + static_cast<size_t>(i);
    ++(p.z() <= options.on_glass_m ? on_glass_ : lifted_)[c];
  }
}

bool GlassContactMap::InContact(double x, double y) const {
  if (on_glass_.empty()) return false;
  const long ci = std::lround((x - origin_.x()) / cell_m_);
  const long cj = std::lround((y - origin_.y()) / cell_m_);
  uint32_t on = 0, lifted = 0;
  for (long j = std::max(0L, cj - neighbourhood_); j <= std::min<long>(ny_ - 1, cj + neighbourhood_);
       ++j) {
    for (long i = std::max(0L, ci - neighbourhood_);
         i <= std::min<long>(nx_ - 1, ci + neighbourhood_); ++i) {
      const size_t c = static_cast<size_t>(j) * nx_ + static_cast<size_t>(i);
      on += on_glass_[c];
      lifted += lifted_[c];
    }
  }
  return on >= min_samples_ && on >= lifted;
}

size_t GlassContactMap::num_contact_cells() const {
  size_t count = 0;
  for (size_t c = 0; c < on_glass_.size(); ++c) count += on_glass_[c] > lifted_[c] ? 1 : 0;
  return count;
}

GlassSnapSummary SnapToGlassContact(TriMesh& mesh, const GlassContactMap& map,
                                    const GlassSnapOptions& options, bool split_rim) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  GlassSnapSummary summary;
  summary.samples = map.num_samples();
  summary.contact_cells = map.num_contact_cells();
  if (!options.enabled || map.empty()) return summary;
  std::vector<char> candidate = SnapCandidates(mesh, map, options);
  if (split_rim && options.split_rim) summary.split_edges = SplitRimEdges(mesh, map, candidate);
  std::vector<VertexHandle> moved;
  // One vertex at a time, in index order (deterministic): onto the glass unless a face of it
  // would turn over (its area vector against the one before the move).
  for (const auto v : mesh.vertices()) {
    if (!candidate[v.idx()]) continue;
    const TriMesh::Point before = mesh.point(v);
    if (before[2] == 0.0) continue;
    mesh.set_point(v, TriMesh::Point(before[0], before[1], 0.0));
    bool turned = false;
    for (const auto f : mesh.vf_range(v)) {
      const TriMesh::Normal area = FaceArea(mesh, f);
      turned |= !((area | mesh.normal(f)) > 0.0);
    }
    if (turned) {
      mesh.set_point(v, before);
      ++summary.kept_vertices;
      continue;
    }
    for (const auto f : mesh.vf_range(v)) mesh.set_normal(f, mesh.calc_face_normal(f));
    moved.push_back(v);
    ++summary.snapped_vertices;
  }
  // Vertex normals of the moved vertices and their neighbours.
  for (const VertexHandle v : moved) {
    mesh.set_normal(v, mesh.calc_vertex_normal(v));
    for (const auto w : mesh.vv_range(v)) mesh.set_normal(w, mesh.calc_vertex_normal(w));
  }
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace footscan
