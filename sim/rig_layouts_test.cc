#include "sim/rig_layouts.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "calib/example_rigs.h"
#include "core/error.h"

namespace footscan {
namespace {

// The default layout is the canonical lab rig: identical to calib's example rig.
TEST(RigLayouts, LabEqualsExampleLabRig) {
  const RigLayout layout = MakeLabRigLayout();
  const Rig example = MakeExampleLabRig();
  ASSERT_EQ(layout.rig.cameras.size(), example.cameras.size());
  EXPECT_EQ(layout.rig.name, example.name);
  EXPECT_EQ(layout.rig.trigger.frame_rate_hz, example.trigger.frame_rate_hz);
  EXPECT_EQ(layout.rig.plate->thickness_m, example.plate->thickness_m);
  EXPECT_EQ(layout.rig.plate->refractive_index, example.plate->refractive_index);
  for (size_t i = 0; i < example.cameras.size(); ++i) {
    const RigCamera& a = layout.rig.cameras[i];
    const RigCamera& b = example.cameras[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.pod, b.pod);
    EXPECT_EQ(a.role, b.role);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    EXPECT_EQ(a.intrinsics, b.intrinsics) << a.name;
    EXPECT_LT((a.center_in_world() - b.center_in_world()).norm(), 1e-12) << a.name;
    EXPECT_LT(RotationDistance(a.cam_from_world, b.cam_from_world), 1e-12) << a.name;
  }
}

// Every camera of a generated rig sees the middle of the foot region, and the layout follows
// its parameters.
TEST(RigLayouts, GeneratorFollowsParameters) {
  RigLayoutOptions options;
  options.name = "wide";
  options.above_pods = 6;
  options.above_elevations_rad.clear();
  options.above_distance_m = 0.6;
  options.below_pods = 3;
  options.below_height_m = -0.4;
  options.width = 640;
  options.height = 480;
  options.focal_px = 900.0;
  options.glass_thickness_m = 0.010;
  options.glass_index = 1.50;
  options.above_projectors = 3;
  options.below_projectors = 2;
  options.projector_width = 320;
  options.projector_height = 240;
  const RigLayout layout = MakeRigLayout(options);
  ASSERT_EQ(layout.rig.cameras.size(), 18u);
  EXPECT_EQ(layout.rig.plate->thickness_m, 0.010);
  EXPECT_EQ(layout.rig.plate->refractive_index, 1.50);
  int above = 0, below = 0;
  for (const RigCamera& camera : layout.rig.cameras) {
    EXPECT_EQ(camera.width, 640);
    EXPECT_NEAR(camera.intrinsics.fx, 900.0, 12.0);
    const Eigen::Vector3d center = camera.center_in_world();
    if (camera.role == CameraRole::kAbove) {
      ++above;
      const double distance = (center - options.above_target).norm();
      EXPECT_NEAR(distance, std::hypot(0.6, 0.05), 1e-9) << camera.name;
      const double elevation = std::asin((center - options.above_target).z() / distance);
      EXPECT_GE(elevation, options.above_elevation_min_rad - 0.01);
      EXPECT_LE(elevation, options.above_elevation_max_rad + 0.01);
    } else {
      ++below;
      EXPECT_NEAR(center.z(), -0.4, 1e-12);
    }
    const Eigen::Vector3d target(camera.role == CameraRole::kBelow ? center.x() : 0.0, 0.0, 0.02);
    const ProjectionResult projection = layout.rig.Project(camera.id, target);
    ASSERT_TRUE(projection.ok()) << camera.name;
    EXPECT_TRUE(camera.Pinhole().InImage(projection.pixel, 50.0)) << camera.name;
  }
  EXPECT_EQ(above, 12);
  EXPECT_EQ(below, 6);
  ASSERT_EQ(layout.projectors.size(), 5u);
  for (const Projector& projector : layout.projectors) {
    EXPECT_EQ(projector.pattern.width, 320);
    const Eigen::Vector3d target = projector.role == CameraRole::kAbove
                                       ? options.above_target
                                       : Eigen::Vector3d(projector.center_in_world().x(), 0, 0);
    const Eigen::Vector3d in_projector = projector.projector_from_world * target;
    EXPECT_GT(in_projector.z(), 0.0) << projector.name;
    EXPECT_NEAR(in_projector.x() / in_projector.z(), 0.0, 1e-9) << projector.name;
  }
  EXPECT_EQ(layout.projectors[3].role, CameraRole::kBelow);
}

TEST(RigLayouts, SeededPatterns) {
  RigLayoutOptions options;
  options.projector_width = 200;
  options.projector_height = 160;
  const RigLayout a = MakeRigLayout(options);
  const RigLayout b = MakeRigLayout(options);
  options.seed = 2;
  const RigLayout c = MakeRigLayout(options);
  ASSERT_EQ(a.projectors.size(), 3u);
  EXPECT_EQ(a.projectors[0].pattern.values, b.projectors[0].pattern.values);
  EXPECT_NE(a.projectors[0].pattern.values, c.projectors[0].pattern.values);
  EXPECT_NE(a.projectors[0].pattern.values, a.projectors[1].pattern.values);
}

TEST(RigLayouts, CheckNamesTheField) {
  RigLayoutOptions options;
  options.above_pods = 3;  // 4 elevations given
  EXPECT_THROW(MakeRigLayout(options), InvalidArgument);
  options = RigLayoutOptions{};
  options.below_height_m = -0.005;  // inside the glass
  try {
    MakeRigLayout(options);
    ADD_FAILURE() << "accepted a camera inside the glass";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("below_height_m"), std::string::npos);
  }
  options = RigLayoutOptions{};
  options.above_pods = 0;
  options.below_pods = 0;
  EXPECT_THROW(MakeRigLayout(options), InvalidArgument);
  options.below_pods = 1;
  options.above_elevations_rad.clear();
  EXPECT_EQ(MakeRigLayout(options).rig.cameras.size(), 2u);
}

}  // namespace
}  // namespace footscan
