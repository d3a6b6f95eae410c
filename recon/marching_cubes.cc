#include "recon/marching_cubes.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <vector>

#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {
namespace {

// Corner offsets as bit codes: bit 0 = +x, bit 1 = +y, bit 2 = +z.
Eigen::Vector3i Offset(int code) { return Eigen::Vector3i(code & 1, (code >> 1) & 1, code >> 2); }

// Kuhn's 6 tetrahedra of the unit cube: for each order (a, b, c) of the axes, the chain
// 0 -> e_a -> e_a + e_b -> (1, 1, 1). Corners are bit codes.
constexpr std::array<std::array<int, 4>, 6> kTets = {{{0, 1, 3, 7},
                                                      {0, 1, 5, 7},
                                                      {0, 2, 3, 7},
                                                      {0, 2, 6, 7},
                                                      {0, 4, 5, 7},
                                                      {0, 4, 6, 7}}};

struct Layer {
  std::vector<uint64_t> keys;  // voxel index * 8 + edge code, increasing
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<uint64_t, 3>> triangles;  // as edge keys
};

class Extractor {
 public:
  Extractor(const TsdfVolume& volume, float min_weight) : v_(volume), min_weight_(min_weight) {}

  bool Valid(size_t index) const { return v_.weight(index) >= min_weight_; }
  bool Inside(size_t index) const { return v_.distance(index) < 0.0f; }

  // Vertices on the 7 edges leaving each voxel of layer k.
  void Vertices(int k, Layer& layer) const {
    const Eigen::Vector3i& n = v_.dims();
    for (int j = 0; j < n.y(); ++j) {
      for (int i = 0; i < n.x(); ++i) {
        const size_t a = v_.Index(i, j, k);
        if (!Valid(a)) continue;
        for (int code = 1; code < 8; ++code) {
          const Eigen::Vector3i q = Eigen::Vector3i(i, j, k) + Offset(code);
          if (q.x() >= n.x() || q.y() >= n.y() || q.z() >= n.z()) continue;
          const size_t b = v_.Index(q.x(), q.y(), q.z());
          if (!Valid(b) || Inside(a) == Inside(b)) continue;
          // Linear interpolation of the zero crossing, kept off the corners.
          const double da = v_.distance(a), db = v_.distance(b);
          const double t = std::clamp(da / (da - db), 1e-3, 1.0 - 1e-3);
          layer.keys.push_back(a * 8 + code);
          layer.points.push_back((1.0 - t) * v_.Center(i, j, k) + t * v_.Center(q.x(), q.y(), q.z()));
        }
      }
    }
  }

  // Triangles of the cubes whose lowest corner is in layer k.
  void Triangles(int k, Layer& layer) const {
    const Eigen::Vector3i& n = v_.dims();
    std::array<size_t, 8> index;
    for (int j = 0; j + 1 < n.y(); ++j) {
      for (int i = 0; i + 1 < n.x(); ++i) {
        int inside = 0, valid = 0;
        for (int c = 0; c < 8; ++c) {
          const Eigen::Vector3i q = Eigen::Vector3i(i, j, k) + Offset(c);
          index[c] = v_.Index(q.x(), q.y(), q.z());
          valid += Valid(index[c]);
          inside += Valid(index[c]) && Inside(index[c]);
        }
        if (inside == 0 || inside == valid) continue;
        for (const auto& tet : kTets) Tetrahedron(tet, index, layer);
      }
    }
  }

 private:
  uint64_t EdgeKey(const std::array<size_t, 8>& index, int ca, int cb) const {
    if (ca > cb) std::swap(ca, cb);  // in a Kuhn chain the smaller code is the lower corner
    return index[ca] * 8 + (cb - ca);
  }

  void Tetrahedron(const std::array<int, 4>& tet, const std::array<size_t, 8>& index,
                   Layer& layer) const {
    std::array<int, 4> in{}, out{};
    int num_in = 0, num_out = 0;
    for (int c : tet) {
      if (!Valid(index[c])) return;
      if (Inside(index[c])) {
        in[num_in++] = c;
      } else {
        out[num_out++] = c;
      }
    }
    if (num_in == 0 || num_out == 0) return;
    // The triangle's normal must point from the inside corners to the outside ones.
    Eigen::Vector3d in_centre = Eigen::Vector3d::Zero(), out_centre = Eigen::Vector3d::Zero();
    for (int c = 0; c < num_in; ++c) in_centre += Offset(in[c]).cast<double>() / num_in;
    for (int c = 0; c < num_out; ++c) out_centre += Offset(out[c]).cast<double>() / num_out;
    const Eigen::Vector3d outward = out_centre - in_centre;
    if (num_in == 1 || num_out == 1) {
      const int lone = num_in == 1 ? in[0] : out[0];
      const auto& others = num_in == 1 ? out : in;
      Emit(index, {{{lone, others[0]}, {lone, others[1]}, {lone, others[2]}}}, outward,
           layer);
      return;
    }
    // Two inside (p, q), two outside (r, s): the quad e(p,r) e(p,s) e(q,s) e(q,r).
    const std::array<int, 2> pr{in[0], out[0]}, ps{in[0], out[1]}, qs{in[1], out[1]},
        qr{in[1], out[0]};
    Emit(index, {pr, ps, qs}, outward, layer);
    Emit(index, {pr, qs, qr}, outward, layer);
  }

