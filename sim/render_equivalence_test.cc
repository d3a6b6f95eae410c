// The renderer's fast paths change no image. Two references, kept here as the plain forms of
// what the renderer computes:
//   - the projector light of the calibration models themselves (calib's PinholeProject and
//     RefractiveProject per call, as sim/projector.cc computed it before its per-projector
//     constants and batched pattern lookups): bit-identical, over random points and normals;
//   - a single-ray renderer (SceneTracer::Trace and Radiance per sample, the same pixel-centre
//     classification and jittered samples as sim/render.cc): the packet renderer's noise-free
//     signal and ground truth (depth, mask) of the demo scene on every camera of a
//     scaled-down lab rig equal it.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "calib/example_rigs.h"
#include "calib/refractive_camera.h"
#include "sim/embree_scene.h"
#include "sim/projector.h"
#include "sim/render.h"
#include "sim/render_camera_rays.h"
#include "sim/render_demo_scene.h"
#include "sim/render_random.h"
#include "sim/render_trace.h"

namespace footscan {
namespace {

double Falloff(const Projector& projector, double distance_m) {
  const double ratio = projector.reference_distance_m / std::max(distance_m, 1e-6);
  return ratio * ratio;
}

// The projector light by the calibration models, one call per query.
std::optional<ProjectorLight> ReferenceLightAt(const Projector& projector,
                                               const GlassPlate* plate, double transmittance,
                                               const Eigen::Vector3d& point_in,
                                               const Eigen::Vector3d& normal) {
  const auto intrinsics = projector.intrinsics.ToArray();
  const Eigen::Quaterniond& rotation = projector.projector_from_world.rotation;
  const double q[4] = {rotation.x(), rotation.y(), rotation.z(), rotation.w()};
  const double* t = projector.projector_from_world.translation.data();
  const Eigen::Vector3d center = projector.center_in_world();
  Eigen::Vector2d pixel;
  ProjectorLight light;
  if (projector.role == CameraRole::kAbove) {
    if (plate != nullptr && plate->normal.dot(point_in) < plate->offset_m - 1e-9) return {};
    if (normal.dot(center - point_in) <= 0.0) return {};
    if (!PinholeProject(intrinsics.data(), q, t, point_in.data(), pixel.data())) return {};
    const float value = projector.pattern.Sample(pixel);
    if (value <= 0.0f) return {};
    const Eigen::Vector3d to_center = center - point_in;
    const double distance = to_center.norm();
    light.irradiance = projector.irradiance * value * Falloff(projector, distance);
    light.to_light = to_center / distance;
    light.free_path_m = distance;
    return light;
  }
  if (normal.dot((center - point_in).normalized()) < -0.05) return {};
  const double height = plate->normal.dot(point_in) - plate->offset_m;
  const Eigen::Vector3d point = height < 0.0 && height > -1e-5
                                    ? Eigen::Vector3d(point_in - height * plate->normal)
                                    : point_in;
  const auto plate_params = plate->ToArray();
  if (RefractiveProject(intrinsics.data(), q, t, plate_params.data(), plate->refractive_index,
                        point.data(), pixel.data()) != ProjectionStatus::kOk) {
    return {};
  }
  const float value = projector.pattern.Sample(pixel);
  if (value <= 0.0f) return {};
  Eigen::Vector2d normalized((pixel.x() - intrinsics[2]) / intrinsics[0],
                             (pixel.y() - intrinsics[3]) / intrinsics[1]);
  bool distorted = false;
  for (int i = 4; i < kPinholeNumParams; ++i) distorted = distorted || intrinsics[i] != 0.0;
  if (distorted) {
    const auto undistorted = BrownConradyUndistort(intrinsics.data(), normalized);
    if (!undistorted) return {};
    normalized = *undistorted;
  }
  const Eigen::Vector3d direction =
      (rotation.inverse() * Eigen::Vector3d(normalized.x(), normalized.y(), 1.0)).normalized();
  const double cosine = plate->normal.dot(direction);
  if (!(cosine > 0.0)) return {};
  light.irradiance = projector.irradiance * value * transmittance *
                     Falloff(projector, (point - center).norm());
  light.to_light = -direction;
  light.free_path_m = std::max(height, 0.0) / cosine;
  return light;
}

TEST(RenderEquivalenceTest, ProjectorLightIsBitIdenticalToTheCalibrationModels) {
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
        const auto reference = ReferenceLightAt(projector, &plate, 0.92, points[i], normals[i]);
        const auto light = lighting.LightAt(points[i], &normals[i]);
        ASSERT_EQ(light.has_value(), reference.has_value()) << projector.name << " point " << i;
        ASSERT_EQ(lit[lane], active[lane] && reference.has_value()) << i;
        if (!reference) continue;
        (projector.role == CameraRole::kAbove ? lit_above : lit_below) += 1;
        // Bit for bit: the same operations in the same order.
        EXPECT_EQ(light->irradiance, reference->irradiance) << i;
        EXPECT_EQ(light->free_path_m, reference->free_path_m) << i;
        EXPECT_EQ(light->to_light, reference->to_light) << i;
        if (lit[lane]) {
          EXPECT_EQ(batch[lane].irradiance, reference->irradiance) << i;
          EXPECT_EQ(batch[lane].free_path_m, reference->free_path_m) << i;
          EXPECT_EQ(batch[lane].to_light, reference->to_light) << i;
        }
      }
    }
  }
  // Both kinds of projector lit a good share of the points (the comparison is not vacuous).
  EXPECT_GT(lit_above, kPoints / 4);
  EXPECT_GT(lit_below, kPoints / 8);
}

