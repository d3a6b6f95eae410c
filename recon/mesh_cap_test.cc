#include "recon/mesh_cap.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <map>
#include <numbers>
#include <utility>
#include <vector>

#include "recon/mesh_cleanup.h"

namespace footscan {
namespace {

struct Arrays {
  VertexMatrix vertices;
  FaceMatrix faces;
};

// A unit-radius sphere: an octahedron subdivided `levels` times, projected onto the sphere.
Arrays Sphere(int levels) {
  std::vector<Eigen::Vector3d> points = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0},
                                         {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  std::vector<std::array<int, 3>> faces = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                           {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> middle;
    const auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto found = middle.find(key);
      if (found != middle.end()) return found->second;
      points.push_back((points[static_cast<size_t>(a)] + points[static_cast<size_t>(b)]).normalized());
      return middle[key] = static_cast<int>(points.size()) - 1;
    };
    std::vector<std::array<int, 3>> finer;
    for (const auto& f : faces) {
      const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
      finer.push_back({f[0], ab, ca});
      finer.push_back({ab, f[1], bc});
      finer.push_back({ca, bc, f[2]});
      finer.push_back({ab, bc, ca});
    }
    faces = std::move(finer);
  }
  Arrays arrays;
  arrays.vertices.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t v = 0; v < points.size(); ++v) arrays.vertices.row(static_cast<Eigen::Index>(v)) = points[v];
  arrays.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) arrays.faces(static_cast<Eigen::Index>(f), c) = faces[f][static_cast<size_t>(c)];
  }
  return arrays;
}

// The side walls of a prism over a polygon (counter-clockwise seen from +z), z in [0, height],
// `rings` + 1 rings of vertices; open at both ends.
Arrays PrismWalls(const std::vector<Eigen::Vector2d>& polygon, double height, int rings) {
  const int n = static_cast<int>(polygon.size());
  Arrays arrays;
  arrays.vertices.resize(n * (rings + 1), 3);
  for (int r = 0; r <= rings; ++r) {
    for (int i = 0; i < n; ++i) {
      arrays.vertices.row(r * n + i) << polygon[static_cast<size_t>(i)].x(),
          polygon[static_cast<size_t>(i)].y(), height * r / rings;
    }
  }
  arrays.faces.resize(2 * n * rings, 3);
  int f = 0;
  for (int r = 0; r < rings; ++r) {
    for (int i = 0; i < n; ++i) {
      const int a = r * n + i, b = r * n + (i + 1) % n;
      arrays.faces.row(f++) << a, b, b + n;  // outward for a counter-clockwise polygon
      arrays.faces.row(f++) << a, b + n, a + n;
    }
  }
  return arrays;
}

double SignedVolume(const TriMesh& mesh) {
  double volume = 0.0;
  for (const auto f : mesh.faces()) {
    std::vector<Eigen::Vector3d> p;
    for (const auto v : mesh.fv_range(f)) {
      p.emplace_back(mesh.point(v)[0], mesh.point(v)[1], mesh.point(v)[2]);
    }
    volume += p[0].dot(p[1].cross(p[2])) / 6.0;
  }
  return volume;
}

TEST(MeshCapTest, CutSphereIsClosedWithTheRightCapAndVolume) {
  const Arrays sphere = Sphere(5);  // 8192 faces
  constexpr double kHeight = 0.3;
  const CutMesh cut = CutMeshAbove(sphere.vertices, sphere.faces, kHeight);
  EXPECT_GT(cut.cut_faces, 0u);
  EXPECT_GT(cut.removed_faces, 0u);
  for (Eigen::Index v = 0; v < cut.vertices.rows(); ++v) EXPECT_LE(cut.vertices(v, 2), kHeight);
  TriMesh mesh = MeshFromArrays(cut.vertices, cut.faces);
  EXPECT_EQ(CountBoundaryLoops(mesh), 1u);
  const CapSummary caps = CapPlanarLoops(mesh, kHeight);
  EXPECT_EQ(caps.loops_capped, 1u);
  EXPECT_EQ(caps.loops_nested, 0u);
  EXPECT_EQ(CountBoundaryLoops(mesh), 0u);
  EXPECT_EQ(ComputeMeshStats(mesh).boundary_edges, 0u);
  // The disc of radius sqrt(1 - h^2) and the sphere minus its cap; the inscribed polyhedron
  // of 8192 faces is within 0.2 % of both.
  const double pi = std::numbers::pi;
  EXPECT_NEAR(caps.area_m2, pi * (1.0 - kHeight * kHeight), 2e-3 * pi);
  const double cap_volume = pi * (1.0 - kHeight) * (1.0 - kHeight) * (2.0 + kHeight) / 3.0;
  EXPECT_NEAR(SignedVolume(mesh), 4.0 * pi / 3.0 - cap_volume, 3e-3 * 4.0);
}

