// A rig: the cameras around and under the glass plate, the plate, and the trigger that fires
// them all. It is the description every later stage works from (capture configures it,
// calibration refines it, reconstruction and the simulator project through it).
//
// A camera's role says which side of the plate it is on: cameras `above` are plain pinhole
// cameras in air; cameras `below` look through the plate, so their projection is refractive
// (calib/refractive_camera.h) and the rig must have a plate. Serialised as a versioned JSON file
// (calib/rig_io.h, docs/formats.md).
#pragma once

#include "calib/pinhole_camera.h"
#include "calib/projection.h"
#include "calib/refractive_camera.h"
#include "core/rigid3.h"
#include "core/types.h"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace footscan {

enum class CameraRole { kAbove, kBelow };

std::string_view CameraRoleName(CameraRole role);  // "above" / "below"
std::optional<CameraRole> ParseCameraRole(std::string_view name);

// The camera models a rig file can name; today only OpenCV's 5-coefficient Brown-Conrady.
inline constexpr std::string_view kPinholeBrownConradyModel = "pinhole_brown_conrady";

struct RigCamera {
  camera_id_t id = 0;                    // unique within the rig
  std::string name;                      // unique, non-empty, e.g. "above-0-left"
  CameraRole role = CameraRole::kAbove;  // side of the plate
  std::string pod;                       // stereo pod it belongs to ("" = none)
  int width = 0;                         // image width, px, > 0
  int height = 0;                        // image height, px, > 0
  std::string model = std::string(kPinholeBrownConradyModel);  // camera model name
  BrownConradyIntrinsics intrinsics;                           // OpenCV parameterisation
  Rigid3d cam_from_world;                                      // extrinsics

  Eigen::Vector3d center_in_world() const { return cam_from_world.InverseTranslation(); }
  PinholeCamera Pinhole() const { return PinholeCamera(intrinsics, width, height); }
};

struct RigTrigger {
  std::string name = "trigger";  // the trigger source that fires every camera
  double frame_rate_hz = 60.0;   // frames per second, > 0
};

// A problem found by validation: the JSON-style path of the field and what was expected.
struct RigProblem {
  std::string field;        // e.g. "/cameras/2/intrinsics/fx"
  std::string expectation;  // e.g. "must be > 0, got -1700"
};

struct Rig {
  std::string name;                 // free text, e.g. "lab"
  std::vector<RigCamera> cameras;   // at least one
  std::optional<GlassPlate> plate;  // required if any camera is below the glass
  RigTrigger trigger;

  // The first problem, or nullopt if the rig is valid: ids and names unique, intrinsics and
  // image sizes sane, unit quaternions, plate sane, cameras below the glass really below its
  // bottom surface and cameras above it above the top surface.
  std::optional<RigProblem> FindProblem() const;
  // Throws InvalidArgument "Rig: /cameras/2/intrinsics/fx: must be > 0, got -1700".
  void Check() const;

  // Throws NotFound (listing the ids there are) if there is no camera `id`.
  const RigCamera& Camera(camera_id_t id) const;
  // Projects a world point into a camera: through the glass for cameras below it.
  ProjectionResult Project(camera_id_t id, const Eigen::Vector3d& point_in_world) const;
};

}  // namespace footscan
