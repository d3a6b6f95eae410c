#include "calib/projection.h"

namespace footscan {

std::string_view ProjectionStatusMessage(ProjectionStatus status) {
  switch (status) {
    case ProjectionStatus::kOk:
      return "visible";
    case ProjectionStatus::kBehindCamera:
      return "the point is behind the camera";
    case ProjectionStatus::kPointBelowGlassTop:
      return "the point is below the glass top surface (inside or under the plate); only "
             "points on or above the top surface are modelled";
    case ProjectionStatus::kCameraNotBelowGlass:
      return "the camera centre is not below the glass plate's bottom surface";
    case ProjectionStatus::kTotalInternalReflection:
      return "the ray is totally internally reflected in the glass";
    case ProjectionStatus::kNoConvergence:
      return "the projection iteration did not converge";
  }
  return "unknown projection status";
}

std::string_view ProjectionStatusName(ProjectionStatus status) {
  switch (status) {
    case ProjectionStatus::kOk:
      return "ok";
    case ProjectionStatus::kBehindCamera:
      return "behind_camera";
    case ProjectionStatus::kPointBelowGlassTop:
      return "point_below_glass_top";
    case ProjectionStatus::kCameraNotBelowGlass:
      return "camera_not_below_glass";
    case ProjectionStatus::kTotalInternalReflection:
      return "total_internal_reflection";
    case ProjectionStatus::kNoConvergence:
      return "no_convergence";
  }
  return "unknown";
}

}  // namespace footscan
