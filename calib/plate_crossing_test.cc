// Projection across the plate from above (a board held under the glass seen by a camera above
// it): the pixel's ray, refracted by Snell's law at both surfaces, passes through the point;
// the sides are classified as the bundle adjustment needs them.
#include "calib/plate_crossing.h"

#include <gtest/gtest.h>

#include "calib/example_rigs.h"

namespace footscan {
namespace {

// Distance from `point` to the ray of `pixel` of a camera above, refracted down through the
// plate (normal +z, top at offset, thickness t): the path of the light, traced by hand.
double RayMiss(const RigCamera& camera, const GlassPlate& plate, const Eigen::Vector2d& pixel,
               const Eigen::Vector3d& point) {
  const Eigen::Vector3d in_cam = *camera.Pinhole().UnprojectToCam(pixel);
  const Eigen::Vector3d d = (camera.cam_from_world.rotation.inverse() * in_cam).normalized();
  const Eigen::Vector3d center = camera.center_in_world();
  const Eigen::Vector3d down = -plate.normal;
  const Eigen::Vector3d top = center + ((plate.offset_m - center.z()) / d.z()) * d;
  Eigen::Vector3d in_glass;
  EXPECT_TRUE(internal::Refract(d.data(), down.data(), 1.0 / plate.refractive_index, in_glass.data()));
  const Eigen::Vector3d bottom = top + (-plate.thickness_m / in_glass.z()) * in_glass;
  Eigen::Vector3d out;
  EXPECT_TRUE(internal::Refract(in_glass.data(), down.data(), plate.refractive_index, out.data()));
  EXPECT_NEAR(out.dot(d), 1.0, 1e-12);  // leaves parallel to the incoming ray
  const Eigen::Vector3d to_point = point - bottom;
  return (to_point - to_point.dot(out) * out).norm();
}

TEST(PlateCrossing, CameraAboveSeesPointsUnderTheGlassThroughIt) {
  const Rig rig = MakeExampleLabRig();
  const GlassPlate& plate = *rig.plate;
  int checked = 0;
  for (const RigCamera& camera : rig.cameras) {
    if (camera.role != CameraRole::kAbove) continue;
    for (const Eigen::Vector3d& point : {Eigen::Vector3d(0.0, 0.0, -0.03), Eigen::Vector3d(0.05, -0.03, -0.05),
                                         Eigen::Vector3d(-0.06, 0.04, -0.02)}) {
      const ProjectionResult projected = ProjectAcrossPlate(camera, &plate, point);
      ASSERT_TRUE(projected.ok()) << camera.name;
      EXPECT_LT(RayMiss(camera, plate, projected.pixel, point), 1e-9) << camera.name;
      // Refraction moves the image by pixels: a pinhole projection is clearly elsewhere.
      RigCamera pinhole_only = camera;
      const ProjectionResult straight = ProjectAcrossPlate(pinhole_only, nullptr, point);
      ASSERT_TRUE(straight.ok());
      EXPECT_GT((straight.pixel - projected.pixel).norm(), 2.0) << camera.name;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 24);
}

TEST(PlateCrossing, SidesAndCrossings) {
  const Rig rig = MakeExampleLabRig();
  const GlassPlate& plate = *rig.plate;
  EXPECT_FALSE(BelowGlassMiddle(plate, Eigen::Vector3d(0, 0, 0.0)));       // on the top
  EXPECT_FALSE(BelowGlassMiddle(plate, Eigen::Vector3d(0, 0, -0.0059)));
  EXPECT_TRUE(BelowGlassMiddle(plate, Eigen::Vector3d(0, 0, -0.0061)));
  EXPECT_TRUE(BelowGlassMiddle(plate, Eigen::Vector3d(0, 0, -0.05)));
  EXPECT_EQ(CrossingFor(CameraRole::kBelow, false), PlateCrossing::kUpward);
  EXPECT_EQ(CrossingFor(CameraRole::kBelow, true), PlateCrossing::kNone);
  EXPECT_EQ(CrossingFor(CameraRole::kAbove, true), PlateCrossing::kDownward);
  EXPECT_EQ(CrossingFor(CameraRole::kAbove, false), PlateCrossing::kNone);
  // A camera below sees points above as Rig::Project does, and points under the glass directly.
  for (const RigCamera& camera : rig.cameras) {
    if (camera.role != CameraRole::kBelow) continue;
    const Eigen::Vector3d above(0.02, 0.01, 0.03);
    EXPECT_LT((ProjectAcrossPlate(camera, &plate, above).pixel - rig.Project(camera.id, above).pixel).norm(), 1e-9);
    const Eigen::Vector3d below(0.02, 0.01, -0.05);
    const ProjectionResult direct = ProjectAcrossPlate(camera, &plate, below);
    ASSERT_TRUE(direct.ok());
    EXPECT_LT((direct.pixel - camera.Pinhole().ProjectFromCam(camera.cam_from_world * below).pixel).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace footscan
