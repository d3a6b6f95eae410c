// Which side of the glass plate a camera and a point are on, and the projection across the
// plate from either side. A camera under the glass sees points above its top surface through
// the slab (calib/refractive_camera.h); a camera above the glass sees a board held under the
// plate through the slab too, at steep incidence (its above-camera views are what makes the
// thickness observable, docs/calibration.md). The slab is symmetric, so the downward case is
// RefractiveProject with the plate turned over: the normal -n, and the surface facing the
// point (the old bottom, n . x = offset - thickness) as the new top:
//   flipped = {-n, thickness - offset, thickness}.
#pragma once

#include <Eigen/Core>

#include "calib/projection.h"
#include "calib/refractive_camera.h"
#include "calib/rig.h"

namespace footscan {

enum class PlateCrossing {
  kNone,      // camera and point on the same side: a plain pinhole projection
  kUpward,    // camera below the glass, point above its top surface
  kDownward,  // camera above the glass, point below its bottom surface
};

// The plate parameters turned over (see above); works for Ceres jets.
template <typename T>
void FlippedPlate(const T* plate, T* flipped) {
  flipped[0] = -plate[0];
  flipped[1] = -plate[1];
  flipped[2] = -plate[2];
  flipped[3] = plate[4] - plate[3];
  flipped[4] = plate[4];
}

// Projection of a world point into `camera`, through the plate when the camera is below it
// (role kBelow) and the point is not, or when the camera is above and the point is below the
// bottom surface (`point_below_glass`). `plate` may be null only if nothing crosses it.
ProjectionResult ProjectAcrossPlate(const RigCamera& camera, const GlassPlate* plate,
                                    const Eigen::Vector3d& point_in_world);

// The crossing for a camera of `role` and a point whose side is known.
inline PlateCrossing CrossingFor(CameraRole role, bool point_below_glass) {
  if (role == CameraRole::kBelow) return point_below_glass ? PlateCrossing::kNone : PlateCrossing::kUpward;
  return point_below_glass ? PlateCrossing::kDownward : PlateCrossing::kNone;
}

// Whether a point lies below the middle of the plate (inside the glass counts by its nearer
// face; only used to classify board poses, which are never inside the glass).
bool BelowGlassMiddle(const GlassPlate& plate, const Eigen::Vector3d& point_in_world);

}  // namespace footscan