TEST(MeshCapTest, NonConvexSectionIsCappedExactly) {
  // An L of area 3 (unit squares), its walls cut half way up through a ring of vertices.
  const std::vector<Eigen::Vector2d> l_shape = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  const Arrays walls = PrismWalls(l_shape, 1.0, 4);
  const CutMesh cut = CutMeshAbove(walls.vertices, walls.faces, 0.5);  // z = 0.5 is a ring
  EXPECT_EQ(cut.faces.rows(), 2 * 6 * 2);  // the two rings of wall quads below the cut
  for (Eigen::Index f = 0; f < cut.faces.rows(); ++f) {
    const Eigen::Vector3d a = cut.vertices.row(cut.faces(f, 0)), b = cut.vertices.row(cut.faces(f, 1)),
                          c = cut.vertices.row(cut.faces(f, 2));
    EXPECT_GT((b - a).cross(c - a).norm(), 1e-6) << "sliver face " << f;
  }
  TriMesh mesh = MeshFromArrays(cut.vertices, cut.faces);
  EXPECT_EQ(CountBoundaryLoops(mesh), 2u);  // bottom and the cut
  const CapSummary top = CapPlanarLoops(mesh, 0.5);
  EXPECT_EQ(top.loops_capped, 1u);
  EXPECT_NEAR(top.area_m2, 3.0, 1e-12);
  EXPECT_EQ(CountBoundaryLoops(mesh), 1u);  // only the bottom, which is not in the plane
  const CapSummary bottom = CapPlanarLoops(mesh, 0.0);
  EXPECT_EQ(bottom.loops_capped, 1u);
  EXPECT_EQ(CountBoundaryLoops(mesh), 0u);
  EXPECT_NEAR(SignedVolume(mesh), 1.5, 1e-12);  // outward: positive
}

TEST(MeshCapTest, CutThroughTrianglesSharesTheNewVertices) {
  // Cutting between rings splits every wall triangle of the upper ring; each crossing edge (4
  // vertical, 4 diagonal) gets one vertex, shared by its two triangles.
  const std::vector<Eigen::Vector2d> square = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const Arrays walls = PrismWalls(square, 1.0, 2);
  const CutMesh cut = CutMeshAbove(walls.vertices, walls.faces, 0.7);
  EXPECT_EQ(cut.cut_faces, 8u);
  EXPECT_EQ(cut.removed_faces, 0u);
  EXPECT_EQ(cut.vertices.rows(), 16);  // 8 below, 8 shared cut points
  TriMesh mesh = MeshFromArrays(cut.vertices, cut.faces);
  const CapSummary caps = CapPlanarLoops(mesh, 0.7);
  EXPECT_EQ(caps.loops_capped, 1u);
  EXPECT_NEAR(caps.area_m2, 1.0, 1e-12);
}

TEST(MeshCapTest, NestedLoopsAreLeftOpen) {
  // A tube: outer and inner walls (the inner one facing in), cut across.
  std::vector<Eigen::Vector2d> outer, inner;
  for (int i = 0; i < 16; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 16;
    outer.emplace_back(2.0 * std::cos(a), 2.0 * std::sin(a));
    inner.emplace_back(std::cos(-a), std::sin(-a));
  }
  const Arrays a = PrismWalls(outer, 1.0, 2), b = PrismWalls(inner, 1.0, 2);
  Arrays tube;
  tube.vertices.resize(a.vertices.rows() + b.vertices.rows(), 3);
  tube.vertices << a.vertices, b.vertices;
  tube.faces.resize(a.faces.rows() + b.faces.rows(), 3);
  tube.faces << a.faces, (b.faces.array() + static_cast<int>(a.vertices.rows())).matrix();
  const CutMesh cut = CutMeshAbove(tube.vertices, tube.faces, 0.5);
  TriMesh mesh = MeshFromArrays(cut.vertices, cut.faces);
  const CapSummary caps = CapPlanarLoops(mesh, 0.5);
  EXPECT_EQ(caps.loops_capped, 0u);
  EXPECT_EQ(caps.loops_nested, 2u);
  EXPECT_EQ(caps.faces_added, 0u);
}

