// A pinhole camera in air behind a flat glass slab (air - glass - air), the model of the
// cameras under the plate (REFRACTION.md). Each ray is refracted by Snell's law at the bottom
// and at the top surface and leaves the slab parallel to its direction in air, shifted sideways.
//
// The plate is described once, in the world frame, and shared by every camera under it:
//   plate[kPlateNumParams] = {n_x, n_y, n_z, offset_m, thickness_m}
//   top surface    {x : n . x = offset_m}
//   bottom surface {x : n . x = offset_m - thickness_m}
// n is the unit normal pointing from the glass towards the foot (+z in the lab); the refractive
// index is a constant (fixed from the glass datasheet; REFRACTION.md explains why calibration
// cannot separate it from the thickness). For Ceres, make the 5-vector one parameter block with
// ceres::ProductManifold<ceres::SphereManifold<3>, ceres::EuclideanManifold<2>>; the functions
// below normalise n themselves, so derivatives are right on and off the sphere.
//
// Forward projection (point -> pixel) is exact: in the plane of refraction (spanned by the
// normal and the point) the ray is fixed by the tangent of its angle in air, tan(theta) = k R,
// where R is the point's distance from the normal through the camera centre. With a the
// distance from the camera centre to the bottom surface, b the point's height above the top,
// tau the thickness and n_g the index, k solves (Agrawal et al., CVPR 2012, single slab, in
// tangent form):
//   h(k) = (a + b) k + tau k / sqrt(n_g^2 + (n_g^2 - 1) R^2 k^2) - 1 = 0,
//   h'(k) = (a + b) + tau n_g^2 / (n_g^2 + (n_g^2 - 1) R^2 k^2)^(3/2).
// h is increasing and concave for k > 0, and the paraxial guess k0 = 1 / (a + b + tau / n_g)
// lies left of the root, so Newton's iterates increase monotonically to it (2 to 4 steps at lab
// geometry). The form in k is smooth at R = 0 (a point on the normal). With ceres::Jet the
// iteration runs until the value has converged and then takes one more step, which carries
// the exact derivative dk = -h_theta / h_k (implicit function theorem).
#pragma once

#include "calib/pinhole_camera.h"
#include "calib/projection.h"
#include "core/rigid3.h"

#include <Eigen/Core>
#include <ceres/jet.h>

#include <array>
#include <cmath>
#include <optional>

