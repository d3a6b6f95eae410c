#include "recon/mesh_cleanup.h"

#include <OpenMesh/Core/System/omstream.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "core/options.h"
#include "recon/mesh_cap.h"

namespace footscan {
namespace {

using VertexHandle = TriMesh::VertexHandle;
using HalfedgeHandle = TriMesh::HalfedgeHandle;

// Connected components over shared edges; returns the component of every face.
std::vector<int> FaceComponents(const TriMesh& mesh, int& count) {
  std::vector<int> component(mesh.n_faces(), -1);
  std::vector<TriMesh::FaceHandle> stack;
  count = 0;
  for (const auto start : mesh.faces()) {
    if (component[start.idx()] >= 0) continue;
    stack.assign(1, start);
    component[start.idx()] = count;
    while (!stack.empty()) {
      const auto f = stack.back();
      stack.pop_back();
      for (const auto g : mesh.ff_range(f)) {
        if (component[g.idx()] < 0) {
          component[g.idx()] = count;
          stack.push_back(g);
        }
      }
    }
    ++count;
  }
  return component;
}

size_t KeepLargestComponent(TriMesh& mesh, size_t& components) {
  int count = 0;
  const std::vector<int> component = FaceComponents(mesh, count);
  components = static_cast<size_t>(count);
  if (count <= 1) return 0;
  std::vector<size_t> sizes(static_cast<size_t>(count), 0);
  for (int c : component) ++sizes[static_cast<size_t>(c)];
  const int largest = static_cast<int>(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
  size_t removed = 0;
  for (const auto f : mesh.faces()) {
    if (component[f.idx()] != largest) {
      mesh.delete_face(f, true);
      ++removed;
    }
  }
  mesh.garbage_collection();
  return removed;
}

std::vector<std::vector<HalfedgeHandle>> BoundaryLoops(const TriMesh& mesh) {
  std::vector<std::vector<HalfedgeHandle>> loops;
  std::vector<char> seen(mesh.n_halfedges(), 0);
  for (const auto h : mesh.halfedges()) {
    if (!mesh.is_boundary(h) || seen[h.idx()]) continue;
    std::vector<HalfedgeHandle> loop;
    HalfedgeHandle g = h;
    do {
      seen[g.idx()] = 1;
      loop.push_back(g);
      g = mesh.next_halfedge_handle(g);
    } while (g != h && !seen[g.idx()] && loop.size() <= mesh.n_halfedges());
    loops.push_back(std::move(loop));
  }
  return loops;
}

// Closes each small boundary loop with a fan around its centroid (a triangle: one face).
size_t FillSmallHoles(TriMesh& mesh, size_t max_edges) {
  size_t filled = 0;
  for (const auto& loop : BoundaryLoops(mesh)) {
    if (loop.size() < 3 || loop.size() > max_edges) continue;
    if (loop.size() == 3) {
      filled += mesh.add_face(mesh.from_vertex_handle(loop[0]), mesh.from_vertex_handle(loop[1]),
                              mesh.from_vertex_handle(loop[2]))
                    .is_valid();
      continue;
    }
    TriMesh::Point centre(0, 0, 0);
    for (const auto h : loop) centre += mesh.point(mesh.from_vertex_handle(h));
    centre /= static_cast<double>(loop.size());
    const VertexHandle c = mesh.add_vertex(centre);
    bool ok = true;
    for (const auto h : loop) {
      ok &= mesh.add_face(mesh.from_vertex_handle(h), mesh.to_vertex_handle(h), c).is_valid();
    }
    filled += ok;
  }
  return filled;
}

// Multiple-choice decimation (Wu & Kobbelt, Eurographics 2002): each step collapses the best of
// a few randomly drawn halfedges instead of the top of a global heap; several times faster at
// equal quality. The loop is OpenMesh's McDecimaterT::decimate_to_faces, but OpenMesh draws its
// samples with the C library's rand(), whose state is process-wide: a frame's mesh then depended
// on every decimation run before it in the process and on frames decimated concurrently (the
// recon determinism bug, issues 8/11). Here the generator is the decimater's own, seeded per
// call, so the result depends on the input mesh alone.
class SeededMcDecimater : public OpenMesh::Decimater::BaseDecimaterT<TriMesh> {
 public:
  SeededMcDecimater(TriMesh& mesh, uint64_t seed, int samples)
      : BaseDecimaterT<TriMesh>(mesh), mesh_(mesh), rng_(seed), samples_(samples) {
    mesh_.request_halfedge_status();
  }
  ~SeededMcDecimater() override { mesh_.release_halfedge_status(); }

  // Collapses until at most `target_faces` faces are left or 21 steps in a row found no legal
  // collapse (OpenMesh's stall rule); returns the number of collapses.
  size_t DecimateToFaces(size_t target_faces) {
    if (!is_initialized()) return 0;
    const uint64_t num_halfedges = mesh_.n_halfedges();  // constant: collapses only mark deleted
    const bool update_normals = mesh_.has_face_normals();
    size_t faces = mesh_.n_faces(), collapses = 0;
    int stalled = 0;
    while (faces > target_faces && stalled <= 20 && num_halfedges > 0) {
      const HalfedgeHandle best = BestOfSamples(num_halfedges);
      if (!best.is_valid()) {
        ++stalled;
        continue;
      }
      stalled = 0;
      CollapseInfo ci(mesh_, best);
      faces -= (mesh_.is_boundary(ci.v0v1) || mesh_.is_boundary(ci.v1v0)) ? 1 : 2;
      preprocess_collapse(ci);
      mesh_.collapse(best);
      ++collapses;
      if (update_normals) {
        for (const auto f : mesh_.vf_range(ci.v1)) mesh_.set_normal(f, mesh_.calc_face_normal(f));
      }
      postprocess_collapse(ci);
    }
    return collapses;
  }

 private:
  // The legal collapse of least cost among `samples_` uniformly drawn halfedges, or invalid.
  HalfedgeHandle BestOfSamples(uint64_t num_halfedges) {
    HalfedgeHandle best;
    float best_cost = std::numeric_limits<float>::max();
    for (int i = 0; i < samples_; ++i) {
      // Uniform index in [0, n) from the high 32 bits (n < 2^32), the same on every platform.
      const auto h = HalfedgeHandle(static_cast<int>(((rng_() >> 32) * num_halfedges) >> 32));
      if (mesh_.status(h).deleted()) continue;
      const CollapseInfo ci(mesh_, h);
      if (!is_collapse_legal(ci)) continue;
      const float cost = collapse_priority(ci);
      if (cost == static_cast<float>(Module::ILLEGAL_COLLAPSE) || !(cost < best_cost)) continue;
      best_cost = cost;
      best = h;
    }
    return best;
  }

  TriMesh& mesh_;
  std::mt19937_64 rng_;  // its output sequence is fixed by the C++ standard
  int samples_;
};

constexpr uint64_t kDecimationSeed = 0x5eedf007ULL;

void AddDecimationModules(OpenMesh::Decimater::BaseDecimaterT<TriMesh>& decimater,
                          const MeshCleanupOptions& options) {
  OpenMesh::Decimater::ModQuadricT<TriMesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<TriMesh>::Handle flipping;
  decimater.add(quadric);
  decimater.module(quadric).unset_max_err();
  if (options.max_normal_flip_deg < 180.0) {
    decimater.add(flipping);
    decimater.module(flipping).set_max_normal_deviation(options.max_normal_flip_deg);
  }
  decimater.initialize();
}

// The multiple-choice decimater (best of 4 samples) first; when it stalls, the heap decimater
// finishes the job. Both are deterministic for a given input mesh.
void Decimate(TriMesh& mesh, const MeshCleanupOptions& options) {
  if (options.target_faces == 0 || mesh.n_faces() <= options.target_faces) return;
  mesh.update_face_normals();
  {
    SeededMcDecimater decimater(mesh, kDecimationSeed, 4);
    AddDecimationModules(decimater, options);
    decimater.DecimateToFaces(options.target_faces);
    mesh.garbage_collection();
  }
  if (mesh.n_faces() > options.target_faces) {
    OpenMesh::Decimater::DecimaterT<TriMesh> decimater(mesh);
    AddDecimationModules(decimater, options);
    decimater.decimate_to_faces(0, options.target_faces);
    mesh.garbage_collection();
  }
}

}  // namespace

void MeshCleanupOptions::Check() const {
  OptionChecker check("MeshCleanupOptions");
  check.InRange("max_normal_flip_deg", max_normal_flip_deg, 1e-3, 180.0);
  check.That("target_faces", target_faces, target_faces == 0 || target_faces >= 4,
             "must be 0 (no decimation) or >= 4");
}

std::string MeshCleanupSummary::BriefReport() const {
  return fmt::format(
      "cleanup: {} -> {} faces ({} components, {} faces dropped, {} caps ({:.1f} cm2), {} holes "
      "filled, {} boundary loops left, {} vertices clamped to the glass) in {:.3f} s "
      "(decimation {:.3f} s)",
      input_faces, output_faces, components, removed_faces, caps, 1e4 * cap_area_m2,
      holes_filled, boundary_loops,
      clamped_vertices, seconds, decimate_seconds);
}

CleanedMesh CleanupMesh(TriMesh mesh, const MeshCleanupOptions& options) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  CleanedMesh result;
  MeshCleanupSummary& s = result.summary;
  s.input_vertices = mesh.n_vertices();
  s.input_faces = mesh.n_faces();
  if (options.keep_largest_component) s.removed_faces = KeepLargestComponent(mesh, s.components);
  if (!std::isnan(options.cap_height_m)) {
    const CapSummary caps = CapPlanarLoops(mesh, options.cap_height_m);
    s.caps = caps.loops_capped;
    s.cap_area_m2 = caps.area_m2;
  }
  if (options.max_hole_edges > 0) s.holes_filled = FillSmallHoles(mesh, options.max_hole_edges);
  const auto t_decimate = std::chrono::steady_clock::now();
  Decimate(mesh, options);
  s.decimate_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_decimate).count();
  if (options.clamp_to_glass) {
    for (const auto v : mesh.vertices()) {
      auto p = mesh.point(v);
      if (p[2] < options.glass_z_m) {
        p[2] = options.glass_z_m;
        mesh.set_point(v, p);
        ++s.clamped_vertices;
      }
    }
  }
  mesh.update_normals();
  s.boundary_loops = CountBoundaryLoops(mesh);
  s.output_vertices = mesh.n_vertices();
  s.output_faces = mesh.n_faces();
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.mesh = std::move(mesh);
  return result;
}

