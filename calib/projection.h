// Outcome of projecting a 3D point into a camera, shared by the pinhole and the refractive
// model. The templated projection functions return it (cheap enumeration, usable inside Ceres
// functors: `return RefractiveProject(...) == ProjectionStatus::kOk;`), the classes wrap it
// with the pixel in a ProjectionResult.
#pragma once

#include <Eigen/Core>

#include <string_view>

namespace footscan {

enum class ProjectionStatus {
  kOk = 0,
  kBehindCamera,             // the point (or the ray towards it) is not in front of the camera
  kPointBelowGlassTop,       // a camera under the plate cannot see a point below the top surface
  kCameraNotBelowGlass,      // the camera centre is not below the plate's bottom surface
  kTotalInternalReflection,  // the ray cannot leave the glass (not for a parallel slab in air)
  kNoConvergence,            // an iteration (undistortion, refraction) did not converge
};

// A readable reason, e.g. for the CLI: "the point is behind the camera".
std::string_view ProjectionStatusMessage(ProjectionStatus status);
// A stable identifier for JSON output: "ok", "behind_camera", ...
std::string_view ProjectionStatusName(ProjectionStatus status);

struct ProjectionResult {
  ProjectionStatus status = ProjectionStatus::kOk;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // OpenCV convention: pixel centres at integers
  bool ok() const { return status == ProjectionStatus::kOk; }
};

}  // namespace footscan
