#include "calib/pinhole_camera.h"

#include "core/error.h"
#include "core/rigid3.h"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include <random>
#include <vector>

namespace footscan {
namespace {

constexpr int kWidth = 1280;
constexpr int kHeight = 1024;

BrownConradyIntrinsics MakeIntrinsics(double k1, double k2 = 0.0, double p1 = 0.0, double p2 = 0.0,
                                      double k3 = 0.0) {
  return {1700.0, 1702.5, 641.3, 509.8, k1, k2, p1, p2, k3};
}

// Distortion sets from none to moderate, including k1 at both ends of -0.1..0.1.
std::vector<BrownConradyIntrinsics> DistortionCases() {
  return {MakeIntrinsics(0.0), MakeIntrinsics(-0.1, 0.05, 0.001, -0.0008, 0.0),
          MakeIntrinsics(0.1, -0.03, -0.0005, 0.0012, 0.01),
          MakeIntrinsics(-0.06, 0.03, 0.0004, -0.0003, -0.005),
          MakeIntrinsics(0.05, 0.2, 0.0, 0.0, -0.1)};
}

// Pixels over the whole sensor: a 17 px grid, the four corner pixel centres and the four
// outer corners of the sensor (-0.5 and size - 0.5).
std::vector<Eigen::Vector2d> PixelsOverImage() {
  std::vector<Eigen::Vector2d> pixels;
  for (int v = 0; v < kHeight; v += 17) {
    for (int u = 0; u < kWidth; u += 17) pixels.emplace_back(u, v);
  }
  for (double u : {-0.5, 0.0, kWidth - 1.0, kWidth - 0.5}) {
    for (double v : {-0.5, 0.0, kHeight - 1.0, kHeight - 0.5}) pixels.emplace_back(u, v);
  }
  return pixels;
}

TEST(PinholeCamera, AgreesWithOpenCvProjectPointsTo1e9Px) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (const BrownConradyIntrinsics& intrinsics : DistortionCases()) {
    const Rigid3d cam_from_world =
        Rigid3d::FromAngleAxis(Eigen::Vector3d(0.3, -0.2, 0.1), Eigen::Vector3d(0.05, -0.02, 0.4));
    std::vector<cv::Point3d> object_points;
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 200; ++i) {
      // Points inside the field of view, 0.2 to 0.8 m in front of the camera.
      const double depth = 0.5 + 0.3 * unit(rng);
      const Eigen::Vector3d in_cam(0.37 * depth * unit(rng), 0.3 * depth * unit(rng), depth);
      const Eigen::Vector3d in_world = cam_from_world.Inverse() * in_cam;
      points.push_back(in_world);
      object_points.emplace_back(in_world.x(), in_world.y(), in_world.z());
    }
    const Eigen::Vector3d rvec = cam_from_world.AngleAxis();
    const cv::Mat camera_matrix = (cv::Mat_<double>(3, 3) << intrinsics.fx, 0, intrinsics.cx, 0,
                                   intrinsics.fy, intrinsics.cy, 0, 0, 1);
    const cv::Mat dist = (cv::Mat_<double>(1, 5) << intrinsics.k1, intrinsics.k2, intrinsics.p1,
                          intrinsics.p2, intrinsics.k3);
    std::vector<cv::Point2d> expected;
    cv::projectPoints(object_points, cv::Vec3d(rvec.x(), rvec.y(), rvec.z()),
                      cv::Vec3d(cam_from_world.translation.x(), cam_from_world.translation.y(),
                                cam_from_world.translation.z()),
                      camera_matrix, dist, expected);
    const auto params = intrinsics.ToArray();
    double max_error_px = 0.0;
    for (size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(PinholeProject(params.data(), cam_from_world.rotation.coeffs().data(),
                                 cam_from_world.translation.data(), points[i].data(),
                                 pixel.data()));
      max_error_px =
          std::max(max_error_px, (pixel - Eigen::Vector2d(expected[i].x, expected[i].y)).norm());
    }
    EXPECT_LT(max_error_px, 1e-9) << "k1 = " << intrinsics.k1;
    RecordProperty("max_error_vs_opencv_px_k1_" + std::to_string(intrinsics.k1),
                   fmt::format("{:.3g}", max_error_px));
  }
}

TEST(PinholeCamera, UnprojectThenProjectRoundTripsTo1e9PxOverTheWholeImage) {
  for (const BrownConradyIntrinsics& intrinsics : DistortionCases()) {
    const PinholeCamera camera(intrinsics, kWidth, kHeight);
    double max_error_px = 0.0;
    for (const Eigen::Vector2d& pixel : PixelsOverImage()) {
      const std::optional<Eigen::Vector3d> ray = camera.UnprojectToCam(pixel);
      ASSERT_TRUE(ray.has_value()) << pixel.transpose();
      EXPECT_DOUBLE_EQ(ray->z(), 1.0);
      // Any point on the ray projects to the same pixel.
      const ProjectionResult result = camera.ProjectFromCam(0.37 * *ray);
      ASSERT_TRUE(result.ok());
      max_error_px = std::max(max_error_px, (result.pixel - pixel).norm());
    }
    EXPECT_LT(max_error_px, 1e-9) << "k1 = " << intrinsics.k1;
    RecordProperty("max_round_trip_error_px_k1_" + std::to_string(intrinsics.k1),
                   fmt::format("{:.3g}", max_error_px));
  }
}

