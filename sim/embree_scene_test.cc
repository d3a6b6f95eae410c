#include "sim/embree_scene.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sim/scene_primitives.h"

namespace footscan {
namespace {

Scene SphereAndPlane() {
  Scene scene;
  SceneSphere sphere;
  sphere.center = Eigen::Vector3d(0.0, 0.0, 0.1);
  sphere.radius_m = 0.05;
  sphere.albedo = 0.7;
  scene.spheres.push_back(sphere);
  SceneMesh plane = MakeRectangleMesh({0, 0, 0}, {0.2, 0, 0}, {0, 0.2, 0});
  plane.albedo_function = [](const Eigen::Vector3d& p) { return p.x() > 0 ? 0.9 : 0.1; };
  plane.foreground = false;
  scene.meshes.push_back(plane);
  return scene;
}

TEST(EmbreeSceneTest, HitsTheSphereAndThePlaneAtTheirAnalyticDistances) {
  const Scene scene = SphereAndPlane();
  const EmbreeScene embree(scene, nullptr);
  const Eigen::Vector3d origin(0.01, 0.02, 0.5), down(0, 0, -1);
  const RayHit hit = embree.Intersect(origin, down, 0.0, INFINITY);
  ASSERT_TRUE(hit.hit());
  const double expected = 0.5 - 0.1 - std::sqrt(0.05 * 0.05 - 0.01 * 0.01 - 0.02 * 0.02);
  EXPECT_NEAR(hit.distance, expected, 1e-6);
  const Eigen::Vector3d point = origin + hit.distance * down;
  const SurfacePoint surface = embree.Surface(hit, point, down);
  EXPECT_EQ(surface.sphere_index, 0);
  EXPECT_TRUE(surface.foreground);
  EXPECT_NEAR(surface.albedo, 0.7, 1e-12);
  EXPECT_NEAR((surface.normal - (point - scene.spheres[0].center) / 0.05).norm(), 0.0, 1e-4);

  const RayHit plane_hit = embree.Intersect({0.15, -0.1, 0.3}, down, 0.0, INFINITY);
  ASSERT_TRUE(plane_hit.hit());
  EXPECT_NEAR(plane_hit.distance, 0.3, 1e-6);
  const SurfacePoint plane_surface =
      embree.Surface(plane_hit, Eigen::Vector3d(0.15, -0.1, 0.0), down);
  EXPECT_EQ(plane_surface.mesh_index, 0);
  EXPECT_FALSE(plane_surface.foreground);
  EXPECT_NEAR(plane_surface.albedo, 0.9, 1e-12);
  // Seen from below the plane's normal is flipped to face the viewer.
  const Eigen::Vector3d up(0, 0, 1);
  const RayHit from_below = embree.Intersect({-0.15, -0.1, -0.3}, up, 0.0, INFINITY);
  ASSERT_TRUE(from_below.hit());
  const SurfacePoint below = embree.Surface(from_below, Eigen::Vector3d(-0.15, -0.1, 0), up);
  EXPECT_NEAR(below.normal.z(), -1.0, 1e-6);
  EXPECT_NEAR(below.albedo, 0.1, 1e-12);
  EXPECT_FALSE(embree.Intersect({0.5, 0.5, 0.3}, down, 0.0, INFINITY).hit());
  EXPECT_FALSE(embree.Intersect(origin, down, 0.0, 0.3).hit()) << "t_far limits the ray";
}

TEST(EmbreeSceneTest, OcclusionRespectsTheSegment) {
  const Scene scene = SphereAndPlane();
  const EmbreeScene embree(scene, nullptr);
  const Eigen::Vector3d down(0, 0, -1);
  EXPECT_TRUE(embree.Occluded({0, 0, 0.5}, down, 0.0, 0.38));
  EXPECT_FALSE(embree.Occluded({0, 0, 0.5}, down, 0.0, 0.3));
  EXPECT_FALSE(embree.Occluded({0.3, 0.3, 0.5}, down, 0.0, 1.0));
}

TEST(EmbreeSceneTest, PacketsGiveTheSameHitsAsSingleRays) {
  const Scene scene = SphereAndPlane();
  const EmbreeScene embree(scene, nullptr);
  RayPacket16 packet;
  packet.Reset();
  Eigen::Vector3d origins[13], directions[13];
  for (int lane = 0; lane < 13; ++lane) {
    origins[lane] = Eigen::Vector3d(-0.3 + 0.05 * lane, 0.01, 0.4);
    directions[lane] = Eigen::Vector3d(0.1, -0.02 * lane, -1.0).normalized();
    packet.Set(lane, origins[lane], directions[lane], 0.0, INFINITY);
  }
  embree.Intersect(&packet);
  int hits = 0;
  for (int lane = 0; lane < 13; ++lane) {
    const RayHit single = embree.Intersect(origins[lane], directions[lane], 0.0, INFINITY);
    const RayHit packed = packet.Hit(lane);
    ASSERT_EQ(single.hit(), packed.hit()) << lane;
    if (!single.hit()) continue;
    ++hits;
    EXPECT_EQ(single.geometry, packed.geometry);
    EXPECT_EQ(single.primitive, packed.primitive);
    EXPECT_NEAR(single.distance, packed.distance, 1e-6);
  }
  EXPECT_GE(hits, 8);
  EXPECT_FALSE(packet.Hit(14).hit());
}

TEST(EmbreeSceneTest, AddsThePlateFrameOnlyWithAPlate) {
  Scene scene = SphereAndPlane();
  const GlassPlate plate;
  const EmbreeScene without(scene, nullptr);
  const EmbreeScene with(scene, &plate);
  EXPECT_EQ(with.num_triangles(), without.num_triangles() + 48);
  const Eigen::Vector3d down(0, 0, -1);
  const RayHit hit = with.Intersect({0.24, 0.0, 0.3}, down, 0.0, INFINITY);
  ASSERT_TRUE(hit.hit());
  const SurfacePoint surface = with.Surface(hit, {0.24, 0.0, 0.0}, down);
  EXPECT_EQ(surface.mesh_index, -1);
  EXPECT_FALSE(surface.foreground);
  EXPECT_NEAR(surface.albedo, scene.frame.albedo, 1e-12);
}

}  // namespace
}  // namespace footscan
