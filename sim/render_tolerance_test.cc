// The renderer's fast paths against the exact path, with tolerances. The projector light uses
// a rotation matrix for the quaternion, reciprocals for repeated divisions, a 16-bit copy of
// the pattern, a refractive Newton solve that stops on a tolerance in metres and the solved ray
// itself for the light below the glass; camera rays are normalised by a reciprocal, and the
// glass pass writes Snell's law out once for the parallel slab. The exact
// path (render_reference_test_util.h) is the calibration models called per point with the
// float pattern, and Eigen's normalized(). Tolerances: light within the 16-bit pattern's
// half step (7.7e-6 of a pattern value, relative to the value) and 1e-10 in direction; on
// every camera of a scaled-down lab rig, the noise-free signal within 1e-4 relative on
// >= 99.9 % of the pixels, the 8-bit images identical on >= 99.9 % and within 1 DN elsewhere,
// depth within 1e-6 m and the masks identical.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "calib/example_rigs.h"
#include "sim/embree_scene.h"
#include "sim/projector.h"
#include "sim/render.h"
#include "sim/render_demo_scene.h"
#include "sim/render_reference_test_util.h"
#include "sim/render_trace.h"
#include "sim/sensor.h"

namespace footscan {
namespace {

using render_reference::ReferenceLightAt;
using render_reference::ReferencePath;
using render_reference::ReferenceSignal;
using render_reference::ScaledLabRig;

// Half a step of the 16-bit pattern (1 / 65535), plus the float rounding of the conversion.
constexpr double kPatternTolerance = 0.5 / 65535.0 + 1e-8;

TEST(RenderToleranceTest, ProjectorLightMatchesTheCalibrationModels) {
  const Rig rig = MakeExampleLabRig();
  Scene scene = MakeRenderDemoScene(rig);
  // Distorted variants too: the general projection path.
  const size_t undistorted = scene.projectors.size();
  for (size_t i = 0; i < undistorted; ++i) {
    Projector distorted = scene.projectors[i];
    distorted.intrinsics.k1 = -0.05;
    distorted.intrinsics.k2 = 0.02;
    distorted.intrinsics.p1 = 3e-4;
    scene.projectors.push_back(distorted);
  }
  const GlassPlate& plate = *rig.plate;
  std::mt19937_64 random(5);
  std::uniform_real_distribution<double> x(-0.2, 0.2), y(-0.14, 0.14), z(-0.003, 0.12);
  std::normal_distribution<double> normal(0.0, 1.0);
  constexpr int kPoints = 4000;
  std::vector<Eigen::Vector3d> points(kPoints), normals(kPoints);
  for (int i = 0; i < kPoints; ++i) {
    // A quarter on the glass top (contact), some a hair below it.
    const double height = i % 4 == 0 ? (i % 8 == 0 ? 0.0 : -3e-6) : z(random);
    points[i] = Eigen::Vector3d(x(random), y(random), height);
    normals[i] = Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
  }
  int lit_above = 0, lit_below = 0;
  double max_value_error = 0.0, max_direction_error = 0.0, max_path_error = 0.0;
  for (const Projector& projector : scene.projectors) {
    const ProjectorLighting lighting(projector, &plate, 0.92);
    for (int start = 0; start < kPoints; start += ProjectorLighting::kMaxBatch) {
      const int count = std::min(ProjectorLighting::kMaxBatch, kPoints - start);
      bool active[ProjectorLighting::kMaxBatch], lit[ProjectorLighting::kMaxBatch];
      ProjectorLight batch[ProjectorLighting::kMaxBatch];
      for (int lane = 0; lane < count; ++lane) active[lane] = lane != 3;
      lighting.LightBatch(&points[start], &normals[start], active, count, batch, lit);
      for (int lane = 0; lane < count; ++lane) {
        const int i = start + lane;
        float value = 0.0f;
        const auto reference =
            ReferenceLightAt(projector, &plate, 0.92, points[i], normals[i], &value);
        const auto light = lighting.LightAt(points[i], &normals[i]);
        ASSERT_EQ(light.has_value(), reference.has_value()) << projector.name << " point " << i;
        ASSERT_EQ(lit[lane], active[lane] && reference.has_value()) << i;
        if (!reference) continue;
        (projector.role == CameraRole::kAbove ? lit_above : lit_below) += 1;
        // The irradiance is proportional to the pattern value: its relative error is the
        // pattern's absolute error over the value.
        const double value_error =
            std::abs(light->irradiance - reference->irradiance) / reference->irradiance * value;
        max_value_error = std::max(max_value_error, value_error);
        max_direction_error =
            std::max(max_direction_error, (light->to_light - reference->to_light).norm());
        max_path_error =
            std::max(max_path_error, std::abs(light->free_path_m - reference->free_path_m));
        if (lit[lane]) {  // the batch gives LightAt's values
          EXPECT_EQ(batch[lane].irradiance, light->irradiance) << i;
          EXPECT_EQ(batch[lane].free_path_m, light->free_path_m) << i;
          EXPECT_EQ(batch[lane].to_light, light->to_light) << i;
        }
      }
    }
  }
  RecordProperty("max_pattern_value_error", fmt::format("{:.3g}", max_value_error));
  RecordProperty("max_direction_error", fmt::format("{:.3g}", max_direction_error));
  RecordProperty("max_free_path_error_m", fmt::format("{:.3g}", max_path_error));
  EXPECT_LE(max_value_error, kPatternTolerance);
  EXPECT_LE(max_direction_error, 1e-10);
  EXPECT_LE(max_path_error, 1e-10);
  // Both kinds of projector lit a good share of the points (the comparison is not vacuous).
  EXPECT_GT(lit_above, kPoints / 4);
  EXPECT_GT(lit_below, kPoints / 8);
}

TEST(RenderToleranceTest, PatternOf16BitsIsWithinHalfAStepOfTheFloatPattern) {
  SpecklePatternOptions options;
  options.width = 320;
  options.height = 256;
  const ProjectorPattern pattern = MakeSpecklePattern(options);
  const Pattern16 pattern16(pattern);
  std::mt19937_64 random(3);
  std::uniform_real_distribution<double> u(-0.7, options.width - 0.3), v(-0.7, options.height - 0.3);
  double max_error = 0.0;
  int inside = 0;
  for (int i = 0; i < 200000; ++i) {
    const Eigen::Vector2d pixel(u(random), v(random));
    const float exact = pattern.Sample(pixel), fast = pattern16.Sample(pixel);
    inside += exact > 0.0f;
    ASSERT_EQ(exact > 0.0f, fast > 0.0f) << pixel.transpose();  // the same support
    max_error = std::max(max_error, static_cast<double>(std::abs(exact - fast)));
  }
  RecordProperty("max_error", fmt::format("{:.3g}", max_error));
  EXPECT_LE(max_error, kPatternTolerance);
  EXPECT_GT(inside, 190000);
}

// SceneTracer::PassGlass writes Snell's law out once for the parallel slab; calib's
// RefractThroughPlate refracts at both surfaces. Rays from the lab's cameras below (up through
// the plate) and from above (down through it, the slab seen from the other side).
TEST(RenderToleranceTest, GlassPassMatchesRefractThroughPlate) {
  const Rig rig = MakeExampleLabRig();
  const Scene scene = MakeRenderDemoScene(rig);
  const GlassPlate& plate = *rig.plate;
  const EmbreeScene embree(scene, &plate);
  const SceneTracer tracer(scene, embree, &plate);
  const auto up = plate.ToArray();
  const Eigen::Vector3d n = plate.normal.normalized();
  const std::array<double, kPlateNumParams> down = {-n.x(), -n.y(), -n.z(),
                                                     plate.thickness_m - plate.offset_m,
                                                     plate.thickness_m};
  std::mt19937_64 random(17);
  std::uniform_real_distribution<double> across(-0.15, 0.12);
  int passes = 0;
  double max_point_error = 0.0, max_direction_error = 0.0;
  for (const RigCamera& camera : rig.cameras) {
    const Eigen::Vector3d origin = camera.center_in_world();
    const bool below = camera.role == CameraRole::kBelow;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d target(across(random), across(random), below ? 0.0 : -0.012);
      const Eigen::Vector3d direction = (target - origin).normalized();
      Eigen::Vector3d exit, out, exit_reference, out_reference;
      const bool ok = tracer.PassGlass(origin, direction, &exit, &out);
      const ProjectionStatus status =
          RefractThroughPlate((below ? up : down).data(), plate.refractive_index, origin.data(),
                              direction.data(), exit_reference.data(), out_reference.data());
      const bool inside = std::abs(exit_reference.x()) <= 0.5 * plate.size_x_m &&
                          std::abs(exit_reference.y()) <= 0.5 * plate.size_y_m;
      ASSERT_EQ(ok, status == ProjectionStatus::kOk && inside) << camera.name << " ray " << i;
      if (!ok) continue;
      ++passes;
      max_point_error = std::max(max_point_error, (exit - exit_reference).norm());
      max_direction_error = std::max(max_direction_error, (out - out_reference).norm());
    }
  }
  RecordProperty("max_exit_error_m", fmt::format("{:.3g}", max_point_error));
  RecordProperty("max_direction_error", fmt::format("{:.3g}", max_direction_error));
  EXPECT_GT(passes, 12 * 2000 / 2);
  EXPECT_LE(max_point_error, 1e-12);
  EXPECT_LE(max_direction_error, 1e-12);
}

TEST(RenderToleranceTest, FastPathsKeepTheImagesOfTheExactPath) {
  const Rig full = MakeExampleLabRig();
  const Scene scene = MakeRenderDemoScene(full);
  const Rig rig = ScaledLabRig(10);  // 128 x 102 per camera
  RenderOptions options;
  options.keep_signal = true;
  options.seed = 7;
  options.frame_index = 3;
  const FramesetRender frameset = RenderFrameset(scene, rig, options);
  const EmbreeScene embree(scene, &*rig.plate);
  const SceneTracer tracer(scene, embree, &*rig.plate);
  ASSERT_EQ(frameset.cameras.size(), rig.cameras.size());
  size_t pixels = 0, signal_within = 0, image_equal = 0, mask_equal = 0, depth_nan_equal = 0;
  size_t lit = 0;
  int max_image_difference = 0;
  double max_relative = 0.0, max_depth_error = 0.0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    cv::Mat1f depth;
    cv::Mat1b mask;
    const cv::Mat1f reference = ReferenceSignal(tracer, embree, &*rig.plate, rig.cameras[c],
                                                options, ReferencePath::kExact, &depth, &mask);
    const CameraRender& render = frameset.cameras[c];
    const uint64_t seed = 1000 + c;
    const Image image = ApplySensor(render.signal_dn, options.sensor, seed);
    const Image reference_image = ApplySensor(reference, options.sensor, seed);
    for (int y = 0; y < reference.rows; ++y) {
      for (int x = 0; x < reference.cols; ++x) {
        ++pixels;
        const double exact = reference(y, x), fast = render.signal_dn(y, x);
        const double relative = std::abs(fast - exact) / std::max(std::abs(exact), 1e-3);
        max_relative = std::max(max_relative, relative);
        signal_within += relative <= 1e-4;
        lit += exact > 40.0;
        const int difference = std::abs(image.Row(y)[x] - reference_image.Row(y)[x]);
        image_equal += difference == 0;
        max_image_difference = std::max(max_image_difference, difference);
        mask_equal += render.mask.Row(y)[x] == mask(y, x);
        const float d = render.depth_m(y, x), d_exact = depth(y, x);
        depth_nan_equal += std::isnan(d) == std::isnan(d_exact);
        if (!std::isnan(d) && !std::isnan(d_exact)) {
          max_depth_error = std::max(max_depth_error, static_cast<double>(std::abs(d - d_exact)));
        }
      }
    }
  }
  RecordProperty("pixels", static_cast<int>(pixels));
  RecordProperty("signal_within_1e-4", static_cast<int>(signal_within));
  RecordProperty("max_signal_relative_difference", fmt::format("{:.3g}", max_relative));
  RecordProperty("identical_8bit_pixels", static_cast<int>(image_equal));
  RecordProperty("max_depth_difference_m", fmt::format("{:.3g}", max_depth_error));
  EXPECT_GE(signal_within, pixels - pixels / 1000) << "max relative " << max_relative;
  EXPECT_GE(image_equal, pixels - pixels / 1000);
  EXPECT_LE(max_image_difference, 1);
  EXPECT_EQ(mask_equal, pixels);
  EXPECT_EQ(depth_nan_equal, pixels);
  EXPECT_LE(max_depth_error, 1e-6);
  // The frames show the lit foot (not only the dark room).
  EXPECT_GT(lit, pixels / 20);
}

}  // namespace
}  // namespace footscan
