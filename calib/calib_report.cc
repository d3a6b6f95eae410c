#include "calib/calib_report.h"

#include <fmt/format.h>

#include <cmath>

namespace footscan {

nlohmann::json CalibrationSummaryJson(const CalibrationResult& result) {
  const BundleSummary& summary = result.bundle.summary;
  nlohmann::json json;
  json["rms_px"] = summary.final_rms_px;
  json["initial_rms_px"] = summary.initial_rms_px;
  json["num_observations"] = summary.num_observations;
  json["num_outliers"] = summary.num_outliers;
  json["iterations"] = summary.num_iterations;
  json["solve_time_s"] = summary.solve_time_s;
  json["covariance_ok"] = summary.covariance_ok;
  if (!summary.covariance_ok) json["covariance_message"] = summary.covariance_message;
  json["cameras"] = nlohmann::json::array();
  for (size_t c = 0; c < result.rig.cameras.size(); ++c) {
    const RigCamera& camera = result.rig.cameras[c];
    const BundleCameraSummary& s = summary.cameras[c];
    const BrownConradyIntrinsics& k = camera.intrinsics;
    const Eigen::Vector3d center = camera.center_in_world();
    json["cameras"].push_back(
        {{"id", camera.id},
         {"name", camera.name},
         {"role", std::string(CameraRoleName(camera.role))},
         {"rms_px", s.rms_px},
         {"num_observations", s.num_observations},
         {"num_outliers", s.num_outliers},
         {"intrinsics", {k.fx, k.fy, k.cx, k.cy, k.k1, k.k2, k.p1, k.p2, k.k3}},
         {"intrinsics_stddev", s.intrinsics_stddev},
         {"center_in_world_m", {center.x(), center.y(), center.z()}},
         {"rotation_stddev_deg", s.rotation_stddev_rad * 180.0 / M_PI},
         {"translation_stddev_mm", s.translation_stddev_m * 1e3}});
  }
  if (result.rig.plate) {
    const GlassPlate& plate = *result.rig.plate;
    json["plate"] = {{"normal", {plate.normal.x(), plate.normal.y(), plate.normal.z()}},
                     {"offset_m", plate.offset_m},
                     {"thickness_m", plate.thickness_m},
                     {"refractive_index", plate.refractive_index},
                     {"normal_stddev_deg", summary.plate_normal_stddev_rad * 180.0 / M_PI},
                     {"thickness_stddev_mm", summary.plate_thickness_stddev_m * 1e3}};
  } else {
    json["plate"] = nullptr;
  }
  return json;
}

std::string CalibrationSummaryText(const CalibrationResult& result) {
  const BundleSummary& summary = result.bundle.summary;
  std::string text = summary.BriefReport();
  for (size_t c = 0; c < result.rig.cameras.size(); ++c) {
    const BrownConradyIntrinsics& k = result.rig.cameras[c].intrinsics;
    const auto& sd = summary.cameras[c].intrinsics_stddev;
    text += fmt::format("  {:>16}: fx {:.2f} +- {:.2f}, fy {:.2f} +- {:.2f}, cx {:.2f}, cy {:.2f}\n",
                        result.rig.cameras[c].name, k.fx, sd[0], k.fy, sd[1], k.cx, k.cy);
  }
  if (result.rig.plate) {
    const GlassPlate& plate = *result.rig.plate;
    text += fmt::format(
        "plate: normal ({:.5f}, {:.5f}, {:.5f}) +- {:.4f} deg, thickness {:.3f} +- {:.3f} mm, "
        "index {} (fixed)\n",
        plate.normal.x(), plate.normal.y(), plate.normal.z(),
        summary.plate_normal_stddev_rad * 180.0 / M_PI, plate.thickness_m * 1e3,
        summary.plate_thickness_stddev_m * 1e3, plate.refractive_index);
  }
  return text;
}

}  // namespace footscan
