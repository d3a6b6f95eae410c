#include "calib/refractive_camera.h"

#include "calib/example_rigs.h"
#include "core/error.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/numeric_diff_cost_function.h>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

namespace footscan {
namespace {

constexpr int kWidth = 1280;
constexpr int kHeight = 1024;
constexpr double kDegree = std::numbers::pi / 180.0;

PinholeCamera LabPinhole() {
  return PinholeCamera({1700.0, 1701.2, 642.0, 509.0, -0.06, 0.03, 0.0004, -0.0003, 0.0}, kWidth,
                       kHeight);
}

// A camera 0.35 m under the glass, a little off-centre and tilted, like the lab's below pods.
RefractiveCamera LabRefractiveCamera(const GlassPlate& plate = GlassPlate{}) {
  return RefractiveCamera(LabPinhole(),
                          LookAt(Eigen::Vector3d(0.03, -0.02, -0.35),
                                 Eigen::Vector3d(0.0, 0.01, 0.0), Eigen::Vector3d::UnitY()),
                          plate);
}

// A plate tilted by 3 degrees, its top 5 mm above the world origin and 10 mm thick.
GlassPlate TiltedPlate() {
  GlassPlate plate;
  plate.normal = Eigen::Vector3d(std::sin(3.0 * kDegree), 0.0, std::cos(3.0 * kDegree));
  plate.offset_m = 0.005;
  plate.thickness_m = 0.010;
  return plate;
}

std::vector<Eigen::Vector2d> PixelsOverImage(int step) {
  std::vector<Eigen::Vector2d> pixels;
  for (int v = 0; v < kHeight; v += step) {
    for (int u = 0; u < kWidth; u += step) pixels.emplace_back(u, v);
  }
  for (double u : {-0.5, kWidth - 0.5}) {
    for (double v : {-0.5, kHeight - 0.5}) pixels.emplace_back(u, v);
  }
  return pixels;
}

double Sine(const Eigen::Vector3d& unit_direction, const Eigen::Vector3d& normal) {
  return unit_direction.cross(normal).norm();
}

TEST(RefractiveCamera, SnellsLawHoldsAtBothSurfacesTo1e12) {
  for (const GlassPlate& plate : {GlassPlate{}, TiltedPlate()}) {
    const RefractiveCamera camera = LabRefractiveCamera(plate);
    const Eigen::Vector3d& n = plate.normal;
    const double index = plate.refractive_index;
    for (const Eigen::Vector2d& pixel : PixelsOverImage(32)) {
      const RefractedRay ray = camera.TracePixel(pixel);
      ASSERT_EQ(ray.status, ProjectionStatus::kOk) << pixel.transpose();
      // n_air sin(theta_air) = n_glass sin(theta_glass) = n_air sin(theta_out).
      EXPECT_NEAR(Sine(ray.direction_air, n), index * Sine(ray.direction_glass, n), 1e-12);
      EXPECT_NEAR(index * Sine(ray.direction_glass, n), Sine(ray.direction_out, n), 1e-12);
      // Each refracted ray stays in the plane of incidence and the slab keeps the direction.
      const Eigen::Vector3d plane_normal = ray.direction_air.cross(n);
      EXPECT_NEAR(plane_normal.dot(ray.direction_glass), 0.0, 1e-12);
      EXPECT_NEAR(plane_normal.dot(ray.direction_out), 0.0, 1e-12);
      EXPECT_LT((ray.direction_out - ray.direction_air).norm(), 1e-12);
      // The crossings lie on the surfaces and on the camera's ray.
      EXPECT_NEAR(n.dot(ray.bottom_point), plate.offset_m - plate.thickness_m, 1e-12);
      EXPECT_NEAR(n.dot(ray.top_point), plate.offset_m, 1e-12);
      EXPECT_LT((ray.bottom_point - ray.center).cross(ray.direction_air).norm(), 1e-12);
    }
  }
}

TEST(RefractiveCamera, ForwardAndBackProjectionRoundTripTo1e9Px) {
  for (const GlassPlate& plate : {GlassPlate{}, TiltedPlate()}) {
    const RefractiveCamera camera = LabRefractiveCamera(plate);
    double max_error_px = 0.0;
    for (const Eigen::Vector2d& pixel : PixelsOverImage(17)) {
      const std::optional<WorldRay> ray = camera.Unproject(pixel);
      ASSERT_TRUE(ray.has_value()) << pixel.transpose();
      // On the top surface (contact), just above it, and at the top of a foot.
      for (double distance_m : {0.0, 0.004, 0.03, 0.25}) {
        const ProjectionResult result = camera.Project(ray->origin + distance_m * ray->direction);
        ASSERT_TRUE(result.ok()) << ProjectionStatusMessage(result.status);
        max_error_px = std::max(max_error_px, (result.pixel - pixel).norm());
      }
    }
    EXPECT_LT(max_error_px, 1e-9);
    RecordProperty(plate.offset_m == 0.0 ? "max_round_trip_error_px_level_plate"
                                         : "max_round_trip_error_px_tilted_plate",
                   fmt::format("{:.3g}", max_error_px));
  }
}

// The pixel whose back-projected ray passes closest to `point`, by pattern search over the
// image (no use of the forward model): a coarse 8 px grid, then a 3 x 3 stencil halving its step.
Eigen::Vector2d BruteForcePixel(const RefractiveCamera& camera, const Eigen::Vector3d& point) {
  auto distance_to_ray = [&](const Eigen::Vector2d& pixel) {
    const std::optional<WorldRay> ray = camera.Unproject(pixel);
    if (!ray) return 1e9;
    return (point - ray->origin).cross(ray->direction).norm();
  };
  Eigen::Vector2d best(0.0, 0.0);
  double best_distance = 1e9;
  for (int v = 0; v < kHeight; v += 8) {
    for (int u = 0; u < kWidth; u += 8) {
      const double d = distance_to_ray(Eigen::Vector2d(u, v));
      if (d < best_distance) best_distance = d, best = Eigen::Vector2d(u, v);
    }
  }
  for (double step = 8.0; step > 1e-10;) {
    Eigen::Vector2d candidate = best;
    for (int du = -1; du <= 1; ++du) {
      for (int dv = -1; dv <= 1; ++dv) {
        const Eigen::Vector2d trial = best + step * Eigen::Vector2d(du, dv);
        const double d = distance_to_ray(trial);
        if (d < best_distance) best_distance = d, candidate = trial;
      }
    }
    if (candidate == best) step *= 0.5;
    best = candidate;
  }
  return best;
}

TEST(RefractiveCamera, ForwardProjectionAgreesWithBruteForceRaySearch) {
  const RefractiveCamera camera = LabRefractiveCamera();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(-0.12, 0.12), y(-0.06, 0.06), z(0.0, 0.1);
  double max_error_px = 0.0;
  for (int i = 0; i < 12; ++i) {
    const Eigen::Vector3d point(x(rng), y(rng), i == 0 ? 0.0 : z(rng));
    const ProjectionResult result = camera.Project(point);
    ASSERT_TRUE(result.ok());
    ASSERT_TRUE(camera.pinhole().InImage(result.pixel, 8.0)) << result.pixel.transpose();
    const double error_px = (BruteForcePixel(camera, point) - result.pixel).norm();
    EXPECT_LT(error_px, 1e-6) << point.transpose();
    max_error_px = std::max(max_error_px, error_px);
  }
  RecordProperty("max_error_vs_brute_force_px", fmt::format("{:.3g}", max_error_px));
}

TEST(RefractiveCamera, DerivativesMatchNumericDifferentiation) {
  const RefractiveCamera camera = LabRefractiveCamera(TiltedPlate());
  const Eigen::Vector3d point(0.07, -0.04, 0.02);
  const RefractiveJacobians jacobians = camera.ProjectWithJacobians(point);
  ASSERT_EQ(jacobians.status, ProjectionStatus::kOk);
  EXPECT_LT((jacobians.pixel - camera.Project(point).pixel).norm(), 1e-12);

  const auto q = camera.cam_from_world().rotation.coeffs();
  const Eigen::Vector3d t = camera.cam_from_world().translation;
  const double index = camera.plate().refractive_index;
  auto project = [&](const std::array<double, kPinholeNumParams>& intrinsics,
                     const std::array<double, kPlateNumParams>& plate, const Eigen::Vector3d& at) {
    Eigen::Vector2d pixel;
    EXPECT_EQ(RefractiveProject(intrinsics.data(), q.data(), t.data(), plate.data(), index,
                                at.data(), pixel.data()),
              ProjectionStatus::kOk);
    return pixel;
  };
  const auto intrinsics = camera.pinhole().intrinsics().ToArray();
  const auto plate = camera.plate().ToArray();
  auto expect_column = [](const Eigen::Vector2d& analytic, const Eigen::Vector2d& numeric,
                          const char* what, int i) {
    // Central differences with h = 1e-6 are accurate to about 1e-7 relative.
    EXPECT_LT((analytic - numeric).norm(), 1e-6 * (1.0 + numeric.norm())) << what << " " << i;
  };
  for (int i = 0; i < 3; ++i) {
    const double h = 1e-6;
    Eigen::Vector3d plus = point, minus = point;
    plus[i] += h;
    minus[i] -= h;
    expect_column(jacobians.d_pixel_d_point.col(i),
                  (project(intrinsics, plate, plus) - project(intrinsics, plate, minus)) / (2 * h),
                  "point", i);
  }
  for (int i = 0; i < kPinholeNumParams; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(intrinsics[i]));
    auto plus = intrinsics, minus = intrinsics;
    plus[i] += h;
    minus[i] -= h;
    expect_column(jacobians.d_pixel_d_intrinsics.col(i),
                  (project(plus, plate, point) - project(minus, plate, point)) / (2 * h),
                  "intrinsic", i);
  }
  for (int i = 0; i < kPlateNumParams; ++i) {
    const double h = 1e-7;
    auto plus = plate, minus = plate;
    plus[i] += h;
    minus[i] -= h;
    expect_column(jacobians.d_pixel_d_plate.col(i),
                  (project(intrinsics, plus, point) - project(intrinsics, minus, point)) / (2 * h),
                  "plate", i);
  }
  // The thickness matters even for this ray, 8 degrees off the normal: 0.13 px per mm.
  EXPECT_GT(jacobians.d_pixel_d_plate.col(4).norm() * 0.001, 0.1);
}

// A reprojection residual as calibration will write it, checked by Ceres' GradientChecker
// over every parameter block: intrinsics, rotation, translation, plate and point.
struct RefractiveReprojection {
  Eigen::Vector2d observed;
  double index;
  template <typename T>
  bool operator()(const T* intrinsics, const T* q, const T* t, const T* plate, const T* point,
                  T* residual) const {
    T pixel[2];
    if (RefractiveProject(intrinsics, q, t, plate, index, point, pixel) != ProjectionStatus::kOk) {
      return false;
    }
    residual[0] = pixel[0] - T(observed.x());
    residual[1] = pixel[1] - T(observed.y());
    return true;
  }
};

TEST(RefractiveCamera, CeresAutodiffAgreesWithCeresNumericDiff) {
  const RefractiveCamera camera = LabRefractiveCamera(TiltedPlate());
  auto intrinsics = camera.pinhole().intrinsics().ToArray();
  Eigen::Vector4d q = camera.cam_from_world().rotation.coeffs();
  Eigen::Vector3d t = camera.cam_from_world().translation;
  auto plate = camera.plate().ToArray();
  Eigen::Vector3d point(-0.05, 0.03, 0.01);
  const RefractiveReprojection functor{Eigen::Vector2d(600.0, 500.0),
                                       camera.plate().refractive_index};
  ceres::AutoDiffCostFunction<RefractiveReprojection, 2, kPinholeNumParams, 4, 3, kPlateNumParams,
                              3>
      autodiff(new RefractiveReprojection(functor));
  ceres::NumericDiffOptions options;
  options.relative_step_size = 1e-6;
  ceres::NumericDiffCostFunction<RefractiveReprojection, ceres::CENTRAL, 2, kPinholeNumParams, 4, 3,
                                 kPlateNumParams, 3>
      numeric(new RefractiveReprojection(functor), ceres::TAKE_OWNERSHIP, 2, options);
  const double* parameters[] = {intrinsics.data(), q.data(), t.data(), plate.data(), point.data()};
  const int sizes[] = {kPinholeNumParams, 4, 3, kPlateNumParams, 3};
  std::vector<std::vector<double>> jacobian_auto(5), jacobian_numeric(5);
  double* auto_ptrs[5];
  double* numeric_ptrs[5];
  for (int b = 0; b < 5; ++b) {
    jacobian_auto[b].resize(2 * sizes[b]);
    jacobian_numeric[b].resize(2 * sizes[b]);
    auto_ptrs[b] = jacobian_auto[b].data();
    numeric_ptrs[b] = jacobian_numeric[b].data();
  }
  double residual_auto[2], residual_numeric[2];
  ASSERT_TRUE(autodiff.Evaluate(parameters, residual_auto, auto_ptrs));
  ASSERT_TRUE(numeric.Evaluate(parameters, residual_numeric, numeric_ptrs));
  EXPECT_EQ(residual_auto[0], residual_numeric[0]);
  for (int b = 0; b < 5; ++b) {
    for (int i = 0; i < 2 * sizes[b]; ++i) {
      const double expected = jacobian_numeric[b][i];
      EXPECT_NEAR(jacobian_auto[b][i], expected, 1e-5 * (1.0 + std::abs(expected)))
          << "block " << b << " entry " << i;
    }
  }
}

TEST(RefractiveCamera, LateralShiftMatchesRefractionMd) {
  const GlassPlate plate;  // 12 mm, n = 1.52
  const auto params = plate.ToArray();
  for (const auto& [angle_deg, documented_mm] : {std::pair{10.0, 0.7}, std::pair{40.0, 3.4}}) {
    const double theta = angle_deg * kDegree;
    const Eigen::Vector3d origin(0.0, 0.0, -0.3);
    const Eigen::Vector3d direction(std::sin(theta), 0.0, std::cos(theta));
    Eigen::Vector3d top, out;
    ASSERT_EQ(RefractThroughPlate(params.data(), plate.refractive_index, origin.data(),
                                  direction.data(), top.data(), out.data()),
              ProjectionStatus::kOk);
    // Distance between the emerging ray and the straight continuation of the incoming one.
    const double shift_m = (top - origin).cross(direction).norm();
    const double theta_glass = std::asin(std::sin(theta) / plate.refractive_index);
    const double expected_m =
        plate.thickness_m * std::sin(theta - theta_glass) / std::cos(theta_glass);
    EXPECT_NEAR(shift_m, expected_m, 1e-12);
    // REFRACTION.md: about 0.7 mm at 10 degrees and 3.4 mm at 40 degrees (for n = 1.5).
    EXPECT_NEAR(shift_m * 1e3, documented_mm, 0.05) << angle_deg << " degrees";
  }
}

TEST(RefractiveCamera, SoleAppearsAbout4MmCloserAtNormalIncidence) {
  // A camera straight under the plate's centre; a point 5 cm above the glass, just off the axis.
  const RefractiveCamera camera(
      LabPinhole(),
      LookAt(Eigen::Vector3d(0.0, 0.0, -0.35), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY()),
      GlassPlate{});
  const Eigen::Vector3d point(1e-4, 0.0, 0.05);
  const ProjectionResult result = camera.Project(point);
  ASSERT_TRUE(result.ok());
  const RefractedRay ray = camera.TracePixel(result.pixel);
  ASSERT_EQ(ray.status, ProjectionStatus::kOk);
  // Where the straight air ray reaches the point's lateral offset: its apparent height.
  const double apparent_z =
      ray.center.z() + point.x() / ray.direction_air.x() * ray.direction_air.z();
  const double expected_shift_m = 0.012 * (1.0 - 1.0 / 1.52);  // paraxial: tau (1 - 1/n)
  EXPECT_NEAR(point.z() - apparent_z, expected_shift_m, 1e-6);
  EXPECT_NEAR((point.z() - apparent_z) * 1e3, 4.0, 0.2);  // REFRACTION.md: "about 4 mm"
}

TEST(RefractiveCamera, PointOnTheNormalThroughTheCameraProjectsToThePrincipalPoint) {
  const RefractiveCamera camera(
      LabPinhole(),
      LookAt(Eigen::Vector3d(0.0, 0.0, -0.35), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY()),
      GlassPlate{});
  const RefractiveJacobians jacobians = camera.ProjectWithJacobians(Eigen::Vector3d(0, 0, 0.05));
  ASSERT_EQ(jacobians.status, ProjectionStatus::kOk);
  EXPECT_LT((jacobians.pixel - Eigen::Vector2d(642.0, 509.0)).norm(), 1e-9);
  EXPECT_TRUE(jacobians.d_pixel_d_point.allFinite());
  EXPECT_TRUE(jacobians.d_pixel_d_plate.allFinite());
}

TEST(RefractiveCamera, PointsThatCannotBeSeenFailWithAReason) {
  const RefractiveCamera camera = LabRefractiveCamera();
  // On the camera's side of the top surface: inside the glass and under it.
  EXPECT_EQ(camera.Project(Eigen::Vector3d(0.0, 0.0, -0.005)).status,
            ProjectionStatus::kPointBelowGlassTop);
  EXPECT_EQ(camera.Project(Eigen::Vector3d(0.0, 0.0, -0.1)).status,
            ProjectionStatus::kPointBelowGlassTop);
  // On the top surface (a sole in contact) it is visible.
  EXPECT_TRUE(camera.Project(Eigen::Vector3d(0.02, 0.01, 0.0)).ok());

  // A camera under the glass looking sideways along +x cannot see a point at -x.
  const RefractiveCamera sideways(
      LabPinhole(),
      LookAt(Eigen::Vector3d(0.0, 0.0, -0.35), Eigen::Vector3d(1.0, 0.0, -0.35),
             Eigen::Vector3d::UnitZ()),
      GlassPlate{});
  EXPECT_EQ(sideways.Project(Eigen::Vector3d(-0.5, 0.0, 0.05)).status,
            ProjectionStatus::kBehindCamera);
  // Its pixels looking downwards never reach the plate.
  EXPECT_EQ(sideways.TracePixel(Eigen::Vector2d(640.0, 1000.0)).status,
            ProjectionStatus::kBehindCamera);
  EXPECT_FALSE(sideways.Unproject(Eigen::Vector2d(640.0, 1000.0)).has_value());

  // A camera above the plate is rejected by the class and reported by the function.
  const Rigid3d above =
      LookAt(Eigen::Vector3d(0.0, 0.0, 0.4), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  EXPECT_THROW(RefractiveCamera(LabPinhole(), above, GlassPlate{}), InvalidArgument);
  // ... and so is one inside the glass.
  EXPECT_THROW(RefractiveCamera(LabPinhole(),
                                LookAt(Eigen::Vector3d(0.0, 0.0, -0.006), Eigen::Vector3d::Zero(),
                                       Eigen::Vector3d::UnitY()),
                                GlassPlate{}),
               InvalidArgument);
  const auto intrinsics = LabPinhole().intrinsics().ToArray();
  const auto plate = GlassPlate{}.ToArray();
  const Eigen::Vector3d point(0.0, 0.0, 0.05);
  Eigen::Vector2d pixel;
  EXPECT_EQ(
      RefractiveProject(intrinsics.data(), above.rotation.coeffs().data(), above.translation.data(),
                        plate.data(), 1.52, point.data(), pixel.data()),
      ProjectionStatus::kCameraNotBelowGlass);
}

TEST(RefractiveCamera, UnnormalisedPlateNormalGivesTheSamePixel) {
  const RefractiveCamera camera = LabRefractiveCamera(TiltedPlate());
  const Eigen::Vector3d point(0.04, 0.02, 0.03);
  auto plate = camera.plate().ToArray();
  for (int i = 0; i < 3; ++i) plate[i] *= 1.7;
  Eigen::Vector2d pixel;
  ASSERT_EQ(
      RefractiveProject(camera.pinhole().params(), camera.cam_from_world().rotation.coeffs().data(),
                        camera.cam_from_world().translation.data(), plate.data(), 1.52,
                        point.data(), pixel.data()),
      ProjectionStatus::kOk);
  EXPECT_LT((pixel - camera.Project(point).pixel).norm(), 1e-9);
}

TEST(GlassPlate, CheckNamesTheBadField) {
  GlassPlate plate;
  plate.normal = Eigen::Vector3d(0.0, 0.0, 1.2);
  EXPECT_THROW(plate.Check(), InvalidArgument);
  plate = GlassPlate{};
  plate.thickness_m = -0.01;
  try {
    plate.Check();
    FAIL() << "negative thickness accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("GlassPlate::thickness_m = -0.01: must be > 0"),
              std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace footscan
