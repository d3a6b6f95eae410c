// Errors of a calibrated rig against a known one (the simulator's truth): per camera the
// centre error (mm), the rotation error (degrees, angle of the relative rotation) and the
// focal-length error (%, the larger of fx and fy); for the plate the angle between the
// normals (degrees) and the thickness error (mm). Cameras are matched by name. Both rigs must
// be in the same world frame, which the calibration fixes from the board on the glass
// (calib/calibrate.h), so no alignment is applied: a wrong world frame shows as an error.
#pragma once

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "calib/rig.h"

namespace footscan {

struct CameraCalibrationError {
  std::string name;
  double center_error_mm = 0.0;
  double rotation_error_deg = 0.0;
  double focal_error_percent = 0.0;     // max(|fx - fx*|/fx*, |fy - fy*|/fy*) * 100
  double principal_point_error_px = 0.0;
};

struct RigCalibrationError {
  std::vector<CameraCalibrationError> cameras;
  double max_center_error_mm = 0.0;
  double max_rotation_error_deg = 0.0;
  double max_focal_error_percent = 0.0;
  std::optional<double> plate_normal_error_deg;  // both rigs have a plate
  std::optional<double> plate_thickness_error_mm;
};

// Throws NotFound if a camera of `truth` is missing from `estimate` (named).
RigCalibrationError CompareRigs(const Rig& estimate, const Rig& truth);

nlohmann::json RigCalibrationErrorJson(const RigCalibrationError& error);
std::string RigCalibrationErrorText(const RigCalibrationError& error);

}  // namespace footscan