// The lab rig with every camera scaled down by `factor` (the same views, fewer pixels).
Rig ScaledLabRig(int factor) {
  Rig rig = MakeExampleLabRig();
  for (RigCamera& camera : rig.cameras) {
    camera.width /= factor;
    camera.height /= factor;
    camera.intrinsics.fx /= factor;
    camera.intrinsics.fy /= factor;
    camera.intrinsics.cx = (camera.intrinsics.cx + 0.5) / factor - 0.5;
    camera.intrinsics.cy = (camera.intrinsics.cy + 0.5) / factor - 0.5;
  }
  rig.Check();
  return rig;
}

// A camera's noise-free signal by single rays: the pixel-centre classification and the
// stratified, jittered samples of sim/render.cc, each traced and shaded on its own.
// Also the ground truth of the pixel-centre rays: depth (NaN = no hit) and foreground mask.
cv::Mat1f ReferenceSignal(const SceneTracer& tracer, const EmbreeScene& embree,
                          const RigCamera& camera, const RenderOptions& options,
                          cv::Mat1f* depth, cv::Mat1b* mask) {
  const CameraRayTable table(camera.Pinhole(), options.ray_table_spacing_px);
  const Eigen::Matrix3d world_from_cam =
      camera.cam_from_world.rotation.inverse().toRotationMatrix();
  const Eigen::Vector3d center = camera.center_in_world();
  auto direction_at = [&](double u, double v) {
    const Eigen::Vector2d xy = table.Normalized(u, v);
    return Eigen::Vector3d(world_from_cam * Eigen::Vector3d(xy.x(), xy.y(), 1.0)).normalized();
  };
  const int width = camera.width, height = camera.height, n = options.samples_per_axis;
  const uint64_t camera_seed =
      render_random::Hash(options.seed, options.frame_index, camera.id);
  cv::Mat1i centre_class(height, width, 255);
  *depth = cv::Mat1f(height, width, std::numeric_limits<float>::quiet_NaN());
  *mask = cv::Mat1b(height, width, uint8_t{0});
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const PathHit path = tracer.Trace(center, direction_at(x, y), true);
      if (!path.hit.hit() && path.glass_passes < 2) centre_class(y, x) = path.glass_passes;
      if (path.hit.hit()) {
        (*depth)(y, x) = static_cast<float>(path.depth_m);
        (*mask)(y, x) = embree.Identify(path.hit).foreground ? 255 : 0;
      }
    }
  }
  auto only_background = [&](int x, int y) {
    const int c = centre_class(y, x);
    if (c == 255) return false;
    if (x > 0 && centre_class(y, x - 1) != c) return false;
    if (x + 1 < width && centre_class(y, x + 1) != c) return false;
    if (y > 0 && centre_class(y - 1, x) != c) return false;
    return y + 1 >= height || centre_class(y + 1, x) == c;
  };
  const Scene& scene = tracer.scene();
  const double gain = options.sensor.gain_dn / (n * n), inverse_n = 1.0 / n;
  const double background[2] = {scene.background_radiance,
                                scene.background_radiance * scene.glass_transmittance};
  cv::Mat1f signal(height, width, 0.0f);
  size_t shadow_rays = 0;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (only_background(x, y)) {
        signal(y, x) = static_cast<float>(options.sensor.gain_dn * background[centre_class(y, x)]);
        continue;
      }
      for (int s = 0; s < n * n; ++s) {
        const uint64_t key = render_random::Hash(
            camera_seed, static_cast<uint64_t>(y) * width + x, static_cast<uint64_t>(s));
        const double jx = render_random::UnitDouble(render_random::Mix(key));
        const double jy = render_random::UnitDouble(render_random::Mix(key + 1));
        const PathHit path = tracer.Trace(
            center, direction_at(x - 0.5 + (s % n + jx) * inverse_n,
                                 y - 0.5 + (s / n + jy) * inverse_n), true);
        signal(y, x) += static_cast<float>(gain * tracer.Radiance(path, &shadow_rays));
      }
    }
  }
  return signal;
}