BuiltMesh BuildMesh(const VertexMatrix& vertices, const FaceMatrix& faces) {
  BuiltMesh built;
  TriMesh& mesh = built.mesh;
  mesh.reserve(static_cast<size_t>(vertices.rows()), static_cast<size_t>(faces.rows()) * 3 / 2,
               static_cast<size_t>(faces.rows()));
  std::vector<VertexHandle> handles;
  handles.reserve(static_cast<size_t>(vertices.rows()));
  // OpenMesh reports each rejected face on its error stream; they are counted instead.
  const bool was_enabled = omerr().is_enabled();
  omerr().disable();
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    handles.push_back(mesh.add_vertex(TriMesh::Point(vertices(i, 0), vertices(i, 1), vertices(i, 2))));
  }
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    bool in_range = true;
    for (int c = 0; c < 3; ++c) in_range &= faces(f, c) >= 0 && faces(f, c) < vertices.rows();
    if (!in_range || !mesh.add_face(handles[faces(f, 0)], handles[faces(f, 1)], handles[faces(f, 2)])
                          .is_valid()) {
      ++built.skipped_faces;
    }
  }
  if (was_enabled) omerr().enable();
  // Vertices left without a face (their triangles were skipped) go.
  bool removed = false;
  for (const auto v : mesh.vertices()) {
    if (mesh.is_isolated(v)) {
      mesh.delete_vertex(v, false);
      removed = true;
    }
  }
  if (removed) mesh.garbage_collection();
  mesh.update_normals();
  return built;
}

size_t CountBoundaryLoops(const TriMesh& mesh) { return BoundaryLoops(mesh).size(); }

}  // namespace footscan
