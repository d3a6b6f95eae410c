// Speckle projectors: a projector is modelled as a pinhole "camera" run backwards, whose image
// is a random-dot pattern (as active-stereo scanners cast). A surface point is lit if it
// projects into the pattern and the path from the projector to it is free (an occlusion ray).
// A projector under the glass lights a point above the plate along the refracted path: the
// point is projected into the projector with the exact refractive forward model of
// calib/refractive_camera.h, the pixel's ray is refracted through the plate with the same
// model, and the occlusion ray runs from the point back to where that ray leaves the glass top.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calib/pinhole_camera.h"
#include "calib/refractive_camera.h"
#include "calib/rig.h"
#include "core/rigid3.h"

namespace footscan {

struct SpecklePatternOptions {
  int width = 1280;              // pattern pixels, > 0
  int height = 1024;             // pattern pixels, > 0
  double dots_per_pixel = 0.05;  // expected number of dots per pattern pixel, (0, 1]
  double dot_sigma_px = 1.0;     // Gaussian dot radius in pattern pixels, > 0
  double fill = 0.06;            // light between the dots relative to a dot's peak, [0, 1)
  uint64_t seed = 1;             // random dot positions
  void Check() const;
};

// A pattern image with values in [0, 1], row-major, pixel centres at integer coordinates.
struct ProjectorPattern {
  int width = 0;
  int height = 0;
  std::vector<float> values;
  // Bilinear interpolation; 0 outside [-0.5, width - 0.5] x [-0.5, height - 0.5].
  float Sample(const Eigen::Vector2d& pixel) const;
};

// Random Gaussian dots at uniformly distributed positions (seeded), over a dim fill.
ProjectorPattern MakeSpecklePattern(const SpecklePatternOptions& options);

struct Projector {
  std::string name;
  CameraRole role = CameraRole::kAbove;   // which side of the plate it stands
  BrownConradyIntrinsics intrinsics;      // its lens (the pattern is its image)
  Rigid3d projector_from_world;           // extrinsics, like cam_from_world
  double irradiance = 1.0;                // irradiance of a pattern value 1 at the reference
                                          // distance, facing the projector; >= 0
  double reference_distance_m = 0.45;     // distance of `irradiance`, metres, > 0
  ProjectorPattern pattern;               // the image; its size is the projector's image size

  // Throws InvalidArgument naming the field ("Projector[above-0]::irradiance = -1: ...").
  void Check() const;
  Eigen::Vector3d center_in_world() const { return projector_from_world.InverseTranslation(); }
};

// A projector placed like a camera: at `center` looking at `target`, with a horizontal field
// of view `fov_x_rad` over the pattern's width, no distortion.
Projector MakeSpeckleProjector(const std::string& name, CameraRole role,
                               const Eigen::Vector3d& center, const Eigen::Vector3d& target,
                               const Eigen::Vector3d& up_hint, double fov_x_rad,
                               const SpecklePatternOptions& pattern_options,
                               double irradiance = 1.0);

// The light a projector sends towards a world point, before the Lambert cosine and the
// occlusion test.
struct ProjectorLight {
  double irradiance = 0.0;               // pattern value x power x distance falloff x glass
  Eigen::Vector3d to_light = Eigen::Vector3d::Zero();  // unit, from the point towards the light
  double free_path_m = 0.0;              // length of the path from the point that must be free
};

// A pattern stored as 16-bit fixed point (value = q / 65535, within 7.7e-6 of the float
// pattern) for the renderer's lookups: half the memory of the float pattern, so more of the
// patterns stay in the caches. Sample is ProjectorPattern::Sample on these values.
struct Pattern16 {
  int width = 0;
  int height = 0;
  std::vector<uint16_t> values;
  static constexpr float kScale = 1.0f / 65535.0f;
  explicit Pattern16(const ProjectorPattern& pattern);
  float Sample(const Eigen::Vector2d& pixel) const;
};

// A projector prepared for many light queries: everything that does not depend on the point
// is computed once (the rotation matrix, the projector's centre, the plate's normal and the
// camera-to-glass distance of calib/refractive_camera.h's RefractiveProject, a 16-bit copy of
// the pattern). The per-point arithmetic is that of calib's PinholeProject and
// RefractiveProject, with a matrix for the quaternion and reciprocals for repeated divisions;
// the refractive Newton solve stops once its step moves the ray's aim by < 1 um (the error
// left is then < 1e-12 m, Newton being quadratic), and the light below the glass arrives along
// the solved ray itself instead of the pattern pixel's ray unprojected again (the same ray,
// exactly). The light agrees with the calibration models to ~1e-5 of the pattern's range
// (the 16-bit pattern) and 1e-12 in direction (tested in render_tolerance_test.cc).
class ProjectorLighting {
 public:
  // `plate` is needed for projectors below the glass (InvalidArgument otherwise) and must
  // outlive this object, as must `projector`.
  ProjectorLighting(const Projector& projector, const GlassPlate* plate,
                    double glass_transmittance);

