#include "recon/stereo_rectification.h"

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "calib/pinhole_camera.h"
#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {

bool ScanVolume::Contains(const Eigen::Vector3d& point, double margin_m) const {
  return (point.array() >= min.array() - margin_m).all() &&
         (point.array() <= max.array() + margin_m).all();
}

void ScanVolume::Check() const {
  OptionChecker check("ScanVolume");
  for (int axis = 0; axis < 3; ++axis) {
    check.That(std::string("max.") + "xyz"[axis], max[axis], max[axis] > min[axis],
               "must be > min");
  }
}

void RectificationOptions::Check() const {
  volume.Check();
  OptionChecker check("RectificationOptions");
  check.InRange("reference_height_m", reference_height_m, 0.0, 0.5);
  check.InRange("disparity_margin", disparity_margin, 0.0, 1.0);
  check.InRange("refractive_map_grid_px", refractive_map_grid_px, 1, 32);
  check.InRange("max_size_factor", max_size_factor, 1.0, 4.0);
}

CameraRayModel::CameraRayModel(const RigCamera& camera, const std::optional<GlassPlate>& plate,
                               bool refraction)
    : pinhole_(camera.Pinhole()), cam_from_world_(camera.cam_from_world) {
  if (camera.role == CameraRole::kBelow && refraction) {
    if (!plate) {
      throw InvalidArgument(fmt::format(
          "camera {} ('{}') is below the glass but the rig has no plate: add the plate to the rig",
          camera.id, camera.name));
    }
    refractive_.emplace(pinhole_, cam_from_world_, *plate);
  }
}

std::optional<WorldRay> CameraRayModel::Ray(const Eigen::Vector2d& pixel) const {
  if (refractive_) return refractive_->Unproject(pixel);
  const std::optional<Eigen::Vector3d> direction_in_cam = pinhole_.UnprojectToCam(pixel);
  if (!direction_in_cam) return std::nullopt;
  WorldRay ray;
  ray.origin = cam_from_world_.InverseTranslation();
  ray.direction = (cam_from_world_.rotation.inverse() * *direction_in_cam).normalized();
  return ray;
}

Eigen::Vector2d PodRectification::VirtualProject(int k, const Eigen::Vector3d& point) const {
  const Eigen::Vector3d p = views[0].rect_from_world * (point - views[k].center_in_world);
  if (!(p.z() > 1e-9)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return Eigen::Vector2d(nan, nan);
  }
  return Eigen::Vector2d(focal_px * p.x() / p.z() + cx + views[k].cx_shift_px,
                         focal_px * p.y() / p.z() + cy);
}

WorldRay PodRectification::VirtualRay(int k, double x, double y) const {
  WorldRay ray;
  ray.origin = views[k].center_in_world;
  ray.direction = (views[0].rect_from_world.transpose() *
                   Eigen::Vector3d((x - cx - views[k].cx_shift_px) / focal_px,
                                   (y - cy) / focal_px, 1.0))
                      .normalized();
  return ray;
}

std::optional<Eigen::Vector2d> LookupMap(const RectifiedView& view, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x));
  const int y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= view.map_x.cols || y0 + 1 >= view.map_x.rows) {
    return std::nullopt;
  }
  const double fx = x - x0, fy = y - y0;
  double out[2] = {0.0, 0.0};
  const cv::Mat1f* maps[2] = {&view.map_x, &view.map_y};
  for (int c = 0; c < 2; ++c) {
    const cv::Mat1f& m = *maps[c];
    const float a = m(y0, x0), b = m(y0, x0 + 1), d = m(y0 + 1, x0), e = m(y0 + 1, x0 + 1);
    if (a < 0.f || b < 0.f || d < 0.f || e < 0.f) return std::nullopt;
    out[c] = (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * d + fx * e);
  }
  return Eigen::Vector2d(out[0], out[1]);
}

