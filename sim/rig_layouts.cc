#include "sim/rig_layouts.h"

#include "core/options.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

namespace footscan {

void RigLayoutOptions::Check() const {
  LabRigOptions::Check();
  OptionChecker check("RigLayoutOptions");
  check.GreaterEqual("above_projectors", above_projectors, 0);
  check.GreaterEqual("below_projectors", below_projectors, 0);
  check.Greater("projector_distance_m", projector_distance_m, 0.0);
  check.That("projector_elevation_rad", projector_elevation_rad,
             projector_elevation_rad > 0.0 && projector_elevation_rad <= 0.5 * std::numbers::pi,
             "must be in (0, pi/2]");
  check.That("projector_fov_rad", projector_fov_rad,
             projector_fov_rad > 0.0 && projector_fov_rad < 3.0, "must be in (0, 3)");
  check.Greater("projector_width", projector_width, 0);
  check.Greater("projector_height", projector_height, 0);
  check.That("projector_dots_per_pixel", projector_dots_per_pixel,
             projector_dots_per_pixel > 0.0 && projector_dots_per_pixel <= 1.0,
             "must be in (0, 1]");
  check.Greater("projector_dot_sigma_px", projector_dot_sigma_px, 0.0);
  check.GreaterEqual("projector_irradiance", projector_irradiance, 0.0);
}

namespace {

SpecklePatternOptions PatternOptions(const RigLayoutOptions& options, int index) {
  SpecklePatternOptions pattern;
  pattern.width = options.projector_width;
  pattern.height = options.projector_height;
  pattern.dots_per_pixel = options.projector_dots_per_pixel;
  pattern.dot_sigma_px = options.projector_dot_sigma_px;
  pattern.seed = options.seed + static_cast<uint64_t>(index);
  return pattern;
}

}  // namespace

RigLayout MakeRigLayout(const RigLayoutOptions& options) {
  options.Check();
  RigLayout layout;
  layout.rig = MakeLabRig(options);
  const double azimuth_step =
      options.above_pods > 0 ? 2.0 * std::numbers::pi / options.above_pods : 0.0;

  // Projectors above sit between the pods (half a pod step before the first), those below are
  // spread along x like the pods, between each pod's two cameras.
  for (int k = 0; k < options.above_projectors; ++k) {
    const double azimuth = options.above_first_azimuth_rad - 0.5 * azimuth_step +
                           k * 2.0 * std::numbers::pi / options.above_projectors;
    const Eigen::Vector3d center =
        options.above_target +
        options.projector_distance_m *
            DirectionFromAzimuthElevation(azimuth, options.projector_elevation_rad);
    const Eigen::Vector3d up =
        options.projector_elevation_rad > 1.5 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
    layout.projectors.push_back(MakeSpeckleProjector(
        fmt::format("projector-above-{}", k), CameraRole::kAbove, center, options.above_target, up,
        options.projector_fov_rad, PatternOptions(options, k), options.projector_irradiance));
  }
  for (int k = 0; k < options.below_projectors; ++k) {
    const double x = SpreadEvenly(k, options.below_projectors, options.below_span_x_m);
    const Eigen::Vector3d center(x, 0.0, options.below_height_m);
    layout.projectors.push_back(MakeSpeckleProjector(
        fmt::format("projector-below-{}", k), CameraRole::kBelow, center,
        Eigen::Vector3d(x, 0.0, 0.0), Eigen::Vector3d::UnitY(), options.projector_fov_rad,
        PatternOptions(options, options.above_projectors + k), options.projector_irradiance));
  }
  return layout;
}

RigLayout MakeLabRigLayout() { return MakeRigLayout(RigLayoutOptions{}); }

}  // namespace footscan
