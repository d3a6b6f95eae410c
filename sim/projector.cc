#include "sim/projector.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "calib/example_rigs.h"
#include "core/error.h"
#include "core/options.h"

namespace footscan {

void SpecklePatternOptions::Check() const {
  OptionChecker check("SpecklePatternOptions");
  check.Greater("width", width, 0);
  check.Greater("height", height, 0);
  check.InRange("dots_per_pixel", dots_per_pixel, 1e-6, 1.0);
  check.Greater("dot_sigma_px", dot_sigma_px, 0.0);
  check.InRange("fill", fill, 0.0, 0.999);
}

float ProjectorPattern::Sample(const Eigen::Vector2d& pixel) const {
  const double x = pixel.x(), y = pixel.y();
  if (!(x >= -0.5 && y >= -0.5 && x <= width - 0.5 && y <= height - 0.5)) return 0.0f;
  // Clamp to the centres of the border pixels (the pattern is constant to the sensor edge).
  const double cx = std::clamp(x, 0.0, width - 1.0), cy = std::clamp(y, 0.0, height - 1.0);
  const int x0 = std::min(static_cast<int>(cx), width - 2 < 0 ? 0 : width - 2);
  const int y0 = std::min(static_cast<int>(cy), height - 2 < 0 ? 0 : height - 2);
  const int x1 = std::min(x0 + 1, width - 1), y1 = std::min(y0 + 1, height - 1);
  const float fx = static_cast<float>(cx - x0), fy = static_cast<float>(cy - y0);
  const float* row0 = values.data() + static_cast<size_t>(y0) * width;
  const float* row1 = values.data() + static_cast<size_t>(y1) * width;
  const float top = row0[x0] + fx * (row0[x1] - row0[x0]);
  const float bottom = row1[x0] + fx * (row1[x1] - row1[x0]);
  return top + fy * (bottom - top);
}

ProjectorPattern MakeSpecklePattern(const SpecklePatternOptions& options) {
  options.Check();
  ProjectorPattern pattern;
  pattern.width = options.width;
  pattern.height = options.height;
  std::vector<float> dots(static_cast<size_t>(options.width) * options.height, 0.0f);
  std::mt19937_64 random(options.seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const size_t num_dots =
      static_cast<size_t>(options.dots_per_pixel * options.width * options.height);
  const double sigma = options.dot_sigma_px;
  const int reach = static_cast<int>(std::ceil(3.0 * sigma));
  for (size_t i = 0; i < num_dots; ++i) {
    const double px = uniform(random) * options.width - 0.5;
    const double py = uniform(random) * options.height - 0.5;
    const int ix = static_cast<int>(std::lround(px)), iy = static_cast<int>(std::lround(py));
    for (int y = std::max(0, iy - reach); y <= std::min(options.height - 1, iy + reach); ++y) {
      for (int x = std::max(0, ix - reach); x <= std::min(options.width - 1, ix + reach); ++x) {
        const double r2 = (x - px) * (x - px) + (y - py) * (y - py);
        dots[static_cast<size_t>(y) * options.width + x] +=
            static_cast<float>(std::exp(-0.5 * r2 / (sigma * sigma)));
      }
    }
  }
  pattern.values.resize(dots.size());
  const float fill = static_cast<float>(options.fill);
  for (size_t i = 0; i < dots.size(); ++i) {
    pattern.values[i] = fill + (1.0f - fill) * std::min(dots[i], 1.0f);
  }
  return pattern;
}

void Projector::Check() const {
  OptionChecker check(fmt::format("Projector[{}]", name));
  check.GreaterEqual("irradiance", irradiance, 0.0);
  check.Greater("reference_distance_m", reference_distance_m, 0.0);
  check.Greater("intrinsics.fx", intrinsics.fx, 0.0);
  check.Greater("intrinsics.fy", intrinsics.fy, 0.0);
  check.Greater("pattern.width", pattern.width, 0);
  check.Greater("pattern.height", pattern.height, 0);
  check.That("pattern.values", pattern.values.size(),
             pattern.values.size() == static_cast<size_t>(pattern.width) * pattern.height,
             "must hold width x height values");
}

Projector MakeSpeckleProjector(const std::string& name, CameraRole role,
                               const Eigen::Vector3d& center, const Eigen::Vector3d& target,
                               const Eigen::Vector3d& up_hint, double fov_x_rad,
                               const SpecklePatternOptions& pattern_options, double irradiance) {
  OptionChecker check("MakeSpeckleProjector");
  check.InRange("fov_x_rad", fov_x_rad, 1e-3, 3.0);
  Projector projector;
  projector.name = name;
  projector.role = role;
  projector.pattern = MakeSpecklePattern(pattern_options);
  const double focal = 0.5 * pattern_options.width / std::tan(0.5 * fov_x_rad);
  projector.intrinsics.fx = focal;
  projector.intrinsics.fy = focal;
  projector.intrinsics.cx = 0.5 * (pattern_options.width - 1);
  projector.intrinsics.cy = 0.5 * (pattern_options.height - 1);
  projector.projector_from_world = LookAt(center, target, up_hint);
  projector.irradiance = irradiance;
  projector.reference_distance_m = (target - center).norm();
  projector.Check();
  return projector;
}

namespace {

// Inverse-square falloff relative to the reference distance.
double Falloff(const Projector& projector, double distance_m) {
  const double ratio = projector.reference_distance_m / std::max(distance_m, 1e-6);
  return ratio * ratio;
}

// calib's QuaternionRotate with its scale 2 / |q|^2 computed once: the same operations.
void RotateScaled(const double* q, double scale, const double* point, double* rotated) {
  const double uv[3] = {q[1] * point[2] - q[2] * point[1], q[2] * point[0] - q[0] * point[2],
                        q[0] * point[1] - q[1] * point[0]};
  const double uuv[3] = {q[1] * uv[2] - q[2] * uv[1], q[2] * uv[0] - q[0] * uv[2],
                         q[0] * uv[1] - q[1] * uv[0]};
  for (int i = 0; i < 3; ++i) rotated[i] = point[i] + scale * (q[3] * uv[i] + uuv[i]);
}

double Dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

}  // namespace

ProjectorLighting::ProjectorLighting(const Projector& projector, const GlassPlate* plate,
                                     double glass_transmittance)
    : projector_(projector),
      plate_(plate),
      transmittance_(glass_transmittance),
      intrinsics_(projector.intrinsics.ToArray()),
      world_from_projector_(projector.projector_from_world.rotation.inverse()),
      center_(projector.center_in_world()) {
  if (projector.role == CameraRole::kBelow && plate == nullptr) {
    throw InvalidArgument(fmt::format(
        "Projector[{}] is below the glass but the rig has no plate; add the plate to the rig",
        projector.name));
  }
  const Eigen::Quaterniond& q = projector.projector_from_world.rotation;
  quaternion_[0] = q.x();
  quaternion_[1] = q.y();
  quaternion_[2] = q.z();
  quaternion_[3] = q.w();
  const double* qc = quaternion_;
  quaternion_scale_ = 2.0 / (qc[0] * qc[0] + qc[1] * qc[1] + qc[2] * qc[2] + qc[3] * qc[3]);
  if (plate != nullptr) plate_params_ = plate->ToArray();
  undistorted_ = true;
  for (int i = 4; i < kPinholeNumParams; ++i) undistorted_ = undistorted_ && intrinsics_[i] == 0.0;
  if (plate != nullptr) {
    // RefractiveProject's first lines, which do not depend on the point.
    const double q_inverse[4] = {-qc[0], -qc[1], -qc[2], qc[3]};
    const double* t = projector.projector_from_world.translation.data();
    const double minus_t[3] = {-t[0], -t[1], -t[2]};
    const double scale = 2.0 / (q_inverse[0] * q_inverse[0] + q_inverse[1] * q_inverse[1] +
                                q_inverse[2] * q_inverse[2] + q_inverse[3] * q_inverse[3]);
    RotateScaled(q_inverse, scale, minus_t, refract_center_);
    const double* params = plate_params_.data();
    const double inverse_norm = 1.0 / std::sqrt(Dot3(params, params));
    for (int i = 0; i < 3; ++i) refract_normal_[i] = params[i] * inverse_norm;
    refract_a_ = params[3] - params[4] - Dot3(refract_normal_, refract_center_);
  }
}

bool ProjectorLighting::ProjectFromCam(const double* point_in_cam, double* pixel) const {
  if (!undistorted_) return PinholeProjectFromCam(intrinsics_.data(), point_in_cam, pixel);
  // With k1 = k2 = k3 = p1 = p2 = 0 the polynomial is exactly x_d = x, y_d = y.
  if (!(point_in_cam[2] > 0.0)) return false;
  const double x = point_in_cam[0] / point_in_cam[2];
  const double y = point_in_cam[1] / point_in_cam[2];
  pixel[0] = intrinsics_[0] * x + intrinsics_[2];
  pixel[1] = intrinsics_[1] * y + intrinsics_[3];
  return true;
}

bool ProjectorLighting::LocateAbove(const Eigen::Vector3d& point, Located* out) const {
  // PinholeProject: point_in_cam = R point + t.
  double point_in_cam[3];
  RotateScaled(quaternion_, quaternion_scale_, point.data(), point_in_cam);
  const double* t = projector_.projector_from_world.translation.data();
  for (int i = 0; i < 3; ++i) point_in_cam[i] += t[i];
  out->point = point;
  return ProjectFromCam(point_in_cam, out->pixel.data());
}

bool ProjectorLighting::LocateBelow(const Eigen::Vector3d& point_in, Located* out) const {
  const GlassPlate& plate = *plate_;
  // A point on the glass top (contact) may come out a hair below it from a ray hit.
  const double height = plate.normal.dot(point_in) - plate.offset_m;
  out->height = height;
  out->point = height < 0.0 && height > -1e-5 ? Eigen::Vector3d(point_in - height * plate.normal)
                                              : point_in;
  // RefractiveProject (calib/refractive_camera.h) from its point-dependent part on.
  if (!(refract_a_ > 0.0)) return false;  // kCameraNotBelowGlass
  const double* point = out->point.data();
  const double* normal = refract_normal_;
  const double offset = plate_params_[3], thickness = plate_params_[4];
  const double b = Dot3(normal, point) - offset;
  if (b < -1e-9) return false;  // kPointBelowGlassTop
  const double relative[3] = {point[0] - refract_center_[0], point[1] - refract_center_[1],
                              point[2] - refract_center_[2]};
  const double along = Dot3(normal, relative);
  double perpendicular[3];
  for (int i = 0; i < 3; ++i) perpendicular[i] = relative[i] - along * normal[i];
  const double radius2 = Dot3(perpendicular, perpendicular);
  const double refractive_index = plate.refractive_index;
  const double n2 = refractive_index * refractive_index;
  const double air = refract_a_ + b;
  const double m = (n2 - 1.0) * radius2;
  double k = 1.0 / (air + thickness / refractive_index);
  constexpr int kMaxIterations = 20;
  bool converged = false;
  for (int iteration = 0; iteration < kMaxIterations && !converged; ++iteration) {
    const double s = n2 + m * k * k;
    const double root_s = std::sqrt(s);
    const double h = air * k + thickness * k / root_s - 1.0;
    const double dh = air + thickness * n2 / (s * root_s);
    const double step = h / dh;
    converged = std::abs(step) <= 1e-10 * k;
    k -= step;
  }
  if (!converged) return false;  // kNoConvergence
  const double direction[3] = {normal[0] + k * perpendicular[0], normal[1] + k * perpendicular[1],
                               normal[2] + k * perpendicular[2]};
  double direction_in_cam[3];
  RotateScaled(quaternion_, quaternion_scale_, direction, direction_in_cam);
  return ProjectFromCam(direction_in_cam, out->pixel.data());  // else kBehindCamera
}

bool ProjectorLighting::Locate(const Eigen::Vector3d& point, const Eigen::Vector3d* normal,
                               Located* out) const {
  if (projector_.role == CameraRole::kBelow) {
    // Refraction in a 12 mm plate turns the path by far less than the 3 degrees of slack.
    if (normal != nullptr && normal->dot((center_ - point).normalized()) < -0.05) return false;
    return LocateBelow(point, out);
  }
  if (plate_ != nullptr && plate_->normal.dot(point) < plate_->offset_m - 1e-9) {
    return false;  // below the glass top: the plate is in the way
  }
  if (normal != nullptr && normal->dot(center_ - point) <= 0.0) return false;
  return LocateAbove(point, out);
}

std::optional<ProjectorLight> ProjectorLighting::Finish(const Located& located,
                                                        float value) const {
  if (value <= 0.0f) return std::nullopt;
  if (projector_.role == CameraRole::kBelow) return FinishBelow(located, value);
  const Eigen::Vector3d to_center = center_ - located.point;
  const double distance = to_center.norm();
  ProjectorLight light;
  light.irradiance = projector_.irradiance * value * Falloff(projector_, distance);
  light.to_light = to_center / distance;
  light.free_path_m = distance;
  return light;
}

std::optional<ProjectorLight> ProjectorLighting::FinishBelow(const Located& located,
                                                             float value) const {
  const Eigen::Vector2d& pixel = located.pixel;
  // The pixel's ray in air (the exact inverse of the projection). A parallel slab leaves the
  // ray's direction unchanged, so the light reaches the point along the air direction; it left
  // the glass top max(height, 0) / cos(angle) before the point.
  Eigen::Vector2d normalized((pixel.x() - intrinsics_[2]) / intrinsics_[0],
                             (pixel.y() - intrinsics_[3]) / intrinsics_[1]);
  if (!undistorted_) {
    const auto undistorted = BrownConradyUndistort(intrinsics_.data(), normalized);
    if (!undistorted) return std::nullopt;
    normalized = *undistorted;
  }
  const Eigen::Vector3d direction =
      (world_from_projector_ * Eigen::Vector3d(normalized.x(), normalized.y(), 1.0))
          .normalized();
  const double cosine = plate_->normal.dot(direction);
  if (!(cosine > 0.0)) return std::nullopt;
  ProjectorLight light;
  light.irradiance = projector_.irradiance * value * transmittance_ *
                     Falloff(projector_, (located.point - center_).norm());
  light.to_light = -direction;
  light.free_path_m = std::max(located.height, 0.0) / cosine;
  return light;
}

std::optional<ProjectorLight> ProjectorLighting::LightAt(const Eigen::Vector3d& point,
                                                         const Eigen::Vector3d* normal) const {
  Located located;
  if (!Locate(point, normal, &located)) return std::nullopt;
  return Finish(located, projector_.pattern.Sample(located.pixel));
}

void ProjectorLighting::LightBatch(const Eigen::Vector3d* points, const Eigen::Vector3d* normals,
                                   const bool* active, int count, ProjectorLight* lights,
                                   bool* lit) const {
  Located located[kMaxBatch];
  float values[kMaxBatch];
  bool found[kMaxBatch];
  for (int lane = 0; lane < count; ++lane) {
    found[lane] = active[lane] && Locate(points[lane], &normals[lane], &located[lane]);
  }
  // Independent lookups back to back: the out-of-order core overlaps their cache misses.
  for (int lane = 0; lane < count; ++lane) {
    values[lane] = found[lane] ? projector_.pattern.Sample(located[lane].pixel) : 0.0f;
  }
  for (int lane = 0; lane < count; ++lane) {
    lit[lane] = false;
    if (!found[lane]) continue;
    const auto light = Finish(located[lane], values[lane]);
    if (!light) continue;
    lights[lane] = *light;
    lit[lane] = true;
  }
}

std::optional<ProjectorLight> ProjectorLightAt(const Projector& projector,
                                               const GlassPlate* plate,
                                               double glass_transmittance,
                                               const Eigen::Vector3d& point_in_world) {
  return ProjectorLighting(projector, plate, glass_transmittance).LightAt(point_in_world);
}

}  // namespace footscan