namespace {

// Fusiello, Trucco and Verri 2000 ("A compact algorithm for rectification of stereo pairs"):
// x along the baseline, y perpendicular to it and to the mean optical axis, z = x cross y.
Eigen::Matrix3d RectifyingRotation(const RigCamera& ref, const RigCamera& other,
                                   const Eigen::Vector3d& baseline) {
  const Eigen::Vector3d axis_ref = ref.cam_from_world.rotation.inverse() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d axis_other =
      other.cam_from_world.rotation.inverse() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d x = baseline.normalized();
  const Eigen::Vector3d y = (axis_ref + axis_other).normalized().cross(x).normalized();
  const Eigen::Vector3d z = x.cross(y);
  Eigen::Matrix3d rect_from_world;
  rect_from_world.row(0) = x.transpose();
  rect_from_world.row(1) = y.transpose();
  rect_from_world.row(2) = z.transpose();
  return rect_from_world;
}

Eigen::Vector3d VirtualCenter(const RigCamera& camera, const std::optional<GlassPlate>& plate,
                              bool refractive) {
  const Eigen::Vector3d center = camera.center_in_world();
  if (!refractive) return center;
  // Paraxial apparent position through the slab: tau (1 - 1 / n_g) closer to the object.
  return center + plate->normal * plate->thickness_m * (1.0 - 1.0 / plate->refractive_index);
}

// The real pixel seen by rectified pixel (u, v) of view k.
std::optional<Eigen::Vector2d> RealPixel(const PodRectification& rect, int k,
                                         const RigCamera& camera,
                                         const RefractiveCamera* refractive,
                                         const RectificationOptions& options, double u, double v) {
  const Eigen::Vector3d direction =
      rect.views[0].rect_from_world.transpose() *
      Eigen::Vector3d((u - rect.cx - rect.views[k].cx_shift_px) / rect.focal_px,
                      (v - rect.cy) / rect.focal_px, 1.0);
  const Eigen::Vector3d& center = rect.views[k].center_in_world;
  if (refractive == nullptr) {
    const Eigen::Vector3d in_cam = camera.cam_from_world.rotation * direction;
    Eigen::Vector2d pixel;
    const std::array<double, kPinholeNumParams> params = camera.intrinsics.ToArray();
    if (!PinholeProjectFromCam(params.data(), in_cam.data(), pixel.data())) return std::nullopt;
    return pixel;
  }
  const GlassPlate& plate = refractive->plate();
  const double height = plate.normal.dot(direction);
  if (!(height > 1e-9)) return std::nullopt;
  const double s =
      (plate.offset_m + options.reference_height_m - plate.normal.dot(center)) / height;
  const ProjectionResult projected = refractive->Project(center + s * direction);
  if (!projected.ok()) return std::nullopt;
  return projected.pixel;
}

void FillMap(PodRectification& rect, int k, const RigCamera& camera,
             const std::optional<GlassPlate>& plate, const RectificationOptions& options) {
  RectifiedView& view = rect.views[k];
  view.map_x.create(rect.height, rect.width);
  view.map_y.create(rect.height, rect.width);
  const int step = rect.refractive ? options.refractive_map_grid_px : 1;
  const PinholeCamera pinhole = camera.Pinhole();
  std::optional<RefractiveCamera> refractive;
  if (rect.refractive) refractive.emplace(pinhole, camera.cam_from_world, *plate);
  // Exact values on a grid of `step` px (every pixel when step = 1), bilinear in between.
  const int grid_w = (rect.width - 1 + step - 1) / step + 1;
  const int grid_h = (rect.height - 1 + step - 1) / step + 1;
  cv::Mat2f grid(grid_h, grid_w);
  ParallelFor(0, static_cast<size_t>(grid_h), [&](size_t gy) {
    for (int gx = 0; gx < grid_w; ++gx) {
      const std::optional<Eigen::Vector2d> pixel =
          RealPixel(rect, k, camera, refractive ? &*refractive : nullptr, options, gx * step, static_cast<double>(gy) * step);
      const bool ok = pixel && pinhole.InImage(*pixel, -2.0);
      grid(static_cast<int>(gy), gx) =
          ok ? cv::Vec2f(static_cast<float>(pixel->x()), static_cast<float>(pixel->y()))
             : cv::Vec2f(-1.f, -1.f);
    }
  });
  ParallelFor(0, static_cast<size_t>(rect.height), [&](size_t row) {
    const int y = static_cast<int>(row);
    const int gy = std::min(y / step, grid_h - 2 < 0 ? 0 : grid_h - 2);
    const float fy = grid_h > 1 ? static_cast<float>(y - gy * step) / step : 0.f;
    for (int x = 0; x < rect.width; ++x) {
      const int gx = std::min(x / step, grid_w - 2 < 0 ? 0 : grid_w - 2);
      const float fx = grid_w > 1 ? static_cast<float>(x - gx * step) / step : 0.f;
      const int gy1 = std::min(gy + 1, grid_h - 1), gx1 = std::min(gx + 1, grid_w - 1);
      const cv::Vec2f& a = grid(gy, gx);
      const cv::Vec2f& b = grid(gy, gx1);
      const cv::Vec2f& c = grid(gy1, gx);
      const cv::Vec2f& d = grid(gy1, gx1);
      if (a[0] < 0.f || b[0] < 0.f || c[0] < 0.f || d[0] < 0.f) {
        view.map_x(y, x) = view.map_y(y, x) = -1.f;
        continue;
      }
      const cv::Vec2f value = (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * d);
      view.map_x(y, x) = value[0];
      view.map_y(y, x) = value[1];
    }
  });
}

// Bounding box of the reference image's border in rectified coordinates (focal and rotation
// known, principal point zero); sets cx, cy, width and height.
void FitRectifiedImage(PodRectification& rect, const RigCamera& ref, const CameraRayModel& model,
                       const std::optional<GlassPlate>& plate,
                       const RectificationOptions& options) {
  Eigen::AlignedBox2d box;
  const auto add = [&](double px, double py) {
    const std::optional<WorldRay> ray = model.Ray(Eigen::Vector2d(px, py));
    if (!ray) return;
    Eigen::Vector3d point = ray->origin + ray->direction;
    if (rect.refractive) {
      const double height = plate->normal.dot(ray->direction);
      const double s = (plate->offset_m + options.reference_height_m -
                        plate->normal.dot(ray->origin)) / height;
      point = ray->origin + s * ray->direction;
    }
    const Eigen::Vector2d pixel = rect.VirtualProject(0, point);
    if (pixel.allFinite()) box.extend(pixel);
  };
  for (int i = 0; i <= 32; ++i) {
    const double tx = (ref.width - 1) * i / 32.0, ty = (ref.height - 1) * i / 32.0;
    add(tx, 0.0), add(tx, ref.height - 1.0), add(0.0, ty), add(ref.width - 1.0, ty);
  }
  if (box.isEmpty()) {
    throw NumericalError(fmt::format("RectifyPod: camera {} has no invertible border pixel",
                                     ref.id));
  }
  const double limit = options.max_size_factor * std::max(ref.width, ref.height);
  const Eigen::Vector2d size = box.sizes().cwiseMin(Eigen::Vector2d(limit, limit));
  const Eigen::Vector2d start = box.center() - 0.5 * size;
  rect.cx -= start.x();
  rect.cy -= start.y();
  rect.width = static_cast<int>(std::ceil(size.x())) + 1;
  rect.height = static_cast<int>(std::ceil(size.y())) + 1;
}

void SetDisparityRange(PodRectification& rect, const RectificationOptions& options) {
  double low = std::numeric_limits<double>::infinity(), high = -low;
  constexpr int kSteps = 8;
  for (int i = 0; i <= kSteps; ++i) {
    for (int j = 0; j <= kSteps; ++j) {
      for (int l = 0; l <= kSteps; ++l) {
        const Eigen::Vector3d t(i / double(kSteps), j / double(kSteps), l / double(kSteps));
        const Eigen::Vector3d point =
            options.volume.min + t.cwiseProduct(options.volume.max - options.volume.min);
        const Eigen::Vector2d p0 = rect.VirtualProject(0, point);
        const Eigen::Vector2d p1 = rect.VirtualProject(1, point);
        if (!p0.allFinite() || !p1.allFinite()) continue;
        if (p0.x() < 0 || p0.y() < 0 || p0.x() > rect.width - 1 || p0.y() > rect.height - 1) {
          continue;
        }
        low = std::min(low, p0.x() - p1.x());
        high = std::max(high, p0.x() - p1.x());
      }
    }
  }
  if (!(high >= low)) {
    throw InvalidArgument(fmt::format(
        "RectifyPod: pod '{}' does not see the scan volume [{}, {}, {}] .. [{}, {}, {}] m: check "
        "the rig or the volume", rect.pod, options.volume.min.x(), options.volume.min.y(),
        options.volume.min.z(), options.volume.max.x(), options.volume.max.y(),
        options.volume.max.z()));
  }
  const double margin = options.disparity_margin * (high - low) + 2.0;
  rect.min_disparity = std::max(0, static_cast<int>(std::floor(low - margin)));
  rect.max_disparity = static_cast<int>(std::ceil(high + margin)) + 1;
}

}  // namespace

