// Example rigs built in code: the default "lab" rig of ARCHITECTURE.md, written out as
// tests/data/rigs/lab.json (the parametric rig of calib/rig_layout.h with default options), and
// the look-at helper used to place cameras.
#pragma once

#include "calib/rig.h"
#include "core/rigid3.h"

#include <Eigen/Core>

namespace footscan {

// cam_from_world for a camera at `center_in_world` looking at `target_in_world`, with image
// x (right) along forward x up_hint and image y (down) along forward x x; OpenCV camera frame.
// Throws InvalidArgument if the centre equals the target or up_hint is parallel to the view.
Rigid3d LookAt(const Eigen::Vector3d& center_in_world, const Eigen::Vector3d& target_in_world,
               const Eigen::Vector3d& up_hint);

// An axis-aligned box in the world frame.
struct WorldBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
};

// The region a standing foot occupies on the lab rig: 0.3 x 0.12 x 0.1 m above the glass
// centre (x heel to toe in [-0.15, 0.15], y in [-0.06, 0.06], z in [0, 0.1]).
WorldBox LabFootRegion();

// The default lab rig: 12 cameras of 1280 x 1024 px, f about 1700 px, mild Brown-Conrady
// distortion; 8 above the glass in 4 stereo pods (azimuths 45, 135, 225, 315 degrees, about
// 0.50 m from the foot, elevations 20, 40, 28, 34 degrees, 0.1 m baselines), 4 below in 2 pods at
// z = -0.35 m (under the heel and under the forefoot, 0.08 m baselines); a 450 x 300 x 12 mm
// plate of index 1.52 with its top at z = 0; one trigger at 60 fps. Ids 1-8 above, 9-12 below.
Rig MakeExampleLabRig();

}  // namespace footscan
