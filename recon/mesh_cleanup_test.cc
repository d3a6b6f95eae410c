// Mesh cleanup: islands dropped, small holes filled and large ones counted, decimation to the
// target, nothing below the glass.
#include "recon/mesh_cleanup.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "recon/fusion_stage_synthetic.h"
#include "recon/mesh_distance.h"

namespace footscan {
namespace {

// The ball (60 x 120 quads) plus a far away tetrahedron.
TriMesh BallWithIsland() {
  TriMesh mesh = PressedEllipsoid(Eigen::Vector3d::Constant(0.03), 0.04, 60, 120);
  std::array<TriMesh::VertexHandle, 4> v;
  const double corners[4][3] = {{0.2, 0, 0.01}, {0.21, 0, 0.01}, {0.2, 0.01, 0.01}, {0.2, 0, 0.02}};
  for (int i = 0; i < 4; ++i) v[i] = mesh.add_vertex(TriMesh::Point(corners[i][0], corners[i][1], corners[i][2]));
  mesh.add_face(v[0], v[2], v[1]);
  mesh.add_face(v[0], v[1], v[3]);
  mesh.add_face(v[1], v[2], v[3]);
  mesh.add_face(v[0], v[3], v[2]);
  return mesh;
}

// Deletes the faces around one vertex: a hole bounded by its one-ring.
size_t PunchHole(TriMesh& mesh, int vertex) {
  const auto vh = mesh.vertex_handle(static_cast<unsigned>(vertex));
  std::vector<TriMesh::FaceHandle> faces(mesh.vf_begin(vh), mesh.vf_end(vh));
  size_t ring = mesh.valence(vh);
  for (const auto f : faces) mesh.delete_face(f, true);
  mesh.garbage_collection();
  return ring;
}

TEST(MeshCleanup, DropsIslandsAndFillsSmallHoles) {
  TriMesh mesh = BallWithIsland();
  const size_t ring = PunchHole(mesh, 500);
  ASSERT_EQ(CountBoundaryLoops(mesh), 1u);
  MeshCleanupOptions options;
  options.target_faces = 0;
  options.max_hole_edges = ring;
  const CleanedMesh cleaned = CleanupMesh(mesh, options);
  EXPECT_EQ(cleaned.summary.components, 2u);
  EXPECT_EQ(cleaned.summary.removed_faces, 4u);
  EXPECT_EQ(cleaned.summary.holes_filled, 1u);
  EXPECT_EQ(cleaned.summary.boundary_loops, 0u);
  EXPECT_EQ(ComputeMeshStats(cleaned.mesh).boundary_edges, 0u);
  EXPECT_LT(ComputeMeshStats(cleaned.mesh).max.x(), 0.031);  // the island is gone
}

TEST(MeshCleanup, LeavesLargeHolesOpenAndCountsThem) {
  TriMesh mesh = BallWithIsland();
  const size_t ring = PunchHole(mesh, 500);
  MeshCleanupOptions options;
  options.target_faces = 0;
  options.max_hole_edges = ring - 1;
  const CleanedMesh cleaned = CleanupMesh(mesh, options);
  EXPECT_EQ(cleaned.summary.holes_filled, 0u);
  EXPECT_EQ(cleaned.summary.boundary_loops, 1u);
}

TEST(MeshCleanup, DecimatesToTheTargetWithSmallError) {
  const TriMesh mesh = PressedEllipsoid(Eigen::Vector3d(0.05, 0.03, 0.03), 0.02, 60, 120);
  MeshCleanupOptions options;
  options.target_faces = 2000;
  const CleanedMesh cleaned = CleanupMesh(mesh, options);
  EXPECT_LE(cleaned.mesh.n_faces(), 2000u);
  EXPECT_GE(cleaned.mesh.n_faces(), 1900u);
  EXPECT_EQ(cleaned.summary.boundary_loops, 0u);
  const MeshComparison cmp = CompareMeshes(cleaned.mesh, mesh);
  // 2000 faces on 100 x 60 x 60 mm: edges of about 5 mm, sagitta e^2 / 8R about 0.1 mm.
  EXPECT_LE(cmp.accuracy.median_m, 0.0002) << cmp.BriefReport();
  EXPECT_LE(cmp.accuracy.p95_m, 0.0008) << cmp.BriefReport();
  EXPECT_GE(cmp.completeness, 0.99) << cmp.BriefReport();
}

TEST(MeshCleanup, NothingStaysBelowTheGlass) {
  TriMesh mesh = PressedEllipsoid(Eigen::Vector3d::Constant(0.03), 0.02, 40, 80);
  for (const auto v : mesh.vertices()) mesh.set_point(v, mesh.point(v) - TriMesh::Point(0, 0, 0.001));
  MeshCleanupOptions options;
  options.target_faces = 0;
  const CleanedMesh cleaned = CleanupMesh(mesh, options);
  EXPECT_GT(cleaned.summary.clamped_vertices, 0u);
  EXPECT_GE(ComputeMeshStats(cleaned.mesh).min.z(), 0.0);
}

TEST(MeshCleanup, BadOptionsNameTheField) {
  MeshCleanupOptions options;
  options.target_faces = 2;
  try {
    options.Check();
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("MeshCleanupOptions::target_faces"), std::string::npos);
  }
}

}  // namespace
}  // namespace footscan
