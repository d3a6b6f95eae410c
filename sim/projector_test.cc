#include "sim/projector.h"

#include <gtest/gtest.h>

#include <cmath>

#include "calib/example_rigs.h"
#include "core/error.h"

namespace footscan {
namespace {

TEST(ProjectorTest, SpecklePatternHasTheRequestedDotDensityAndIsSeeded) {
  SpecklePatternOptions options;
  options.width = 400;
  options.height = 300;
  options.dots_per_pixel = 0.02;
  options.dot_sigma_px = 0.8;
  options.fill = 0.05;
  const ProjectorPattern a = MakeSpecklePattern(options);
  const ProjectorPattern b = MakeSpecklePattern(options);
  options.seed = 2;
  const ProjectorPattern c = MakeSpecklePattern(options);
  ASSERT_EQ(a.values.size(), 400u * 300u);
  EXPECT_EQ(a.values, b.values);
  EXPECT_NE(a.values, c.values);
  // The light of one dot, 2 pi sigma^2, times the number of dots, above the fill (dots
  // rarely overlap at this density, so the clipping at 1 removes little).
  double excess = 0.0;
  for (float v : a.values) {
    EXPECT_GE(v, 0.05f - 1e-6f);
    EXPECT_LE(v, 1.0f);
    excess += (v - 0.05) / 0.95;
  }
  const double expected = 0.02 * 400 * 300 * 2 * M_PI * 0.8 * 0.8;
  EXPECT_NEAR(excess, expected, 0.06 * expected);
}

TEST(ProjectorTest, PatternSamplingIsBilinearAndZeroOutside) {
  ProjectorPattern pattern;
  pattern.width = 2;
  pattern.height = 2;
  pattern.values = {0.0f, 1.0f, 0.5f, 0.5f};
  EXPECT_FLOAT_EQ(pattern.Sample({0.5, 0.0}), 0.5f);
  EXPECT_FLOAT_EQ(pattern.Sample({0.5, 0.5}), 0.5f);
  EXPECT_FLOAT_EQ(pattern.Sample({1.0, 0.5}), 0.75f);
  EXPECT_FLOAT_EQ(pattern.Sample({-0.4, 0.0}), 0.0f);  // clamped to the border pixel
  EXPECT_FLOAT_EQ(pattern.Sample({-0.6, 0.0}), 0.0f);
  EXPECT_FLOAT_EQ(pattern.Sample({0.0, 2.0}), 0.0f);
}

Projector FlatProjector(CameraRole role, const Eigen::Vector3d& center) {
  SpecklePatternOptions options;
  options.width = 64;
  options.height = 48;
  Projector projector =
      MakeSpeckleProjector("p", role, center, {0, 0, 0}, Eigen::Vector3d::UnitY(), 0.6, options,
                           2.0);
  std::fill(projector.pattern.values.begin(), projector.pattern.values.end(), 0.5f);
  return projector;
}

// The renderer looks the pattern up in 16 bits (sim/projector.h, Pattern16): a value of 0.5 is
// off by at most half a step, 0.5 / 65535, i.e. this much relative.
constexpr double kHalfValueTolerance = (0.5 / 65535.0) / 0.5;

TEST(ProjectorTest, ProjectorAboveLightsWithInverseSquareFalloff) {
  const Projector projector = FlatProjector(CameraRole::kAbove, {0, 0, 0.4});
  const GlassPlate plate;
  const auto at_reference = ProjectorLightAt(projector, &plate, 0.9, {0, 0, 0});
  ASSERT_TRUE(at_reference.has_value());
  EXPECT_NEAR(at_reference->irradiance, 2.0 * 0.5, 2.0 * 0.5 * kHalfValueTolerance);
  EXPECT_NEAR((at_reference->to_light - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(at_reference->free_path_m, 0.4, 1e-12);
  const auto closer = ProjectorLightAt(projector, &plate, 0.9, {0, 0, 0.2});
  ASSERT_TRUE(closer.has_value());
  EXPECT_NEAR(closer->irradiance, 4.0 * 2.0 * 0.5, 4.0 * 2.0 * 0.5 * kHalfValueTolerance);
  // Outside the pattern, behind the projector, below the glass: no light.
  EXPECT_FALSE(ProjectorLightAt(projector, &plate, 0.9, {1.0, 0, 0}).has_value());
  EXPECT_FALSE(ProjectorLightAt(projector, &plate, 0.9, {0, 0, 0.5}).has_value());
  EXPECT_FALSE(ProjectorLightAt(projector, &plate, 0.9, {0, 0, -0.02}).has_value());
}

TEST(ProjectorTest, ProjectorBelowLightsAlongTheRefractedPath) {
  const Projector projector = FlatProjector(CameraRole::kBelow, {0.02, 0.01, -0.3});
  const GlassPlate plate;
  const Eigen::Vector3d point(0.01, -0.01, 0.03);
  const auto light = ProjectorLightAt(projector, &plate, 0.9, point);
  ASSERT_TRUE(light.has_value());
  // The light arrives along the ray that leaves the glass top where the projector's refracted
  // ray does: following to_light back for free_path_m lands on the top surface, and that
  // exit point projects through the plate to the same projector pixel as the point.
  const Eigen::Vector3d exit = point + light->free_path_m * light->to_light;
  EXPECT_NEAR(exit.z(), 0.0, 1e-9);
  const RefractiveCamera model(PinholeCamera(projector.intrinsics, 64, 48),
                               projector.projector_from_world, plate);
  const ProjectionResult from_point = model.Project(point);
  const ProjectionResult from_exit = model.Project(exit);
  ASSERT_TRUE(from_point.ok());
  ASSERT_TRUE(from_exit.ok());
  EXPECT_NEAR((from_point.pixel - from_exit.pixel).norm(), 0.0, 1e-6);
  // Not the straight line to the projector: refraction bends it.
  const Eigen::Vector3d straight = (projector.center_in_world() - point).normalized();
  EXPECT_GT(std::acos(std::min(1.0, straight.dot(light->to_light))), 1e-4);
  const double expected = 2.0 * 0.5 * 0.9 *
                          std::pow(projector.reference_distance_m /
                                       (point - projector.center_in_world()).norm(),
                                   2);
  EXPECT_NEAR(light->irradiance, expected, expected * kHalfValueTolerance);
  EXPECT_THROW(ProjectorLightAt(projector, nullptr, 0.9, point), InvalidArgument);
  EXPECT_FALSE(ProjectorLightAt(projector, &plate, 0.9, {0, 0, -0.005}).has_value());
}

TEST(ProjectorTest, ChecksNameTheField) {
  SpecklePatternOptions options;
  options.dot_sigma_px = 0.0;
  EXPECT_THROW(MakeSpecklePattern(options), InvalidArgument);
  Projector projector = FlatProjector(CameraRole::kAbove, {0, 0, 0.4});
  projector.irradiance = -1.0;
  try {
    projector.Check();
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("Projector[p]::irradiance"), std::string::npos);
  }
}

}  // namespace
}  // namespace footscan
