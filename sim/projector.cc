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

namespace {

// Bilinear lookup in a width x height row-major grid of samples at the pixel centres; 0 outside
// the pattern, clamped to the centres of the border pixels inside it (the pattern is constant
// to the sensor edge). The values are read as float, so the float and 16-bit patterns share it.
template <typename T>
float SampleBilinear(const T* values, int width, int height, const Eigen::Vector2d& pixel) {
  const double x = pixel.x(), y = pixel.y();
  if (!(x >= -0.5 && y >= -0.5 && x <= width - 0.5 && y <= height - 0.5)) return 0.0f;
  const double cx = std::clamp(x, 0.0, width - 1.0), cy = std::clamp(y, 0.0, height - 1.0);
  const int x0 = std::min(static_cast<int>(cx), width - 2 < 0 ? 0 : width - 2);
  const int y0 = std::min(static_cast<int>(cy), height - 2 < 0 ? 0 : height - 2);
  const int x1 = std::min(x0 + 1, width - 1), y1 = std::min(y0 + 1, height - 1);
  const float fx = static_cast<float>(cx - x0), fy = static_cast<float>(cy - y0);
  const T* row0 = values + static_cast<size_t>(y0) * width;
  const T* row1 = values + static_cast<size_t>(y1) * width;
  const float a = row0[x0], b = row0[x1], c = row1[x0], d = row1[x1];
  const float top = a + fx * (b - a);
  const float bottom = c + fx * (d - c);
  return top + fy * (bottom - top);
}

}  // namespace

