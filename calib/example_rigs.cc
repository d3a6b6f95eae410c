#include "calib/example_rigs.h"

#include "core/error.h"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <numbers>

namespace footscan {

Rigid3d LookAt(const Eigen::Vector3d& center_in_world, const Eigen::Vector3d& target_in_world,
               const Eigen::Vector3d& up_hint) {
  const Eigen::Vector3d forward = target_in_world - center_in_world;
  if (!(forward.norm() > 1e-12)) throw InvalidArgument("LookAt: the centre equals the target");
  const Eigen::Vector3d z_axis = forward.normalized();
  const Eigen::Vector3d x_raw = z_axis.cross(up_hint);
  if (!(x_raw.norm() > 1e-9)) {
    throw InvalidArgument("LookAt: up_hint is parallel to the viewing direction; pick another");
  }
  const Eigen::Vector3d x_axis = x_raw.normalized();
  const Eigen::Vector3d y_axis = z_axis.cross(x_axis);
  Eigen::Matrix3d world_from_cam_rotation;
  world_from_cam_rotation << x_axis, y_axis, z_axis;
  const Eigen::Quaterniond cam_from_world_rotation(world_from_cam_rotation.transpose());
  return Rigid3d(cam_from_world_rotation, -(cam_from_world_rotation * center_in_world));
}

WorldBox LabFootRegion() {
  return {Eigen::Vector3d(-0.15, -0.06, 0.0), Eigen::Vector3d(0.15, 0.06, 0.1)};
}

namespace {

constexpr int kWidth = 1280;
constexpr int kHeight = 1024;
constexpr double kDegree = std::numbers::pi / 180.0;

// Mild distortion that differs a little from camera to camera, as real lenses do.
BrownConradyIntrinsics LabIntrinsics(int index) {
  const double spread = static_cast<double>(index % 5) - 2.0;  // -2 .. 2
  BrownConradyIntrinsics intrinsics;
  intrinsics.fx = 1700.0 + 6.0 * spread;
  intrinsics.fy = intrinsics.fx * 1.0004;
  intrinsics.cx = 639.5 + 1.5 * spread;
  intrinsics.cy = 511.5 - 1.0 * spread;
  intrinsics.k1 = -0.06 + 0.004 * spread;
  intrinsics.k2 = 0.03;
  intrinsics.p1 = 0.0004;
  intrinsics.p2 = -0.0003;
  intrinsics.k3 = 0.0;
  return intrinsics;
}

RigCamera LabCamera(camera_id_t id, const std::string& name, CameraRole role,
                    const std::string& pod, const Rigid3d& cam_from_world) {
  RigCamera camera;
  camera.id = id;
  camera.name = name;
  camera.role = role;
  camera.pod = pod;
  camera.width = kWidth;
  camera.height = kHeight;
  camera.intrinsics = LabIntrinsics(static_cast<int>(id));
  camera.cam_from_world = cam_from_world;
  return camera;
}

}  // namespace

Rig MakeExampleLabRig() {
  Rig rig;
  rig.name = "lab";
  rig.plate = GlassPlate{};  // 450 x 300 x 12 mm, n = 1.52, top at z = 0
  rig.trigger = RigTrigger{"trigger", 60.0};

  // Above: pods look at the middle of the foot region from `kAboveDistance`.
  constexpr double kAboveDistance = 0.50;
  constexpr double kAboveBaseline = 0.10;
  const Eigen::Vector3d target(0.0, 0.0, 0.025);
  const std::array<double, 4> azimuths = {45.0, 135.0, 225.0, 315.0};
  const std::array<double, 4> elevations = {20.0, 40.0, 28.0, 34.0};
  camera_id_t id = 1;
  for (int pod = 0; pod < 4; ++pod) {
    const double azimuth = azimuths[pod] * kDegree, elevation = elevations[pod] * kDegree;
    const Eigen::Vector3d toward_camera(std::cos(elevation) * std::cos(azimuth),
                                        std::cos(elevation) * std::sin(azimuth),
                                        std::sin(elevation));
    const Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(toward_camera).normalized();
    const Eigen::Vector3d pod_center = target + kAboveDistance * toward_camera;
    const std::string pod_name = fmt::format("above-{}", pod);
    for (int k = 0; k < 2; ++k) {
      const double sign = k == 0 ? -1.0 : 1.0;  // left camera on the -side
      const Eigen::Vector3d center = pod_center + sign * 0.5 * kAboveBaseline * side;
      rig.cameras.push_back(LabCamera(id++, fmt::format("{}-{}", pod_name, k == 0 ? "a" : "b"),
                                      CameraRole::kAbove, pod_name,
                                      LookAt(center, target, Eigen::Vector3d::UnitZ())));
    }
  }

  // Below: one pod under the heel, one under the forefoot, looking up with the foot's long
  // axis along the image's long side.
  constexpr double kBelowHeight = -0.35;
  constexpr double kBelowBaseline = 0.08;
  const std::array<double, 2> pod_x = {-0.075, 0.075};
  const std::array<const char*, 2> pod_names = {"below-heel", "below-forefoot"};
  for (int pod = 0; pod < 2; ++pod) {
    const Eigen::Vector3d look_at(pod_x[pod], 0.0, 0.0);
    for (int k = 0; k < 2; ++k) {
      const double sign = k == 0 ? -1.0 : 1.0;
      const Eigen::Vector3d center(pod_x[pod], sign * 0.5 * kBelowBaseline, kBelowHeight);
      rig.cameras.push_back(LabCamera(
          id++, fmt::format("{}-{}", pod_names[pod], k == 0 ? "a" : "b"), CameraRole::kBelow,
          pod_names[pod], LookAt(center, look_at, Eigen::Vector3d::UnitY())));
    }
  }
  rig.Check();
  return rig;
}

}  // namespace footscan
