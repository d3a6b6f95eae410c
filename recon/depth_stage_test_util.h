// Shared by the depth-stage tests: a lab-rig frameset of the renderer's demo foot (rendered
// once per test binary, only the cameras asked for, one sample per pixel) and the comparison
// of depth samples with the renderer's ground-truth depth.
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "calib/example_rigs.h"
#include "core/image.h"
#include "recon/depth_map.h"
#include "recon/depth_stage.h"
#include "sim/render.h"
#include "sim/render_demo_scene.h"

namespace footscan::depth_test {

// The lab rig restricted to `ids` (in rig order).
inline Rig SubRig(const Rig& rig, const std::vector<camera_id_t>& ids) {
  Rig sub = rig;
  sub.cameras.clear();
  for (const RigCamera& camera : rig.cameras) {
    if (std::find(ids.begin(), ids.end(), camera.id) != ids.end()) sub.cameras.push_back(camera);
  }
  return sub;
}

struct RenderedFrameset {
  Rig rig;
  FramesetRender render;
  CameraImages images, masks;
  const CameraRender& Camera(camera_id_t id) const {
    for (const CameraRender& camera : render.cameras) {
      if (camera.camera_id == id) return camera;
    }
    throw NotFound("camera not rendered");
  }
};

inline RenderedFrameset RenderLab(const std::vector<camera_id_t>& ids) {
  RenderedFrameset frameset;
  const Rig lab = MakeExampleLabRig();
  frameset.rig = SubRig(lab, ids);
  RenderOptions options;
  options.samples_per_axis = 1;
  frameset.render = RenderCameras(MakeRenderDemoScene(lab), lab, ids, options);
  for (const CameraRender& camera : frameset.render.cameras) {
    frameset.images[camera.camera_id] = camera.image.view();
    frameset.masks[camera.camera_id] = camera.mask.view();
  }
  return frameset;
}

// Ground-truth depth along the sample's ray at its (fractional) pixel: bilinear in the
// renderer's pixel-centre depth, nullopt at silhouettes (corners missing or > 2 mm apart).
inline std::optional<double> TrueDepth(const CameraRender& camera, const Eigen::Vector2f& pixel) {
  const int x = static_cast<int>(std::floor(pixel.x())), y = static_cast<int>(std::floor(pixel.y()));
  if (x < 0 || y < 0 || x + 1 >= camera.depth_m.cols || y + 1 >= camera.depth_m.rows) {
    return std::nullopt;
  }
  const float d[4] = {camera.depth_m(y, x), camera.depth_m(y, x + 1), camera.depth_m(y + 1, x),
                      camera.depth_m(y + 1, x + 1)};
  for (float v : d) {
    if (std::isnan(v) || std::abs(v - d[0]) > 0.002f) return std::nullopt;
  }
  const double fx = pixel.x() - x, fy = pixel.y() - y;
  return (1 - fy) * ((1 - fx) * d[0] + fx * d[1]) + fy * ((1 - fx) * d[2] + fx * d[3]);
}

struct DepthErrors {
  std::vector<double> errors_m;  // |t - true depth| along the ray
  size_t compared = 0;
  double Percentile(double p) const {
    std::vector<double> sorted = errors_m;
    std::sort(sorted.begin(), sorted.end());
    if (sorted.empty()) return std::nan("");
    return sorted[std::min(sorted.size() - 1, static_cast<size_t>(p * sorted.size()))];
  }
};

inline DepthErrors CompareWithTruth(const DepthMap& map, const CameraRender& camera) {
  DepthErrors errors;
  for (const DepthSample& sample : map.samples) {
    const std::optional<double> truth = TrueDepth(camera, sample.pixel);
    if (!truth) continue;
    const double t = (sample.point_in_world - sample.ray_origin_in_world).dot(sample.ray_direction);
    errors.errors_m.push_back(std::abs(t - *truth));
  }
  errors.compared = errors.errors_m.size();
  return errors;
}

inline size_t MaskPixels(const CameraRender& camera) {
  return static_cast<size_t>(cv::countNonZero(ToCvMat(camera.mask)));
}

// Foreground pixels of the map's reference camera whose true point (the exact pixel-centre ray
// at the renderer's depth) projects into the pod's other camera's foreground.
inline size_t StereoVisiblePixels(const RenderedFrameset& frameset, const DepthMap& map) {
  const CameraRender& ref = frameset.Camera(map.camera_id);
  camera_id_t other_id = 0;
  for (const RigCamera& camera : frameset.rig.cameras) {
    if (camera.pod == map.pod && camera.id != map.camera_id) other_id = camera.id;
  }
  const CameraRender& other = frameset.Camera(other_id);
  const CameraRayModel model(frameset.rig.Camera(map.camera_id), frameset.rig.plate, true);
  size_t count = 0;
  for (int v = 0; v < ref.depth_m.rows; ++v) {
    for (int u = 0; u < ref.depth_m.cols; ++u) {
      if (std::isnan(ref.depth_m(v, u)) || ref.mask.Row(v)[u] == 0) continue;
      const std::optional<WorldRay> ray = model.Ray(Eigen::Vector2d(u, v));
      if (!ray) continue;
      Eigen::Vector3d point = ray->origin + ref.depth_m(v, u) * ray->direction;
      point.z() = std::max(point.z(), 0.0);
      const ProjectionResult projected = frameset.rig.Project(other_id, point);
      if (!projected.ok()) continue;
      const int x = static_cast<int>(std::lround(projected.pixel.x()));
      const int y = static_cast<int>(std::lround(projected.pixel.y()));
      if (x < 0 || y < 0 || x >= other.mask.width() || y >= other.mask.height()) continue;
      if (other.mask.Row(y)[x] != 0) ++count;
    }
  }
  return count;
}

}  // namespace footscan::depth_test
