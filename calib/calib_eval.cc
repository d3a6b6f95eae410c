#include "calib/calib_eval.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace footscan {

RigCalibrationError CompareRigs(const Rig& estimate, const Rig& truth) {
  RigCalibrationError result;
  for (const RigCamera& true_camera : truth.cameras) {
    const auto it = std::find_if(estimate.cameras.begin(), estimate.cameras.end(),
                                 [&](const RigCamera& c) { return c.name == true_camera.name; });
    if (it == estimate.cameras.end()) {
      throw NotFound(fmt::format("CompareRigs: camera \"{}\" of the truth is not in the "
                                 "calibrated rig", true_camera.name));
    }
    CameraCalibrationError error;
    error.name = true_camera.name;
    error.center_error_mm = (it->center_in_world() - true_camera.center_in_world()).norm() * 1e3;
    error.rotation_error_deg =
        RotationDistance(it->cam_from_world, true_camera.cam_from_world) * 180.0 / M_PI;
    const BrownConradyIntrinsics& k = it->intrinsics;
    const BrownConradyIntrinsics& t = true_camera.intrinsics;
    error.focal_error_percent =
        100.0 * std::max(std::abs(k.fx - t.fx) / t.fx, std::abs(k.fy - t.fy) / t.fy);
    error.principal_point_error_px = std::hypot(k.cx - t.cx, k.cy - t.cy);
    result.max_center_error_mm = std::max(result.max_center_error_mm, error.center_error_mm);
    result.max_rotation_error_deg = std::max(result.max_rotation_error_deg, error.rotation_error_deg);
    result.max_focal_error_percent =
        std::max(result.max_focal_error_percent, error.focal_error_percent);
    result.cameras.push_back(error);
  }
  if (estimate.plate && truth.plate) {
    const double cosine = std::clamp(
        estimate.plate->normal.normalized().dot(truth.plate->normal.normalized()), -1.0, 1.0);
    result.plate_normal_error_deg = std::acos(cosine) * 180.0 / M_PI;
    result.plate_thickness_error_mm =
        std::abs(estimate.plate->thickness_m - truth.plate->thickness_m) * 1e3;
  }
  return result;
}

nlohmann::json RigCalibrationErrorJson(const RigCalibrationError& error) {
  nlohmann::json json;
  json["max_center_error_mm"] = error.max_center_error_mm;
  json["max_rotation_error_deg"] = error.max_rotation_error_deg;
  json["max_focal_error_percent"] = error.max_focal_error_percent;
  json["plate_normal_error_deg"] =
      error.plate_normal_error_deg ? nlohmann::json(*error.plate_normal_error_deg) : nullptr;
  json["plate_thickness_error_mm"] =
      error.plate_thickness_error_mm ? nlohmann::json(*error.plate_thickness_error_mm) : nullptr;
  json["cameras"] = nlohmann::json::array();
  for (const CameraCalibrationError& camera : error.cameras) {
    json["cameras"].push_back({{"name", camera.name},
                               {"center_error_mm", camera.center_error_mm},
                               {"rotation_error_deg", camera.rotation_error_deg},
                               {"focal_error_percent", camera.focal_error_percent},
                               {"principal_point_error_px", camera.principal_point_error_px}});
  }
  return json;
}

std::string RigCalibrationErrorText(const RigCalibrationError& error) {
  std::string text = fmt::format("{:>16}  {:>10}  {:>12}  {:>9}  {:>8}\n", "camera", "centre mm",
                                 "rotation deg", "focal %", "pp px");
  for (const CameraCalibrationError& camera : error.cameras) {
    text += fmt::format("{:>16}  {:10.4f}  {:12.5f}  {:9.5f}  {:8.3f}\n", camera.name,
                        camera.center_error_mm, camera.rotation_error_deg,
                        camera.focal_error_percent, camera.principal_point_error_px);
  }
  text += fmt::format("max: centre {:.4f} mm, rotation {:.5f} deg, focal {:.5f} %\n",
                      error.max_center_error_mm, error.max_rotation_error_deg,
                      error.max_focal_error_percent);
  if (error.plate_normal_error_deg) {
    text += fmt::format("plate: normal {:.5f} deg, thickness {:.4f} mm\n",
                        *error.plate_normal_error_deg, *error.plate_thickness_error_mm);
  }
  return text;
}

}  // namespace footscan
