// Reference renderers for the renderer's tests (render_equivalence_test, render_tolerance_test):
// the plain forms of what sim/render.cc and sim/projector.cc compute.
//   - ReferenceLightAt: a projector's light by the calibration models themselves (calib's
//     PinholeProject and RefractiveProject per call, the float pattern, the pattern pixel's ray
//     unprojected again for a projector below the glass): the exact path the renderer's
//     per-projector constants, 16-bit pattern and shortened Newton solve approximate.
//   - ReferenceSignal: a single-ray renderer (SceneTracer::Trace per sample, the pixel-centre
//     classification and stratified jittered samples of sim/render.cc), shaded either by
//     SceneTracer::Radiance (the renderer's own light: the packet renderer must equal it bit for
//     bit) or by ReferenceLightAt and normalised camera rays (the exact path).
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "calib/example_rigs.h"
#include "calib/refractive_camera.h"
#include "sim/embree_scene.h"
#include "sim/projector.h"
#include "sim/render.h"
#include "sim/render_camera_rays.h"
#include "sim/render_random.h"
#include "sim/render_trace.h"

namespace footscan::render_reference {

inline double Falloff(const Projector& projector, double distance_m) {
  const double ratio = projector.reference_distance_m / std::max(distance_m, 1e-6);
  return ratio * ratio;
}

// The projector light by the calibration models, one call per query; *value_out (if given)
// receives the pattern value.
inline std::optional<ProjectorLight> ReferenceLightAt(const Projector& projector,
                                                      const GlassPlate* plate,
                                                      double transmittance,
                                                      const Eigen::Vector3d& point_in,
                                                      const Eigen::Vector3d& normal,
                                                      float* value_out = nullptr) {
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
    if (value_out != nullptr) *value_out = value;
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
  if (value_out != nullptr) *value_out = value;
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

// SceneTracer::Radiance with ReferenceLightAt and single occlusion rays.
inline double ReferenceRadiance(const Scene& scene, const EmbreeScene& embree,
                                const GlassPlate* plate, const PathHit& path) {
  constexpr double kShadowEpsilon = 1e-5;  // as sim/render_trace.cc
  if (!path.hit.hit()) return scene.background_radiance * path.transmittance;
  const SurfacePoint surface = embree.Surface(path.hit, path.point, path.direction);
  double irradiance = scene.ambient_irradiance;
  for (const Projector& projector : scene.projectors) {
    const auto light = ReferenceLightAt(projector, plate, scene.glass_transmittance, path.point,
                                        surface.normal);
    if (!light) continue;
    const double cosine = surface.normal.dot(light->to_light);
    if (cosine <= 0.0) continue;
    if (light->free_path_m > 2.0 * kShadowEpsilon &&
        embree.Occluded(path.point, light->to_light, kShadowEpsilon,
                        light->free_path_m - kShadowEpsilon)) {
      continue;
    }
    irradiance += cosine * light->irradiance;
  }
  return surface.albedo * irradiance * path.transmittance;
}

// The lab rig with every camera scaled down by `factor` (the same views, fewer pixels).
inline Rig ScaledLabRig(int factor) {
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

// Which light and camera rays the single-ray reference uses.
enum class ReferencePath {
  kRendererLight,  // SceneTracer::Radiance and the renderer's ray normalisation
  kExact,          // ReferenceLightAt (calibration models, float pattern), Eigen's normalized()
};

// A camera's noise-free signal by single rays: the pixel-centre classification and the
// stratified, jittered samples of sim/render.cc, each traced and shaded on its own.
// Also the ground truth of the pixel-centre rays: depth (NaN = no hit) and foreground mask.
inline cv::Mat1f ReferenceSignal(const SceneTracer& tracer, const EmbreeScene& embree,
                                 const GlassPlate* plate, const RigCamera& camera,
                                 const RenderOptions& options, ReferencePath reference,
                                 cv::Mat1f* depth, cv::Mat1b* mask) {
  const CameraRayTable table(camera.Pinhole(), options.ray_table_spacing_px);
  const Eigen::Matrix3d world_from_cam =
      camera.cam_from_world.rotation.inverse().toRotationMatrix();
  const Eigen::Vector3d center = camera.center_in_world();
  auto direction_at = [&](double u, double v) {
    const Eigen::Vector2d xy = table.Normalized(u, v);
    const Eigen::Vector3d d = world_from_cam * Eigen::Vector3d(xy.x(), xy.y(), 1.0);
    return reference == ReferencePath::kExact ? Eigen::Vector3d(d.normalized())
                                              : Eigen::Vector3d(d * (1.0 / d.norm()));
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
        const double radiance = reference == ReferencePath::kExact
                                    ? ReferenceRadiance(scene, embree, plate, path)
                                    : tracer.Radiance(path, &shadow_rays);
        signal(y, x) += static_cast<float>(gain * radiance);
      }
    }
  }
  return signal;
}

}  // namespace footscan::render_reference