namespace footscan {

inline constexpr int kPlateNumParams = 5;

namespace internal {
inline double ScalarPart(double value) { return value; }
template <typename T, int N>
double ScalarPart(const ceres::Jet<T, N>& value) {
  return ScalarPart(value.a);
}

template <typename T>
T Dot3(const T* a, const T* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// Snell's law in vector form (Glassner, "An Introduction to Ray Tracing", 1989): refracts the
// unit direction d at a surface with unit normal m oriented along the travel (d . m > 0),
// eta = n_incident / n_transmitted. False on total internal reflection.
template <typename T>
bool Refract(const T* d, const T* m, double eta, T* out) {
  using std::sqrt;
  const T cos_i = Dot3(d, m);
  const T sin2_t = T(eta * eta) * (T(1) - cos_i * cos_i);
  if (!(sin2_t < T(1))) return false;
  const T cos_t = sqrt(T(1) - sin2_t);
  for (int i = 0; i < 3; ++i) out[i] = T(eta) * d[i] + (cos_t - T(eta) * cos_i) * m[i];
  return true;
}
}  // namespace internal

// Projects a world point seen through the plate into a camera under it. Returns kOk and the
// pixel, or why the point cannot be seen (kCameraNotBelowGlass, kPointBelowGlassTop,
// kBehindCamera, kNoConvergence). A point on the top surface (contact) is visible; so is one
// down to `min_point_height_m` below it (default 1 nm of rounding), projected by the same
// formula continued smoothly (the bundle adjustment lets a board lying on the glass settle
// microns into it, where the noise puts it, instead of stopping at the surface).
template <typename T>
ProjectionStatus RefractiveProject(const T* intrinsics, const T* cam_from_world_q,
                                   const T* cam_from_world_t, const T* plate,
                                   double refractive_index, const T* point_in_world, T* pixel,
                                   double min_point_height_m = -1e-9) {
  using std::sqrt;
  // Camera centre in the world: -R^T t.
  const T q_inverse[4] = {-cam_from_world_q[0], -cam_from_world_q[1], -cam_from_world_q[2],
                          cam_from_world_q[3]};
  const T minus_t[3] = {-cam_from_world_t[0], -cam_from_world_t[1], -cam_from_world_t[2]};
  T center[3];
  QuaternionRotate(q_inverse, minus_t, center);

  const T inverse_norm = T(1) / sqrt(internal::Dot3(plate, plate));
  const T normal[3] = {plate[0] * inverse_norm, plate[1] * inverse_norm, plate[2] * inverse_norm};
  const T& offset = plate[3];
  const T& thickness = plate[4];
  const T a = offset - thickness - internal::Dot3(normal, center);
  if (!(a > T(0))) return ProjectionStatus::kCameraNotBelowGlass;
  const T b = internal::Dot3(normal, point_in_world) - offset;
  if (internal::ScalarPart(b) < min_point_height_m) return ProjectionStatus::kPointBelowGlassTop;
  if (!(internal::ScalarPart(a + b) > 0.0)) return ProjectionStatus::kPointBelowGlassTop;

  const T relative[3] = {point_in_world[0] - center[0], point_in_world[1] - center[1],
                         point_in_world[2] - center[2]};
  const T along = internal::Dot3(normal, relative);
  T perpendicular[3];
  for (int i = 0; i < 3; ++i) perpendicular[i] = relative[i] - along * normal[i];
  const T radius2 = internal::Dot3(perpendicular, perpendicular);

  const double n2 = refractive_index * refractive_index;
  const T air = a + b;
  const T m = T(n2 - 1.0) * radius2;
  T k = T(1) / (air + thickness / T(refractive_index));
  constexpr int kMaxIterations = 20;
  bool converged = false;
  for (int iteration = 0; iteration < kMaxIterations && !converged; ++iteration) {
    const T s = T(n2) + m * k * k;
    const T root_s = sqrt(s);
    const T h = air * k + thickness * k / root_s - T(1);
    const T dh = air + thickness * T(n2) / (s * root_s);
    const T step = h / dh;
    // Once the step is below 1e-10 k, this last step leaves an error of ~1e-22 k (Newton is
    // quadratic, |h''/2h'| < 0.01 at lab geometry) and carries the exact derivative.
    converged = std::abs(internal::ScalarPart(step)) <= 1e-10 * internal::ScalarPart(k);
    k -= step;
  }
  if (!converged) return ProjectionStatus::kNoConvergence;

  // Direction of the ray in air below the plate: normal + tan(theta) * unit radial direction.
  const T direction[3] = {normal[0] + k * perpendicular[0], normal[1] + k * perpendicular[1],
                          normal[2] + k * perpendicular[2]};
  T direction_in_cam[3];
  QuaternionRotate(cam_from_world_q, direction, direction_in_cam);
  if (!PinholeProjectFromCam(intrinsics, direction_in_cam, pixel)) {
    return ProjectionStatus::kBehindCamera;
  }
  return ProjectionStatus::kOk;
}

// Refracts a ray in air below the plate through both surfaces. `direction` need not be unit.
// Outputs the point where it leaves the top surface and its unit direction above the plate.
template <typename T>
ProjectionStatus RefractThroughPlate(const T* plate, double refractive_index, const T* origin,
                                     const T* direction, T* top_point, T* direction_out) {
  using std::sqrt;
  const T inverse_norm = T(1) / sqrt(internal::Dot3(plate, plate));
  const T normal[3] = {plate[0] * inverse_norm, plate[1] * inverse_norm, plate[2] * inverse_norm};
  const T inverse_length = T(1) / sqrt(internal::Dot3(direction, direction));
  const T d_air[3] = {direction[0] * inverse_length, direction[1] * inverse_length,
                      direction[2] * inverse_length};
  const T bottom = plate[3] - plate[4];
  const T gap = bottom - internal::Dot3(normal, origin);
  if (!(gap > T(0))) return ProjectionStatus::kCameraNotBelowGlass;
  const T cos_air = internal::Dot3(normal, d_air);
  if (!(cos_air > T(0))) return ProjectionStatus::kBehindCamera;  // ray never meets the plate
  T d_glass[3];
  if (!internal::Refract(d_air, normal, 1.0 / refractive_index, d_glass)) {
    return ProjectionStatus::kTotalInternalReflection;
  }
  if (!internal::Refract(d_glass, normal, refractive_index, direction_out)) {
    return ProjectionStatus::kTotalInternalReflection;
  }
  const T s_air = gap / cos_air;
  const T s_glass = plate[4] / internal::Dot3(normal, d_glass);
  for (int i = 0; i < 3; ++i) top_point[i] = origin[i] + s_air * d_air[i] + s_glass * d_glass[i];
  return ProjectionStatus::kOk;
}

// The glass plate in the world frame, shared by all cameras under it.
struct GlassPlate {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, from the glass towards the foot
  double offset_m = 0.0;           // top surface {x : normal . x = offset_m}, metres
  double thickness_m = 0.012;      // metres, > 0
  double refractive_index = 1.52;  // > 1, constant (datasheet)
  double size_x_m = 0.45;          // extent along world x (informational), metres, > 0
  double size_y_m = 0.30;          // extent along world y (informational), metres, > 0

