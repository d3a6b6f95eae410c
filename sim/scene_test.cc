#include "sim/scene.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "core/mesh.h"
#include "sim/scene_primitives.h"

namespace footscan {
namespace {

TEST(ScenePrimitivesTest, EllipsoidHasIcosphereCountsAndLiesOnTheEllipsoid) {
  const Eigen::Vector3d center(0.01, -0.02, 0.05), radii(0.13, 0.045, 0.04);
  const SceneMesh mesh = MakeEllipsoidMesh(center, radii, 5);
  EXPECT_EQ(mesh.vertices.rows(), 10 * 1024 + 2);
  EXPECT_EQ(mesh.faces.rows(), 20 * 1024);
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    const Eigen::Vector3d p = mesh.vertices.row(v).transpose();
    EXPECT_NEAR((p - center).cwiseQuotient(radii).norm(), 1.0, 1e-12);
  }
  // Closed and consistently oriented: OpenMesh accepts it and it has no boundary.
  const MeshStats stats = ComputeMeshStats(MeshFromArrays(mesh.vertices, mesh.faces));
  EXPECT_EQ(stats.boundary_edges, 0u);
  const double volume = 4.0 / 3.0 * M_PI * radii.prod();
  EXPECT_NEAR(stats.volume_m3, volume, 0.005 * volume);
}

TEST(ScenePrimitivesTest, RectangleAndBoxHaveTheirArea) {
  const SceneMesh rectangle =
      MakeRectangleMesh({0, 0, 0.1}, {0.02, 0, 0}, {0, 0.03, 0}, /*cells=*/3);
  EXPECT_EQ(rectangle.vertices.rows(), 16);
  EXPECT_EQ(rectangle.faces.rows(), 18);
  const MeshStats stats = ComputeMeshStats(MeshFromArrays(rectangle.vertices, rectangle.faces));
  EXPECT_NEAR(stats.area_m2, 0.04 * 0.06, 1e-12);
  const SceneMesh box = MakeBoxMesh({0, 0, 0}, {0.1, 0.2, 0.3});
  const MeshStats box_stats = ComputeMeshStats(MeshFromArrays(box.vertices, box.faces));
  EXPECT_EQ(box_stats.boundary_edges, 0u);
  EXPECT_NEAR(box_stats.volume_m3, 0.006, 1e-12);  // positive: faces point outward
}

TEST(ScenePrimitivesTest, PlateFrameSurroundsThePlate) {
  const GlassPlate plate;
  PlateFrameOptions options;
  const SceneMesh frame = MakePlateFrameMesh(plate, options);
  EXPECT_FALSE(frame.foreground);
  EXPECT_EQ(frame.faces.rows(), 4 * 12);
  const Eigen::Vector3d min = frame.vertices.colwise().minCoeff().transpose();
  const Eigen::Vector3d max = frame.vertices.colwise().maxCoeff().transpose();
  EXPECT_NEAR(max.x(), 0.5 * plate.size_x_m + options.bar_width_m, 1e-12);
  EXPECT_NEAR(min.y(), -0.5 * plate.size_y_m - options.bar_width_m, 1e-12);
  EXPECT_NEAR(max.z(), 0.0, 1e-12);
  EXPECT_NEAR(min.z(), -options.bar_depth_m, 1e-12);
  // No bar covers the glass itself.
  for (Eigen::Index f = 0; f < frame.faces.rows(); ++f) {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int c = 0; c < 3; ++c) centroid += frame.vertices.row(frame.faces(f, c)).transpose();
    centroid /= 3.0;
    EXPECT_FALSE(std::abs(centroid.x()) < 0.5 * plate.size_x_m - 1e-9 &&
                 std::abs(centroid.y()) < 0.5 * plate.size_y_m - 1e-9);
  }
}

TEST(SceneTest, CheckNamesTheBadField) {
  Scene scene;
  scene.meshes.push_back(MakeBoxMesh({0, 0, 0}, {1, 1, 1}));
  scene.Check();
  EXPECT_EQ(scene.NumTriangles(), 12u);
  scene.meshes[0].faces(3, 1) = 8;
  try {
    scene.Check();
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("faces[3]: index 8 out of range for 8 vertices"),
              std::string::npos)
        << error.what();
  }
  scene.meshes[0].faces(3, 1) = 7;
  scene.meshes[0].vertex_albedo = {0.5f, 0.5f};
  EXPECT_THROW(scene.Check(), InvalidArgument);
  scene.meshes[0].vertex_albedo.clear();
  scene.glass_transmittance = 0.0;
  EXPECT_THROW(scene.Check(), InvalidArgument);
  scene.glass_transmittance = 0.9;
  scene.spheres.push_back(SceneSphere{});
  scene.spheres[0].radius_m = -1.0;
  EXPECT_THROW(scene.Check(), InvalidArgument);
}

}  // namespace
}  // namespace footscan
