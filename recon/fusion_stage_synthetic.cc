#include "recon/fusion_stage_synthetic.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <cmath>
#include <optional>
#include <random>
#include <set>
#include <string>

#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {
namespace {

// The pixel's ray as it reaches the scene: from the camera centre in air, from the glass top for
// a camera below the plate.
std::optional<WorldRay> PixelRay(const RigCamera& camera, const RefractiveCamera* refractive,
                                 const Eigen::Vector2d& pixel) {
  if (refractive) return refractive->Unproject(pixel);
  const auto in_cam = camera.Pinhole().UnprojectToCam(pixel);
  if (!in_cam) return std::nullopt;
  WorldRay ray;
  ray.origin = camera.center_in_world();
  ray.direction = (camera.cam_from_world.rotation.inverse() * *in_cam).normalized();
  return ray;
}

void SampleCamera(const RigCamera& camera, const RefractiveCamera* refractive,
                  const MeshDistanceQuery& truth, const SyntheticDepthOptions& options,
                  DepthMap& map) {
  const int stride = options.pixel_stride;
  const int rows = (camera.height + stride - 1) / stride;
  std::vector<std::vector<DepthSample>> per_row(static_cast<size_t>(rows));
  ParallelFor(0, static_cast<size_t>(rows), [&](size_t r) {
    std::mt19937_64 random(options.seed * 1000003u + camera.id * 7919u + r);
    std::normal_distribution<double> gauss(0.0, 1.0);
    const int y = static_cast<int>(r) * stride;
    for (int x = 0; x < camera.width; x += stride) {
      const Eigen::Vector2d pixel(x, y);
      const auto ray = PixelRay(camera, refractive, pixel);
      if (!ray) continue;
      // Start a little behind the origin so a sole lying on the glass top is still hit.
      const double back = 1e-3;
      const auto hit = truth.Intersect(ray->origin - back * ray->direction, ray->direction);
      if (!hit || hit->distance < back * 0.5) continue;
      Eigen::Vector3d normal = hit->normal;
      if (normal.dot(ray->direction) > 0) normal = -normal;
      if (-normal.dot(ray->direction) < options.min_cos_angle) continue;
      const double t = hit->distance - back + options.depth_noise_m * gauss(random);
      if (options.normal_noise_rad > 0) {
        normal = (normal + options.normal_noise_rad *
                               Eigen::Vector3d(gauss(random), gauss(random), gauss(random)))
                     .normalized();
      }
      DepthSample s;
      s.point_in_world = (ray->origin + std::max(t, 0.0) * ray->direction).cast<float>();
      s.ray_origin_in_world = ray->origin.cast<float>();
      s.ray_direction = ray->direction.cast<float>();
      s.normal_in_world = normal.cast<float>();
      s.pixel = pixel.cast<float>();
      s.confidence = 1.0f;
      per_row[r].push_back(s);
    }
  });
  for (auto& row : per_row) map.samples.insert(map.samples.end(), row.begin(), row.end());
}

}  // namespace

void SyntheticDepthOptions::Check() const {
  OptionChecker check("SyntheticDepthOptions");
  check.InRange("pixel_stride", pixel_stride, 1, 64);
  check.GreaterEqual("depth_noise_m", depth_noise_m, 0.0);
  check.GreaterEqual("normal_noise_rad", normal_noise_rad, 0.0);
  check.That("min_cos_angle", min_cos_angle, min_cos_angle >= 0.0 && min_cos_angle < 1.0,
             "must be in [0, 1)");
}

TriMesh PressedEllipsoid(const Eigen::Vector3d& semi_axes_m, double centre_z_m, int rings,
                         int segments) {
  if (rings < 3 || segments < 3 || (semi_axes_m.array() <= 0).any()) {
    throw InvalidArgument(fmt::format("PressedEllipsoid: needs rings, segments >= 3 and positive "
                                      "semi-axes, got {} x {}",
                                      rings, segments));
  }
  VertexMatrix v((rings - 1) * segments + 2, 3);
  auto at = [&](double theta, double phi) {
    return Eigen::RowVector3d(semi_axes_m.x() * std::sin(theta) * std::cos(phi),
                              semi_axes_m.y() * std::sin(theta) * std::sin(phi),
                              std::max(centre_z_m + semi_axes_m.z() * std::cos(theta), 0.0));
  };
  v.row(0) = at(0.0, 0.0);
  v.row(1) = at(M_PI, 0.0);
  auto ring = [&](int r, int s) { return 2 + (r - 1) * segments + (s % segments); };
  for (int r = 1; r < rings; ++r)
    for (int s = 0; s < segments; ++s) v.row(ring(r, s)) = at(M_PI * r / rings, 2 * M_PI * s / segments);
  FaceMatrix f(2 * segments * (rings - 1), 3);
  int n = 0;
  for (int s = 0; s < segments; ++s) {
    f.row(n++) = Eigen::RowVector3i(0, ring(1, s), ring(1, s + 1));
    f.row(n++) = Eigen::RowVector3i(1, ring(rings - 1, s + 1), ring(rings - 1, s));
  }
  for (int r = 1; r + 1 < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      f.row(n++) = Eigen::RowVector3i(ring(r, s), ring(r + 1, s), ring(r + 1, s + 1));
      f.row(n++) = Eigen::RowVector3i(ring(r, s), ring(r + 1, s + 1), ring(r, s + 1));
    }
  }
  return MeshFromArrays(v, f);
}

std::vector<DepthMap> SyntheticDepthMaps(const Rig& rig, const MeshDistanceQuery& truth,
                                         const SyntheticDepthOptions& options) {
  options.Check();
  std::vector<DepthMap> maps;
  std::set<std::string> pods;
  for (const RigCamera& camera : rig.cameras) {
    if (camera.pod.empty() || !pods.insert(camera.pod).second) continue;
    std::optional<RefractiveCamera> refractive;
    if (camera.role == CameraRole::kBelow) {
      if (!rig.plate) {
        throw InvalidArgument(fmt::format("rig '{}': camera {} is below the glass but the rig has "
                                          "no plate",
                                          rig.name, camera.name));
      }
      refractive.emplace(camera.Pinhole(), camera.cam_from_world, *rig.plate);
    }
    DepthMap map;
    map.camera_id = camera.id;
    map.pod = camera.pod;
    map.width = camera.width;
    map.height = camera.height;
    SampleCamera(camera, refractive ? &*refractive : nullptr, truth, options, map);
    maps.push_back(std::move(map));
  }
  return maps;
}

}  // namespace footscan
