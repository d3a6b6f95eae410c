#include "calib/rig_layout.h"

#include "calib/example_rigs.h"
#include "core/options.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

namespace footscan {

void LabRigOptions::Check() const {
  OptionChecker check("LabRigOptions");
  check.NotEmpty("name", name);
  check.GreaterEqual("above_pods", above_pods, 0);
  check.GreaterEqual("below_pods", below_pods, 0);
  check.That("above_pods + below_pods", above_pods + below_pods, above_pods + below_pods > 0,
             "must be > 0 (a rig needs a camera)");
  check.Greater("above_distance_m", above_distance_m, 0.0);
  check.That(
      "above_elevations_rad", above_elevations_rad.size(),
      above_elevations_rad.empty() || static_cast<int>(above_elevations_rad.size()) == above_pods,
      "must be empty or have one entry per pod above");
  for (double elevation : above_elevations_rad) {
    check.That("above_elevations_rad", elevation,
               elevation > 0.0 && elevation < 0.5 * std::numbers::pi, "must be in (0, pi/2)");
  }
  check.That("above_elevation_min_rad", above_elevation_min_rad,
             above_elevation_min_rad > 0.0 && above_elevation_min_rad <= above_elevation_max_rad,
             "must be in (0, above_elevation_max_rad]");
  check.Less("above_elevation_max_rad", above_elevation_max_rad, 0.5 * std::numbers::pi);
  check.GreaterEqual("above_baseline_m", above_baseline_m, 0.0);
  check.GreaterEqual("below_baseline_m", below_baseline_m, 0.0);
  check.GreaterEqual("below_span_x_m", below_span_x_m, 0.0);
  check.Greater("glass_thickness_m", glass_thickness_m, 0.0);
  check.Less("below_height_m", below_height_m, -glass_thickness_m);
  check.Greater("width", width, 0);
  check.Greater("height", height, 0);
  check.Greater("focal_px", focal_px, 0.0);
  check.Greater("frame_rate_hz", frame_rate_hz, 0.0);
  check.Greater("glass_index", glass_index, 1.0);
  check.Greater("glass_size_x_m", glass_size_x_m, 0.0);
  check.Greater("glass_size_y_m", glass_size_y_m, 0.0);
}

Eigen::Vector3d DirectionFromAzimuthElevation(double azimuth_rad, double elevation_rad) {
  return {std::cos(elevation_rad) * std::cos(azimuth_rad),
          std::cos(elevation_rad) * std::sin(azimuth_rad), std::sin(elevation_rad)};
}

double SpreadEvenly(int index, int count, double span) {
  return count == 1 ? 0.0 : -0.5 * span + span * index / (count - 1);
}

namespace {

BrownConradyIntrinsics LayoutIntrinsics(const LabRigOptions& options, camera_id_t id) {
  const double spread = options.vary_intrinsics ? static_cast<double>(id % 5) - 2.0 : 0.0;
  BrownConradyIntrinsics intrinsics;
  intrinsics.fx = options.focal_px + 6.0 * spread;
  intrinsics.fy = intrinsics.fx * (options.vary_intrinsics ? 1.0004 : 1.0);
  intrinsics.cx = 0.5 * (options.width - 1) + 1.5 * spread;
  intrinsics.cy = 0.5 * (options.height - 1) - 1.0 * spread;
  intrinsics.k1 = options.k1 + 0.004 * spread;
  intrinsics.k2 = options.k2;
  intrinsics.p1 = options.p1;
  intrinsics.p2 = options.p2;
  intrinsics.k3 = options.k3;
  return intrinsics;
}

double PodElevation(const LabRigOptions& options, int pod) {
  if (!options.above_elevations_rad.empty()) return options.above_elevations_rad[pod];
  if (options.above_pods == 1) return options.above_elevation_min_rad;
  const double t = static_cast<double>(pod) / (options.above_pods - 1);
  return options.above_elevation_min_rad +
         t * (options.above_elevation_max_rad - options.above_elevation_min_rad);
}

std::string BelowPodName(int pod, int count) {
  if (count == 2) return pod == 0 ? "below-heel" : "below-forefoot";
  return fmt::format("below-{}", pod);
}

void AddCamera(const LabRigOptions& options, const std::string& pod, int k, CameraRole role,
               const Rigid3d& cam_from_world, Rig& rig) {
  RigCamera camera;
  camera.id = static_cast<camera_id_t>(rig.cameras.size() + 1);
  camera.name = fmt::format("{}-{}", pod, k == 0 ? "a" : "b");
  camera.role = role;
  camera.pod = pod;
  camera.width = options.width;
  camera.height = options.height;
  camera.intrinsics = LayoutIntrinsics(options, camera.id);
  camera.cam_from_world = cam_from_world;
  rig.cameras.push_back(camera);
}

}  // namespace

Rig MakeLabRig(const LabRigOptions& options) {
  options.Check();
  Rig rig;
  rig.name = options.name;
  GlassPlate plate;
  plate.thickness_m = options.glass_thickness_m;
  plate.refractive_index = options.glass_index;
  plate.size_x_m = options.glass_size_x_m;
  plate.size_y_m = options.glass_size_y_m;
  rig.plate = plate;
  rig.trigger = RigTrigger{"trigger", options.frame_rate_hz};

  const double azimuth_step =
      options.above_pods > 0 ? 2.0 * std::numbers::pi / options.above_pods : 0.0;
  for (int pod = 0; pod < options.above_pods; ++pod) {
    const Eigen::Vector3d toward_camera = DirectionFromAzimuthElevation(
        options.above_first_azimuth_rad + pod * azimuth_step, PodElevation(options, pod));
    const Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(toward_camera).normalized();
    const Eigen::Vector3d pod_center =
        options.above_target + options.above_distance_m * toward_camera;
    const std::string pod_name = fmt::format("above-{}", pod);
    for (int k = 0; k < 2; ++k) {
      const double sign = k == 0 ? -1.0 : 1.0;
      const Eigen::Vector3d center = pod_center + sign * 0.5 * options.above_baseline_m * side;
      AddCamera(options, pod_name, k, CameraRole::kAbove,
                LookAt(center, options.above_target, Eigen::Vector3d::UnitZ()), rig);
    }
  }
  for (int pod = 0; pod < options.below_pods; ++pod) {
    const double x = SpreadEvenly(pod, options.below_pods, options.below_span_x_m);
    const std::string pod_name = BelowPodName(pod, options.below_pods);
    for (int k = 0; k < 2; ++k) {
      const double sign = k == 0 ? -1.0 : 1.0;
      const Eigen::Vector3d center(x, sign * 0.5 * options.below_baseline_m,
                                   options.below_height_m);
      AddCamera(options, pod_name, k, CameraRole::kBelow,
                LookAt(center, Eigen::Vector3d(x, 0.0, 0.0), Eigen::Vector3d::UnitY()), rig);
    }
  }
  rig.Check();
  return rig;
}

}  // namespace footscan