PodRectification RectifyPod(const Rig& rig, camera_id_t ref_id, camera_id_t other_id,
                            const std::string& pod, const RectificationOptions& options) {
  options.Check();
  const RigCamera& ref = rig.Camera(ref_id);
  const RigCamera& other = rig.Camera(other_id);
  if (ref.role != other.role) {
    throw InvalidArgument(fmt::format(
        "pod '{}': cameras {} and {} are on different sides of the glass; a pod's two cameras "
        "must both be above or both below", pod, ref_id, other_id));
  }
  PodRectification rect;
  rect.pod = pod;
  rect.refractive = ref.role == CameraRole::kBelow && options.refraction;
  const CameraRayModel ref_model(ref, rig.plate, options.refraction);
  const RigCamera* cameras[2] = {&ref, &other};
  for (int k = 0; k < 2; ++k) {
    rect.views[k].camera_id = cameras[k]->id;
    rect.views[k].center_in_world = VirtualCenter(*cameras[k], rig.plate, rect.refractive);
  }
  const Eigen::Vector3d baseline = rect.views[1].center_in_world - rect.views[0].center_in_world;
  rect.baseline_m = baseline.norm();
  if (!(rect.baseline_m > 1e-6)) {
    throw InvalidArgument(fmt::format("pod '{}': cameras {} and {} share a centre; a stereo pod "
                                      "needs a baseline", pod, ref_id, other_id));
  }
  const Eigen::Matrix3d rect_from_world = RectifyingRotation(ref, other, baseline);
  for (RectifiedView& view : rect.views) view.rect_from_world = rect_from_world;
  rect.focal_px = 0.25 * (ref.intrinsics.fx + ref.intrinsics.fy + other.intrinsics.fx +
                          other.intrinsics.fy);
  FitRectifiedImage(rect, ref, ref_model, rig.plate, options);
  // Shift the other view by the smallest disparity of the volume (x_other = x_ref - d moves
  // left of the rectified image for wide baselines otherwise), then measure the range again.
  SetDisparityRange(rect, options);
  rect.views[1].cx_shift_px = static_cast<double>(rect.min_disparity);
  SetDisparityRange(rect, options);
  for (int k = 0; k < 2; ++k) FillMap(rect, k, *cameras[k], rig.plate, options);
  return rect;
}

}  // namespace footscan