float ProjectorPattern::Sample(const Eigen::Vector2d& pixel) const {
  return SampleBilinear(values.data(), width, height, pixel);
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

Pattern16::Pattern16(const ProjectorPattern& pattern)
    : width(pattern.width), height(pattern.height), values(pattern.values.size()) {
  for (size_t i = 0; i < values.size(); ++i) {
    const float v = std::clamp(pattern.values[i], 0.0f, 1.0f);
    values[i] = static_cast<uint16_t>(std::lround(v * 65535.0f));
  }
}

float Pattern16::Sample(const Eigen::Vector2d& pixel) const {
  return SampleBilinear(values.data(), width, height, pixel) * kScale;
}

namespace {

// The refractive Newton solve stops once a step moves the ray's aim at the point by less than
// this (|dk| R (a + b), metres). Newton is quadratic here (|h''/2h'| < 0.01 m at lab geometry,
// calib/refractive_camera.h), so the error left after that step is below 1e-12 m.
constexpr double kNewtonAimTolerance_m = 1e-6;

double Dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

}  // namespace

ProjectorLighting::ProjectorLighting(const Projector& projector, const GlassPlate* plate,
                                     double glass_transmittance)
    : projector_(projector),
      plate_(plate),
      transmittance_(glass_transmittance),
      intrinsics_(projector.intrinsics.ToArray()),
      rotation_(projector.projector_from_world.rotation.normalized().toRotationMatrix()),
      translation_(projector.projector_from_world.translation),
      center_(-(rotation_.transpose() * translation_)),
      reference_distance2_(projector.reference_distance_m * projector.reference_distance_m),
      pattern16_(projector.pattern) {
  if (projector.role == CameraRole::kBelow && plate == nullptr) {
    throw InvalidArgument(fmt::format(
        "Projector[{}] is below the glass but the rig has no plate; add the plate to the rig",
        projector.name));
  }
  inverse_focal_[0] = 1.0 / intrinsics_[0];
  inverse_focal_[1] = 1.0 / intrinsics_[1];
  undistorted_ = true;
  for (int i = 4; i < kPinholeNumParams; ++i) undistorted_ = undistorted_ && intrinsics_[i] == 0.0;
  if (plate != nullptr) {
    refract_normal_ = plate->normal.normalized();
    refract_a_ = plate->offset_m - plate->thickness_m - refract_normal_.dot(center_);
  }
}

bool ProjectorLighting::ProjectFromCam(const double* point_in_cam, double* pixel) const {
  if (!undistorted_) return PinholeProjectFromCam(intrinsics_.data(), point_in_cam, pixel);
  // With k1 = k2 = k3 = p1 = p2 = 0 the polynomial is exactly x_d = x, y_d = y.
  if (!(point_in_cam[2] > 0.0)) return false;
  const double inverse_z = 1.0 / point_in_cam[2];
  pixel[0] = intrinsics_[0] * (point_in_cam[0] * inverse_z) + intrinsics_[2];
  pixel[1] = intrinsics_[1] * (point_in_cam[1] * inverse_z) + intrinsics_[3];
  return true;
}

bool ProjectorLighting::LocateAbove(const Eigen::Vector3d& point, Located* out) const {
  // PinholeProject: point_in_cam = R point + t.
  const Eigen::Vector3d point_in_cam = rotation_ * point + translation_;
  out->point = point;
  return ProjectFromCam(point_in_cam.data(), out->pixel.data());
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
  const double* normal = refract_normal_.data();
  const double* center = center_.data();
  const double offset = plate.offset_m, thickness = plate.thickness_m;
  const double b = Dot3(normal, point) - offset;
  if (b < -1e-9) return false;  // kPointBelowGlassTop
  const double relative[3] = {point[0] - center[0], point[1] - center[1], point[2] - center[2]};
  const double along = Dot3(normal, relative);
  double perpendicular[3];
  for (int i = 0; i < 3; ++i) perpendicular[i] = relative[i] - along * normal[i];
  const double radius2 = Dot3(perpendicular, perpendicular);
  const double refractive_index = plate.refractive_index;
  const double n2 = refractive_index * refractive_index;
  const double air = refract_a_ + b;
  const double m = (n2 - 1.0) * radius2;
  // A step of dk moves the aim at the point by dk R air: the tolerance as a step in k.
  const double step_tolerance = kNewtonAimTolerance_m / (std::sqrt(radius2) * air);
  double k = 1.0 / (air + thickness / refractive_index);
  constexpr int kMaxIterations = 20;
  bool converged = false;
  for (int iteration = 0; iteration < kMaxIterations && !converged; ++iteration) {
    const double s = n2 + m * k * k;
    const double inverse_root_s = 1.0 / std::sqrt(s);
    const double h = air * k + thickness * k * inverse_root_s - 1.0;
    const double dh = air + thickness * n2 * (inverse_root_s * inverse_root_s * inverse_root_s);
    const double step = h / dh;
    converged = std::abs(step) <= step_tolerance || std::abs(step) <= 1e-10 * k;
    k -= step;
  }
  if (!converged) return false;  // kNoConvergence
  const Eigen::Vector3d direction(normal[0] + k * perpendicular[0],
                                  normal[1] + k * perpendicular[1],
                                  normal[2] + k * perpendicular[2]);
  out->direction = direction * (1.0 / direction.norm());
  const Eigen::Vector3d direction_in_cam = rotation_ * direction;
  return ProjectFromCam(direction_in_cam.data(), out->pixel.data());  // else kBehindCamera
}

bool ProjectorLighting::Locate(const Eigen::Vector3d& point, const Eigen::Vector3d* normal,
                               Located* out) const {
  if (projector_.role == CameraRole::kBelow) {
    // Refraction in a 12 mm plate turns the path by far less than the 3 degrees of slack:
    // normal . unit(centre - point) < -0.05, without the division.
    if (normal != nullptr) {
      const Eigen::Vector3d to_center = center_ - point;
      const double cosine_times_distance = normal->dot(to_center);
      if (cosine_times_distance < 0.0 &&
          cosine_times_distance * cosine_times_distance > 0.0025 * to_center.squaredNorm()) {
        return false;
      }
    }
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
  const double distance2 = to_center.squaredNorm();
  const double distance = std::sqrt(distance2);
  const double inverse_distance = 1.0 / distance;
  ProjectorLight light;
  // Inverse-square falloff relative to the reference distance (distances >= 1 um).
  const double falloff =
      distance >= 1e-6 ? reference_distance2_ * (inverse_distance * inverse_distance)
                       : reference_distance2_ * 1e12;
  light.irradiance = projector_.irradiance * value * falloff;
  light.to_light = to_center * inverse_distance;
  light.free_path_m = distance;
  return light;
}

std::optional<ProjectorLight> ProjectorLighting::FinishBelow(const Located& located,
                                                             float value) const {
  // The light reaches the point along the solved ray's air direction (a parallel slab leaves
  // it unchanged); it left the glass top max(height, 0) / cos(angle) before the point.
  const Eigen::Vector3d& direction = located.direction;
  const double cosine = plate_->normal.dot(direction);
  if (!(cosine > 0.0)) return std::nullopt;
  const double distance2 = (located.point - center_).squaredNorm();
  const double falloff = distance2 >= 1e-12 ? reference_distance2_ / distance2
                                            : reference_distance2_ * 1e12;
  ProjectorLight light;
  light.irradiance = projector_.irradiance * value * transmittance_ * falloff;
  light.to_light = -direction;
  light.free_path_m = std::max(located.height, 0.0) / cosine;
  return light;
}

std::optional<ProjectorLight> ProjectorLighting::LightAt(const Eigen::Vector3d& point,
                                                         const Eigen::Vector3d* normal) const {
  Located located;
  if (!Locate(point, normal, &located)) return std::nullopt;
  return Finish(located, pattern16_.Sample(located.pixel));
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
    values[lane] = found[lane] ? pattern16_.Sample(located[lane].pixel) : 0.0f;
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