TEST(RenderEquivalenceTest, PacketRendererEqualsTheSingleRayReferenceOnEveryLabCamera) {
  const Rig full = MakeExampleLabRig();
  const Scene scene = MakeRenderDemoScene(full);
  const Rig rig = ScaledLabRig(10);  // 128 x 102 per camera
  RenderOptions options;
  options.keep_signal = true;
  options.seed = 11;
  options.frame_index = 2;
  const FramesetRender frameset = RenderFrameset(scene, rig, options);
  const EmbreeScene embree(scene, &*rig.plate);
  const SceneTracer tracer(scene, embree, &*rig.plate);
  ASSERT_EQ(frameset.cameras.size(), rig.cameras.size());
  size_t pixels = 0, equal = 0, lit = 0, truth_equal = 0, foreground = 0;
  double max_difference = 0.0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    cv::Mat1f depth;
    cv::Mat1b mask;
    const cv::Mat1f reference =
        ReferenceSignal(tracer, embree, rig.cameras[c], options, &depth, &mask);
    const CameraRender& render = frameset.cameras[c];
    const cv::Mat1f& signal = render.signal_dn;
    for (int y = 0; y < signal.rows; ++y) {
      for (int x = 0; x < signal.cols; ++x) {
        ++pixels;
        const float d = render.depth_m(y, x);
        truth_equal += (std::isnan(depth(y, x)) ? std::isnan(d) : d == depth(y, x)) &&
                       render.mask.Row(y)[x] == mask(y, x);
        foreground += mask(y, x) != 0;
        equal += signal(y, x) == reference(y, x);
        lit += reference(y, x) > 40.0f;
        max_difference = std::max(
            max_difference, static_cast<double>(std::abs(signal(y, x) - reference(y, x))));
      }
    }
  }
  RecordProperty("pixels", static_cast<int>(pixels));
  RecordProperty("bit_identical_pixels", static_cast<int>(equal));
  RecordProperty("max_difference_dn", std::to_string(max_difference));
  // Embree's packet and single-ray traversals agree on these rays, and the packet renderer
  // sums the same terms in the same order: the signal is bit-identical.
  EXPECT_EQ(equal, pixels) << "max difference " << max_difference << " DN";
  // The ground truth (depth, mask) of the tiled pixel-centre pass equals the reference's.
  EXPECT_EQ(truth_equal, pixels);
  EXPECT_GT(foreground, pixels / 20);
  // The frames show the lit foot (not only the dark room).
  EXPECT_GT(lit, pixels / 20);
}

}  // namespace
}  // namespace footscan
