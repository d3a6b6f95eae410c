// GlassContactMap and SnapToGlassContact (recon/glass_snap.h): the contact map follows the
// samples of the cameras under the glass, and the underside of a mesh goes onto the glass up to
// the rim the map gives, not only up to the mesh's nodes.
#include "recon/glass_snap.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "recon/mesh_distance.h"

namespace footscan {
namespace {

constexpr double kRimX = 0.00105;  // the sole touches the glass for x < 1.05 mm

DepthSample Sample(double x, double y, double z, bool under_glass) {
  DepthSample s;
  s.point_in_world = Eigen::Vector3d(x, y, z).cast<float>();
  s.ray_direction = under_glass ? Eigen::Vector3f(0, 0, 1) : Eigen::Vector3f(0, 0, -1);
  s.ray_origin_in_world = under_glass ? Eigen::Vector3f(s.point_in_world.x(), s.point_in_world.y(), 0)
                                      : Eigen::Vector3f(0, 0, 0.5f);
  return s;
}

// Samples every 0.1 mm over x, y in [-10, 10] mm: on the glass for x < kRimX, 1 mm high
// beyond; and samples of a camera above on the glass everywhere (they must not vote).
DepthMap RimSamples() {
  DepthMap map;
  for (int i = -100; i <= 100; ++i) {
    for (int j = -100; j <= 100; ++j) {
      const double x = 1e-4 * i, y = 1e-4 * j;
      map.samples.push_back(Sample(x, y, x < kRimX ? 0.00003 : 0.001, true));
      map.samples.push_back(Sample(x, y, 0.00003, false));
    }
  }
  return map;
}

// A grid of 2 mm squares over x, y in [-8, 8] mm at height z, faces facing down (the underside
// of a sole; facing up with `up`).
TriMesh Plate(double z, bool up = false) {
  constexpr int kN = 9;
  VertexMatrix vertices(kN * kN, 3);
  for (int j = 0; j < kN; ++j) {
    for (int i = 0; i < kN; ++i) vertices.row(j * kN + i) << 0.002 * (i - 4), 0.002 * (j - 4), z;
  }
  FaceMatrix faces(2 * (kN - 1) * (kN - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < kN; ++j) {
    for (int i = 0; i + 1 < kN; ++i) {
      const int a = j * kN + i, b = a + 1, c = a + kN, d = c + 1;
      if (up) {
        faces.row(f++) << a, b, d;
        faces.row(f++) << a, d, c;
      } else {
        faces.row(f++) << a, d, b;
        faces.row(f++) << a, c, d;
      }
    }
  }
  TriMesh mesh = MeshFromArrays(vertices, faces);
  mesh.update_normals();
  return mesh;
}

// Height of the mesh's lowest surface above (x, y).
double HeightAt(const TriMesh& mesh, double x, double y) {
  const MeshDistanceQuery query(mesh);
  const auto hit = query.Intersect(Eigen::Vector3d(x, y, -0.01), Eigen::Vector3d::UnitZ());
  return hit ? hit->point.z() : std::nan("");
}

TEST(GlassSnapTest, ContactMapFollowsTheSamplesUnderTheGlass) {
  const GlassContactMap map({RimSamples()}, GlassSnapOptions{});
  EXPECT_EQ(map.num_samples(), 201u * 201u);  // the camera above's samples are not counted
  EXPECT_TRUE(map.InContact(-0.005, 0.0));
  EXPECT_TRUE(map.InContact(0.0008, 0.003));   // 0.3 mm inside the rim
  EXPECT_FALSE(map.InContact(0.0016, 0.003));  // 0.5 mm outside
  EXPECT_FALSE(map.InContact(0.005, 0.0));
  EXPECT_FALSE(map.InContact(-0.02, 0.0));     // no samples there
  EXPECT_TRUE(GlassContactMap().empty());
  EXPECT_FALSE(GlassContactMap().InContact(0.0, 0.0));
}

TEST(GlassSnapTest, UndersideGoesOntoTheGlassUpToTheRim) {
  const GlassContactMap map({RimSamples()}, GlassSnapOptions{});
  TriMesh mesh = Plate(0.0008);  // a rounded-off contact: 0.8 mm above the glass
  const size_t faces_before = mesh.n_faces();
  const GlassSnapSummary summary = SnapToGlassContact(mesh, map, GlassSnapOptions{}, true);
  // Every node with x <= 0 is in contact (5 columns of 9), plus one new vertex on each rim edge.
  EXPECT_EQ(summary.split_edges, 17u);  // 9 edges along x and 8 diagonals cross the rim
  EXPECT_EQ(summary.snapped_vertices, 5u * 9u + summary.split_edges);
  EXPECT_EQ(summary.kept_vertices, 0u);
  // Two more faces per split, one for the 2 edges on the plate's border.
  EXPECT_EQ(mesh.n_faces(), faces_before + 2 * summary.split_edges - 2);
  for (const auto v : mesh.vertices()) {
    const TriMesh::Point& p = mesh.point(v);
    if (p[0] < kRimX - 0.0003) {
      EXPECT_EQ(p[2], 0.0) << p[0];
    }
    if (p[0] > kRimX + 0.0003) {
      EXPECT_EQ(p[2], 0.0008) << p[0];
    }
    EXPECT_LT(mesh.normal(v)[2], 0.0);  // still the underside
  }
  // Flat up to the rim (the map finds it within its 0.25 mm cells: here at 1.125 mm), then the
  // rise to the first free node.
  EXPECT_NEAR(HeightAt(mesh, -0.003, 0.0011), 0.0, 1e-9);
  EXPECT_NEAR(HeightAt(mesh, kRimX, 0.0011), 0.0, 1e-9);
  EXPECT_NEAR(HeightAt(mesh, 0.005, 0.0011), 0.0008, 1e-9);
}

TEST(GlassSnapTest, WithoutTheRimSplitTheFlatEndsAtTheLastNode) {
  const GlassContactMap map({RimSamples()}, GlassSnapOptions{});
  TriMesh mesh = Plate(0.0008);
  const GlassSnapSummary summary = SnapToGlassContact(mesh, map, GlassSnapOptions{}, false);
  EXPECT_EQ(summary.split_edges, 0u);
  EXPECT_EQ(summary.snapped_vertices, 5u * 9u);
  // Half way from the node at x = 0 to the one at 2 mm: half of 0.8 mm.
  EXPECT_NEAR(HeightAt(mesh, 0.001, 0.0011), 0.0004, 1e-6);
}

TEST(GlassSnapTest, OnlyTheLowUndersideMoves) {
  const GlassContactMap map({RimSamples()}, GlassSnapOptions{});
  TriMesh high = Plate(0.0025);  // above max_height_m = 2 mm
  EXPECT_EQ(SnapToGlassContact(high, map, GlassSnapOptions{}, true).snapped_vertices, 0u);
  TriMesh up = Plate(0.0008, /*up=*/true);  // facing up: not the sole's underside
  EXPECT_EQ(SnapToGlassContact(up, map, GlassSnapOptions{}, true).snapped_vertices, 0u);
  GlassSnapOptions off;
  off.enabled = false;
  TriMesh plate = Plate(0.0008);
  EXPECT_EQ(SnapToGlassContact(plate, map, off, true).snapped_vertices, 0u);
  EXPECT_NEAR(HeightAt(plate, -0.003, 0.0), 0.0008, 1e-9);
}

TEST(GlassSnapTest, BadOptionsNameTheField) {
  GlassSnapOptions options;
  options.cell_m = 0.0;
  try {
    options.Check();
    FAIL() << "no error";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("GlassSnapOptions::cell_m"), std::string::npos)
        << error.what();
  }
  options = GlassSnapOptions{};
  options.window_m = options.on_glass_m;
  EXPECT_THROW(options.Check(), InvalidArgument);
  options = GlassSnapOptions{};
  options.min_samples = 0;
  EXPECT_THROW(GlassContactMap({RimSamples()}, options), InvalidArgument);
}

}  // namespace
}  // namespace footscan
