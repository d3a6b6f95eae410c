#include "calib/example_rigs.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <vector>

namespace footscan {
namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

// Points on the surface of a box: a grid of n x n per face.
std::vector<Eigen::Vector3d> BoxSurfacePoints(const WorldBox& box, int n) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double a = static_cast<double>(i) / (n - 1), b = static_cast<double>(j) / (n - 1);
      for (int axis = 0; axis < 3; ++axis) {
        for (double side : {0.0, 1.0}) {
          Eigen::Vector3d t;
          t[axis] = side;
          t[(axis + 1) % 3] = a;
          t[(axis + 2) % 3] = b;
          points.push_back(box.min + t.cwiseProduct(box.max - box.min));
        }
      }
    }
  }
  return points;
}

TEST(LookAt, LooksAtTheTargetWithOpenCvAxes) {
  const Eigen::Vector3d center(0.3, -0.2, 0.25), target(0.0, 0.0, 0.03);
  const Rigid3d cam_from_world = LookAt(center, target, Eigen::Vector3d::UnitZ());
  EXPECT_LT((cam_from_world.InverseTranslation() - center).norm(), 1e-12);
  const Eigen::Vector3d target_in_cam = cam_from_world * target;
  EXPECT_NEAR(target_in_cam.x(), 0.0, 1e-12);
  EXPECT_NEAR(target_in_cam.y(), 0.0, 1e-12);
  EXPECT_NEAR(target_in_cam.z(), (target - center).norm(), 1e-12);
  // Image y points down: a point above the target appears above it (smaller y).
  EXPECT_LT((cam_from_world * (target + 0.1 * Eigen::Vector3d::UnitZ())).y(), 0.0);
  EXPECT_THROW(LookAt(center, center, Eigen::Vector3d::UnitZ()), InvalidArgument);
  EXPECT_THROW(LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ()),
               InvalidArgument);
}

TEST(ExampleLabRig, MatchesTheArchitectureDescription) {
  const Rig rig = MakeExampleLabRig();
  EXPECT_FALSE(rig.FindProblem().has_value());
  ASSERT_EQ(rig.cameras.size(), 12u);
  ASSERT_TRUE(rig.plate.has_value());
  EXPECT_DOUBLE_EQ(rig.plate->thickness_m, 0.012);
  EXPECT_DOUBLE_EQ(rig.plate->refractive_index, 1.52);
  EXPECT_DOUBLE_EQ(rig.plate->size_x_m, 0.45);
  EXPECT_DOUBLE_EQ(rig.plate->size_y_m, 0.30);
  EXPECT_DOUBLE_EQ(rig.plate->offset_m, 0.0);
  EXPECT_DOUBLE_EQ(rig.trigger.frame_rate_hz, 60.0);
  std::map<std::string, int> pods;
  int above = 0, below = 0;
  const Eigen::Vector3d foot_center(0.0, 0.0, 0.05);
  for (const RigCamera& camera : rig.cameras) {
    ++pods[camera.pod];
    EXPECT_EQ(camera.width, 1280);
    EXPECT_EQ(camera.height, 1024);
    EXPECT_NEAR(camera.intrinsics.fx, 1700.0, 20.0);
    EXPECT_LE(std::abs(camera.intrinsics.k1), 0.1);  // mild distortion
    const Eigen::Vector3d center = camera.center_in_world();
    if (camera.role == CameraRole::kAbove) {
      ++above;
      const Eigen::Vector3d offset = center - foot_center;
      EXPECT_NEAR(offset.norm(), 0.47, 0.05) << camera.name;
      const double elevation_deg =
          std::asin((center.z() - 0.025) / (center - Eigen::Vector3d(0, 0, 0.025)).norm()) /
          kDegree;
      EXPECT_GE(elevation_deg, 19.0) << camera.name;
      EXPECT_LE(elevation_deg, 45.0) << camera.name;
    } else {
      ++below;
      EXPECT_NEAR(center.z(), -0.35, 1e-12) << camera.name;
    }
  }
  EXPECT_EQ(above, 8);
  EXPECT_EQ(below, 4);
  EXPECT_EQ(pods.size(), 6u);
  for (const auto& [pod, count] : pods) EXPECT_EQ(count, 2) << pod;
}