  // nullopt if the point is outside the pattern, behind the projector, on the other side of
  // the plate (points below the glass top get no light from projectors), or, if `normal` (unit,
  // facing the viewer) is given, on a surface facing away from the projector.
  std::optional<ProjectorLight> LightAt(const Eigen::Vector3d& point_in_world,
                                        const Eigen::Vector3d* normal = nullptr) const;

  // LightAt for `count` <= kMaxBatch points at once (lit[i] = LightAt(points[i], &normals[i])
  // has a value, lights[i] = its value), skipping lanes with active[i] false. The pattern
  // lookups of all lanes are issued together, so their cache misses overlap.
  static constexpr int kMaxBatch = 16;
  void LightBatch(const Eigen::Vector3d* points, const Eigen::Vector3d* normals,
                  const bool* active, int count, ProjectorLight* lights, bool* lit) const;

 private:
  // Where a point's light comes from in the pattern: the projector pixel and, for a projector
  // below the glass, the point moved onto the glass top if it came out a hair below it, and
  // the unit direction in air of the light ray that reaches it.
  struct Located {
    Eigen::Vector2d pixel;
    Eigen::Vector3d point;
    Eigen::Vector3d direction;  // below: unit, from the projector, in air below the plate
    double height = 0.0;        // below: the point's height above the glass top
  };
  bool Locate(const Eigen::Vector3d& point, const Eigen::Vector3d* normal, Located* out) const;
  bool LocateAbove(const Eigen::Vector3d& point, Located* out) const;
  bool LocateBelow(const Eigen::Vector3d& point_in, Located* out) const;
  std::optional<ProjectorLight> Finish(const Located& located, float value) const;
  std::optional<ProjectorLight> FinishBelow(const Located& located, float value) const;
  // calib's PinholeProjectFromCam, without the polynomial when there is no distortion.
  bool ProjectFromCam(const double* point_in_cam, double* pixel) const;

  const Projector& projector_;
  const GlassPlate* plate_;
  double transmittance_;
  std::array<double, kPinholeNumParams> intrinsics_;
  double inverse_focal_[2] = {1.0, 1.0};  // 1 / fx, 1 / fy
  Eigen::Matrix3d rotation_;              // projector_from_world as a matrix
  Eigen::Vector3d translation_;           // projector_from_world's translation
  Eigen::Vector3d center_;                // projector centre in the world, -R^T t
  double reference_distance2_ = 0.0;      // reference_distance_m^2, for the falloff
  bool undistorted_;  // all distortion coefficients zero: the polynomial is the identity
  Pattern16 pattern16_;  // the pattern as 16-bit values (half the cache footprint)
  // RefractiveProject's constants (below the glass only).
  Eigen::Vector3d refract_normal_ = Eigen::Vector3d::UnitZ();  // the plate normal, unit
  double refract_a_ = 0.0;  // centre to the glass bottom, metres
};

// One query: ProjectorLighting(projector, plate, glass_transmittance).LightAt(point).
std::optional<ProjectorLight> ProjectorLightAt(const Projector& projector,
                                               const GlassPlate* plate,
                                               double glass_transmittance,
                                               const Eigen::Vector3d& point_in_world);

}  // namespace footscan
