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

// A projector prepared for many light queries: everything that does not depend on the point
// is computed once (the quaternion's scale, the projector's centre and the plate's normal as
// calib/refractive_camera.h's RefractiveProject computes them per call, the inverse rotation),
// and the per-point arithmetic is exactly that of calib's PinholeProject / RefractiveProject,
// operation for operation, so the light is bit-identical to the calibration model's (tested).
// A projector without distortion skips the Brown-Conrady polynomial, whose value is then
// exactly the identity.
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
  // below the glass, the point moved onto the glass top if it came out a hair below it.
  struct Located {
    Eigen::Vector2d pixel;
    Eigen::Vector3d point;
    double height = 0.0;  // below: the point's height above the glass top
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
  double quaternion_[4];
  double quaternion_scale_;  // 2 / |q|^2, as calib's QuaternionRotate computes it
  Eigen::Quaterniond world_from_projector_;  // projector_from_world.rotation.inverse()
  std::array<double, kPlateNumParams> plate_params_{};
  Eigen::Vector3d center_;
  bool undistorted_;  // all distortion coefficients zero: unprojection is K^-1
  // RefractiveProject's per-call constants (below the glass only).
  double refract_center_[3] = {0.0, 0.0, 0.0};  // centre as -R^T t by QuaternionRotate
  double refract_normal_[3] = {0.0, 0.0, 1.0};  // the plate normal, normalised
  double refract_a_ = 0.0;                      // centre to the glass bottom, metres
};

// One query: ProjectorLighting(projector, plate, glass_transmittance).LightAt(point).
std::optional<ProjectorLight> ProjectorLightAt(const Projector& projector,
                                               const GlassPlate* plate,
                                               double glass_transmittance,
                                               const Eigen::Vector3d& point_in_world);

}  // namespace footscan