// A scan's side gap reaching the cut: a prism whose wall has a slit (the faces between two
// columns missing from the first ring up) cut across the slit. Its top border is one loop,
// along the cut and down and up the slit: capped over the cut, the slit filled, closed; with
// the bottom capped as well the volume is the prism's.
TEST(MeshCapTest, GapReachingTheCutIsCappedAndFilled) {
  constexpr int kSides = 32, kRings = 10;
  std::vector<Eigen::Vector2d> polygon;
  for (int i = 0; i < kSides; ++i) {
    const double a = 2.0 * std::numbers::pi * i / kSides;
    polygon.emplace_back(std::cos(a), std::sin(a));
  }
  const Arrays walls = PrismWalls(polygon, 1.0, kRings);
  std::vector<int> kept;
  for (Eigen::Index f = 0; f < walls.faces.rows(); ++f) {
    const int ring = static_cast<int>(f / (2 * kSides)), column = static_cast<int>(f % (2 * kSides)) / 2;
    if (!(column == 0 && ring >= 1)) kept.push_back(static_cast<int>(f));
  }
  FaceMatrix slit(static_cast<Eigen::Index>(kept.size()), 3);
  for (size_t k = 0; k < kept.size(); ++k) slit.row(static_cast<Eigen::Index>(k)) = walls.faces.row(kept[k]);
  const CutMesh cut = CutMeshAbove(walls.vertices, slit, 0.75);
  TriMesh mesh = MeshFromArrays(cut.vertices, cut.faces);
  ASSERT_EQ(CountBoundaryLoops(mesh), 2u);  // the bottom, and the cut with the slit
  const CapSummary top = CapPlanarLoops(mesh, 0.75);
  EXPECT_EQ(top.loops_capped, 1u);
  EXPECT_EQ(top.loops_partial, 1u);
  EXPECT_EQ(top.gaps_filled, 1u);
  EXPECT_EQ(top.gaps_open, 0u);
  // The cap is the whole polygon (the chord across the slit is one of its sides).
  EXPECT_NEAR(top.area_m2, 0.5 * kSides * std::sin(2.0 * std::numbers::pi / kSides), 1e-9);
  EXPECT_EQ(CountBoundaryLoops(mesh), 1u);
  const CapSummary bottom = CapPlanarLoops(mesh, 0.0);
  EXPECT_EQ(bottom.loops_capped, 1u);
  EXPECT_EQ(bottom.loops_partial, 0u);
  EXPECT_EQ(CountBoundaryLoops(mesh), 0u);
  // Outward everywhere, the prism's volume: the slit's fill is flat in the wall's plane.
  EXPECT_NEAR(SignedVolume(mesh), 0.75 * bottom.area_m2, 1e-9);
  // A gap larger than allowed is left open and counted.
  TriMesh again = MeshFromArrays(cut.vertices, cut.faces);
  const CapSummary limited = CapPlanarLoops(again, 0.75, 1e-6, 10);
  EXPECT_EQ(limited.loops_partial, 1u);
  EXPECT_EQ(limited.gaps_open, 1u);
  EXPECT_EQ(CountBoundaryLoops(again), 2u);
}

TEST(MeshCapTest, CleanupCapsTheCutAndCountsIt) {
  const Arrays sphere = Sphere(4);
  const CutMesh cut = CutMeshAbove(sphere.vertices, sphere.faces, 0.5);
  MeshCleanupOptions options;
  options.target_faces = 0;
  options.clamp_to_glass = false;
  options.max_hole_edges = 0;  // only the cap may close it
  options.cap_height_m = 0.5;
  const CleanedMesh cleaned = CleanupMesh(MeshFromArrays(cut.vertices, cut.faces), options);
  EXPECT_EQ(cleaned.summary.caps, 1u);
  EXPECT_EQ(cleaned.summary.boundary_loops, 0u);
  // The inscribed polygon of the 2048-face sphere's section: within 1 % of the disc.
  EXPECT_NEAR(cleaned.summary.cap_area_m2, std::numbers::pi * 0.75, 0.01 * std::numbers::pi * 0.75);
}

}  // namespace
}  // namespace footscan