TEST(PinholeCamera, UndistortInvertsDistortionAtTheCorners) {
  const auto params = MakeIntrinsics(-0.1, 0.05, 0.001, -0.0008).ToArray();
  // The normalised position of the sensor's far corner, about 0.48 from the axis.
  const Eigen::Vector2d corner((kWidth - 0.5 - 641.3) / 1700.0, (kHeight - 0.5 - 509.8) / 1702.5);
  const std::optional<Eigen::Vector2d> undistorted = BrownConradyUndistort(params.data(), corner);
  ASSERT_TRUE(undistorted.has_value());
  Eigen::Vector2d redistorted;
  BrownConradyDistort(params.data(), undistorted->x(), undistorted->y(), &redistorted.x(),
                      &redistorted.y());
  EXPECT_LT((redistorted - corner).norm(), 1e-15);
  // Barrel distortion (k1 < 0) pulls the image inwards, so the undistorted point lies further out.
  EXPECT_GT(undistorted->norm(), corner.norm() + 0.01);
}

TEST(PinholeCamera, JacobiansMatchCentralDifferences) {
  const PinholeCamera camera(MakeIntrinsics(-0.08, 0.04, 0.0007, -0.0005, 0.01), kWidth, kHeight);
  const Eigen::Vector3d point(0.11, -0.09, 0.42);
  const PinholeJacobians jacobians = camera.ProjectWithJacobians(point);
  ASSERT_EQ(jacobians.status, ProjectionStatus::kOk);
  EXPECT_LT((jacobians.pixel - camera.ProjectFromCam(point).pixel).norm(), 1e-12);
  for (int i = 0; i < 3; ++i) {
    const double h = 1e-6;
    Eigen::Vector3d plus = point, minus = point;
    plus[i] += h;
    minus[i] -= h;
    const Eigen::Vector2d numeric =
        (camera.ProjectFromCam(plus).pixel - camera.ProjectFromCam(minus).pixel) / (2 * h);
    // Central differences are accurate to ~1e-7 relative here; the pixel derivatives are ~4000
    // px/m.
    EXPECT_LT((jacobians.d_pixel_d_point.col(i) - numeric).norm(), 1e-5 * (1.0 + numeric.norm()));
  }
  const auto params = camera.intrinsics().ToArray();
  for (int i = 0; i < kPinholeNumParams; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(params[i]));
    auto plus = params, minus = params;
    plus[i] += h;
    minus[i] -= h;
    Eigen::Vector2d pixel_plus, pixel_minus;
    ASSERT_TRUE(PinholeProjectFromCam(plus.data(), point.data(), pixel_plus.data()));
    ASSERT_TRUE(PinholeProjectFromCam(minus.data(), point.data(), pixel_minus.data()));
    const Eigen::Vector2d numeric = (pixel_plus - pixel_minus) / (2 * h);
    EXPECT_LT((jacobians.d_pixel_d_intrinsics.col(i) - numeric).norm(),
              1e-5 * (1.0 + numeric.norm()))
        << "parameter " << i;
  }
}

TEST(PinholeCamera, PointsBehindTheCameraAreNotProjected) {
  const PinholeCamera camera(MakeIntrinsics(0.0), kWidth, kHeight);
  EXPECT_EQ(camera.ProjectFromCam(Eigen::Vector3d(0.1, 0.0, -0.5)).status,
            ProjectionStatus::kBehindCamera);
  EXPECT_EQ(camera.ProjectFromCam(Eigen::Vector3d(0.1, 0.0, 0.0)).status,
            ProjectionStatus::kBehindCamera);
  EXPECT_EQ(camera.ProjectWithJacobians(Eigen::Vector3d(0.0, 0.0, -1.0)).status,
            ProjectionStatus::kBehindCamera);
}

TEST(PinholeCamera, ConstructorRejectsBadParametersNamingTheField) {
  BrownConradyIntrinsics bad = MakeIntrinsics(0.0);
  bad.fx = -1700.0;
  try {
    PinholeCamera camera(bad, kWidth, kHeight);
    FAIL() << "negative focal length accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("PinholeCamera::fx = -1700: must be > 0"),
              std::string::npos)
        << error.what();
  }
  EXPECT_THROW(PinholeCamera(MakeIntrinsics(0.0), 0, kHeight), InvalidArgument);
}

TEST(PinholeCamera, QuaternionRotateMatchesEigenAlsoWhenNotNormalised) {
  const Eigen::Quaterniond rotation(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -3).normalized()));
  const Eigen::Vector3d point(0.3, -1.2, 2.5);
  const Eigen::Vector3d expected = rotation * point;
  Eigen::Vector4d scaled = 2.5 * rotation.coeffs();  // {x, y, z, w} times 2.5
  Eigen::Vector3d rotated;
  QuaternionRotate(scaled.data(), point.data(), rotated.data());
  EXPECT_LT((rotated - expected).norm(), 1e-14);
}

TEST(PinholeCamera, InImageUsesPixelCentresAtIntegers) {
  const PinholeCamera camera(MakeIntrinsics(0.0), kWidth, kHeight);
  EXPECT_TRUE(camera.InImage(Eigen::Vector2d(-0.5, -0.5)));
  EXPECT_TRUE(camera.InImage(Eigen::Vector2d(kWidth - 0.5, kHeight - 0.5)));
  EXPECT_FALSE(camera.InImage(Eigen::Vector2d(-0.51, 10.0)));
  EXPECT_FALSE(camera.InImage(Eigen::Vector2d(10.0, kHeight - 0.49)));
  EXPECT_FALSE(camera.InImage(Eigen::Vector2d(5.0, 5.0), 10.0));
}

}  // namespace
}  // namespace footscan