  // Stores a triangle given as three tetrahedron edges (corner code pairs), wound so that its
  // normal agrees with `outward` (cube-local direction from inside to outside).
  void Emit(const std::array<size_t, 8>& index, const std::array<std::array<int, 2>, 3>& edges, const Eigen::Vector3d& outward,
            Layer& layer) const {
    std::array<Eigen::Vector3d, 3> p;
    for (int e = 0; e < 3; ++e) {
      const double da = v_.distance(index[edges[e][0]]), db = v_.distance(index[edges[e][1]]);
      const double t = std::clamp(da / (da - db), 1e-3, 1.0 - 1e-3);
      p[e] = (1.0 - t) * Offset(edges[e][0]).cast<double>() + t * Offset(edges[e][1]).cast<double>();
    }
    std::array<uint64_t, 3> keys = {EdgeKey(index, edges[0][0], edges[0][1]),
                                    EdgeKey(index, edges[1][0], edges[1][1]),
                                    EdgeKey(index, edges[2][0], edges[2][1])};
    if ((p[1] - p[0]).cross(p[2] - p[0]).dot(outward) < 0.0) std::swap(keys[1], keys[2]);
    layer.triangles.push_back(keys);
  }

  const TsdfVolume& v_;
  float min_weight_;
};

// Drops vertices on edges whose tetrahedra were all skipped (an unobserved corner).
void RemoveUnusedVertices(IsoSurface& surface) {
  std::vector<int> remap(static_cast<size_t>(surface.vertices.rows()), -1);
  for (Eigen::Index f = 0; f < surface.faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) remap[static_cast<size_t>(surface.faces(f, c))] = 0;
  int next = 0;
  for (int& r : remap)
    if (r == 0) r = next++;
  VertexMatrix kept(next, 3);
  for (size_t v = 0; v < remap.size(); ++v)
    if (remap[v] >= 0) kept.row(remap[v]) = surface.vertices.row(static_cast<Eigen::Index>(v));
  for (Eigen::Index f = 0; f < surface.faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) surface.faces(f, c) = remap[static_cast<size_t>(surface.faces(f, c))];
  surface.vertices = std::move(kept);
}

}  // namespace

void MarchingCubesOptions::Check() const {
  OptionChecker check("MarchingCubesOptions");
  check.GreaterEqual("min_weight", min_weight, 0.0f);
}

std::string MarchingCubesSummary::BriefReport() const {
  return fmt::format("marching: {} vertices, {} faces in {:.3f} s", num_vertices, num_faces,
                     seconds);
}

IsoSurface ExtractIsoSurface(const TsdfVolume& volume, const MarchingCubesOptions& options) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  const int nz = volume.dims().z();
  std::vector<Layer> layers(static_cast<size_t>(std::max(nz, 0)));
  const Extractor extractor(volume, std::max(options.min_weight, 1e-12f));
  ParallelFor(0, layers.size(), [&](size_t k) {
    extractor.Vertices(static_cast<int>(k), layers[k]);
    if (static_cast<int>(k) + 1 < nz) extractor.Triangles(static_cast<int>(k), layers[k]);
  });
  std::vector<size_t> vertex_offset(layers.size() + 1, 0), face_offset(layers.size() + 1, 0);
  for (size_t k = 0; k < layers.size(); ++k) {
    vertex_offset[k + 1] = vertex_offset[k] + layers[k].keys.size();
    face_offset[k + 1] = face_offset[k] + layers[k].triangles.size();
  }
  std::vector<uint64_t> keys(vertex_offset.back());
  IsoSurface surface;
  surface.vertices.resize(static_cast<Eigen::Index>(vertex_offset.back()), 3);
  surface.faces.resize(static_cast<Eigen::Index>(face_offset.back()), 3);
  ParallelFor(0, layers.size(), [&](size_t k) {
    for (size_t v = 0; v < layers[k].keys.size(); ++v) {
      keys[vertex_offset[k] + v] = layers[k].keys[v];
      surface.vertices.row(static_cast<Eigen::Index>(vertex_offset[k] + v)) = layers[k].points[v];
    }
  });
  ParallelFor(0, layers.size(), [&](size_t k) {
    for (size_t t = 0; t < layers[k].triangles.size(); ++t) {
      for (int c = 0; c < 3; ++c) {
        const auto it = std::lower_bound(keys.begin(), keys.end(), layers[k].triangles[t][c]);
        if (it == keys.end() || *it != layers[k].triangles[t][c]) {
          throw Error("marching tetrahedra: a triangle's edge has no vertex (internal error)");
        }
        surface.faces(static_cast<Eigen::Index>(face_offset[k] + t), c) =
            static_cast<int>(it - keys.begin());
      }
    }
  });
  RemoveUnusedVertices(surface);
  surface.summary.num_vertices = static_cast<size_t>(surface.vertices.rows());
  surface.summary.num_faces = static_cast<size_t>(surface.faces.rows());
  surface.summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return surface;
}

}  // namespace footscan
