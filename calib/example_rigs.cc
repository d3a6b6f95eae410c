#include "calib/example_rigs.h"

#include "calib/rig_layout.h"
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

// The lab rig is the parametric rig with its default options (calib/rig_layout.h).
Rig MakeExampleLabRig() { return MakeLabRig(); }

}  // namespace footscan