TEST(ExampleLabRig, FootRegionProjectsInsideEveryCameraAboveTheGlass) {
  const Rig rig = MakeExampleLabRig();
  const std::vector<Eigen::Vector3d> points = BoxSurfacePoints(LabFootRegion(), 9);
  for (const RigCamera& camera : rig.cameras) {
    if (camera.role != CameraRole::kAbove) continue;
    const PinholeCamera pinhole = camera.Pinhole();
    for (const Eigen::Vector3d& point : points) {
      const ProjectionResult result = rig.Project(camera.id, point);
      ASSERT_TRUE(result.ok()) << camera.name;
      EXPECT_TRUE(pinhole.InImage(result.pixel, 2.0))
          << camera.name << " sees " << point.transpose() << " at " << result.pixel.transpose();
    }
  }
}

// With f = 1700 px at 0.35 m a camera sees about 0.26 x 0.21 m of the glass, less than the
// 0.3 m foot, so each pod under the glass covers its half of the sole: the heel pod x <= 0,
// the forefoot pod x >= 0; together they see all of it (and the arch up to 3 cm).
TEST(ExampleLabRig, CamerasBelowSeeTheirHalfOfTheSoleThroughThePlate) {
  const Rig rig = MakeExampleLabRig();
  const WorldBox foot = LabFootRegion();
  for (const RigCamera& camera : rig.cameras) {
    if (camera.role != CameraRole::kBelow) continue;
    WorldBox half = foot;
    if (camera.pod == "below-heel")
      half.max.x() = 0.0;
    else
      half.min.x() = 0.0;
    half.max.z() = 0.03;
    const RefractiveCamera refractive(camera.Pinhole(), camera.cam_from_world, *rig.plate);
    double max_refraction_px = 0.0;
    for (const Eigen::Vector3d& point : BoxSurfacePoints(half, 7)) {
      const ProjectionResult result = rig.Project(camera.id, point);
      ASSERT_TRUE(result.ok()) << camera.name << ": " << ProjectionStatusMessage(result.status);
      EXPECT_TRUE(refractive.pinhole().InImage(result.pixel, 2.0))
          << camera.name << " sees " << point.transpose() << " at " << result.pixel.transpose();
      // The ray crosses the plate inside its 450 x 300 mm extent.
      const std::optional<WorldRay> ray = refractive.Unproject(result.pixel);
      ASSERT_TRUE(ray.has_value());
      EXPECT_LT(std::abs(ray->origin.x()), rig.plate->size_x_m / 2);
      EXPECT_LT(std::abs(ray->origin.y()), rig.plate->size_y_m / 2);
      // Looking through the glass matters: a pinhole in air would put the point elsewhere.
      const ProjectionResult in_air =
          camera.Pinhole().ProjectFromCam(camera.cam_from_world * point);
      ASSERT_TRUE(in_air.ok());
      max_refraction_px = std::max(max_refraction_px, (in_air.pixel - result.pixel).norm());
    }
    RecordProperty("max_refraction_px_" + camera.name, std::to_string(max_refraction_px));
    // REFRACTION.md: "several to tens of pixels" for a 1700 px lens at 0.35 m.
    EXPECT_GT(max_refraction_px, 5.0) << camera.name;
    EXPECT_LT(max_refraction_px, 60.0) << camera.name;
    // A point under the glass is not visible.
    EXPECT_EQ(rig.Project(camera.id, Eigen::Vector3d(0.0, 0.0, -0.02)).status,
              ProjectionStatus::kPointBelowGlassTop);
  }
}

}  // namespace
}  // namespace footscan
