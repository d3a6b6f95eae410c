// Readable and JSON summaries of a rig and of projecting a point into one of its cameras, as
// `footscan rig check` and `footscan rig project` print them (the CLI is a thin layer over
// these, so tests can check the output without running the command).
#pragma once

#include "calib/rig.h"

#include <nlohmann/json.hpp>

#include <string>

namespace footscan {

// `footscan rig check`: the rig's cameras (id, name, role, pod, size, focal length, centre,
// viewing direction), the plate and the trigger.
nlohmann::json RigCheckJson(const Rig& rig, const std::string& file);
std::string RigCheckText(const Rig& rig, const std::string& file);

// Where a world point lands in one camera of a rig.
struct PointProjection {
  camera_id_t camera_id = 0;
  std::string camera_name;
  bool through_glass = false;  // the camera is below the plate (refractive projection)
  ProjectionStatus status = ProjectionStatus::kOk;
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // valid if status == kOk
  bool in_image = false;                            // the pixel lies on the sensor
  Eigen::Vector3d glass_crossing_in_world =
      Eigen::Vector3d::Zero();  // top surface, if through glass

  bool visible() const { return status == ProjectionStatus::kOk && in_image; }
};

// Throws NotFound for an unknown camera id.
PointProjection ProjectPoint(const Rig& rig, camera_id_t camera_id,
                             const Eigen::Vector3d& point_in_world);
nlohmann::json PointProjectionJson(const PointProjection& projection);
std::string PointProjectionText(const PointProjection& projection);

}  // namespace footscan