  std::array<double, kPlateNumParams> ToArray() const;
  // Throws InvalidArgument naming the field: "GlassPlate::thickness_m = -0.01: must be > 0".
  void Check() const;
};

// A ray in the world: origin and unit direction.
struct WorldRay {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};

// The whole path of a pixel's ray through the plate (for tests, rendering and debugging).
struct RefractedRay {
  ProjectionStatus status = ProjectionStatus::kOk;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();           // camera centre, world
  Eigen::Vector3d direction_air = Eigen::Vector3d::Zero();    // unit, below the plate
  Eigen::Vector3d bottom_point = Eigen::Vector3d::Zero();     // enters the glass here
  Eigen::Vector3d direction_glass = Eigen::Vector3d::Zero();  // unit, inside the glass
  Eigen::Vector3d top_point = Eigen::Vector3d::Zero();        // leaves the glass here
  Eigen::Vector3d direction_out = Eigen::Vector3d::Zero();    // unit, above the plate
};

struct RefractiveJacobians {
  ProjectionStatus status = ProjectionStatus::kOk;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  Eigen::Matrix<double, 2, 3> d_pixel_d_point = Eigen::Matrix<double, 2, 3>::Zero();
  Eigen::Matrix<double, 2, kPinholeNumParams> d_pixel_d_intrinsics =
      Eigen::Matrix<double, 2, kPinholeNumParams>::Zero();
  Eigen::Matrix<double, 2, kPlateNumParams> d_pixel_d_plate =
      Eigen::Matrix<double, 2, kPlateNumParams>::Zero();
};

// A camera under the plate: a pinhole camera at `cam_from_world` looking through `plate`.
// The constructor checks the plate and that the camera centre is below the bottom surface.
class RefractiveCamera {
 public:
  RefractiveCamera(PinholeCamera pinhole, const Rigid3d& cam_from_world, const GlassPlate& plate);

  const PinholeCamera& pinhole() const { return pinhole_; }
  const Rigid3d& cam_from_world() const { return cam_from_world_; }
  const GlassPlate& plate() const { return plate_; }
  Eigen::Vector3d center_in_world() const { return cam_from_world_.InverseTranslation(); }

  // Pixel of a world point seen through the glass, or why it cannot be seen.
  ProjectionResult Project(const Eigen::Vector3d& point_in_world) const;
  // The pixel and its derivatives w.r.t. the point, the intrinsics and the plate parameters.
  RefractiveJacobians ProjectWithJacobians(const Eigen::Vector3d& point_in_world) const;
  // The ray seen by a pixel as it leaves the top surface (origin on the top surface); nullopt
  // if the pixel's ray does not reach the plate.
  std::optional<WorldRay> Unproject(const Eigen::Vector2d& pixel) const;
  // The full path of a pixel's ray (status says whether it reached the top surface).
  RefractedRay TracePixel(const Eigen::Vector2d& pixel) const;

 private:
  PinholeCamera pinhole_;
  Rigid3d cam_from_world_;
  GlassPlate plate_;
  std::array<double, kPlateNumParams> plate_params_;
};

}  // namespace footscan
