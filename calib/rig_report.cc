#include "calib/rig_report.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

namespace footscan {

namespace {

Eigen::Vector3d ViewingDirection(const RigCamera& camera) {
  return camera.cam_from_world.rotation.inverse() * Eigen::Vector3d::UnitZ();
}

nlohmann::json Array3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// Millimetres for display, without "-0.00" from rounding noise.
Eigen::Vector3d DisplayMm(const Eigen::Vector3d& v_m) {
  Eigen::Vector3d mm = v_m * 1e3;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(mm[i]) < 5e-4) mm[i] = 0.0;
  }
  return mm;
}

}  // namespace

nlohmann::json RigCheckJson(const Rig& rig, const std::string& file) {
  nlohmann::json json;
  json["file"] = file;
  json["valid"] = !rig.FindProblem().has_value();
  json["name"] = rig.name;
  json["num_cameras"] = rig.cameras.size();
  json["trigger"] = {{"name", rig.trigger.name}, {"frame_rate_hz", rig.trigger.frame_rate_hz}};
  if (rig.plate) {
    json["plate"] = {{"normal", Array3(rig.plate->normal)},
                     {"offset_m", rig.plate->offset_m},
                     {"thickness_m", rig.plate->thickness_m},
                     {"refractive_index", rig.plate->refractive_index},
                     {"size_m", {rig.plate->size_x_m, rig.plate->size_y_m}}};
  } else {
    json["plate"] = nullptr;
  }
  json["cameras"] = nlohmann::json::array();
  for (const RigCamera& camera : rig.cameras) {
    json["cameras"].push_back({{"id", camera.id},
                               {"name", camera.name},
                               {"role", CameraRoleName(camera.role)},
                               {"pod", camera.pod},
                               {"image_size", {camera.width, camera.height}},
                               {"fx", camera.intrinsics.fx},
                               {"fy", camera.intrinsics.fy},
                               {"center_in_world_m", Array3(camera.center_in_world())},
                               {"viewing_direction_in_world", Array3(ViewingDirection(camera))}});
  }
  return json;
}

std::string RigCheckText(const Rig& rig, const std::string& file) {
  std::string text =
      fmt::format("{}: rig \"{}\" is valid: {} cameras, trigger \"{}\" at {} fps\n", file, rig.name,
                  rig.cameras.size(), rig.trigger.name, rig.trigger.frame_rate_hz);
  if (rig.plate) {
    const GlassPlate& p = *rig.plate;
    text += fmt::format(
        "plate: {:.0f} x {:.0f} mm, {:.1f} mm thick, index {:.3f}, top at {:.1f} mm along normal "
        "[{:.4f}, {:.4f}, {:.4f}]\n",
        p.size_x_m * 1e3, p.size_y_m * 1e3, p.thickness_m * 1e3, p.refractive_index,
        p.offset_m * 1e3, p.normal.x(), p.normal.y(), p.normal.z());
  } else {
    text += "plate: none\n";
  }
  text += fmt::format("{:>4}  {:<20} {:<6} {:<16} {:>10} {:>8}  {:<28} {}\n", "id", "name", "role",
                      "pod", "size px", "fx px", "centre (mm)", "looks along");
  for (const RigCamera& camera : rig.cameras) {
    const Eigen::Vector3d c = DisplayMm(camera.center_in_world());
    const Eigen::Vector3d d = ViewingDirection(camera);
    text += fmt::format(
        "{:>4}  {:<20} {:<6} {:<16} {:>10} {:>8.1f}  {:<28} [{:+.3f}, {:+.3f}, {:+.3f}]\n",
        camera.id, camera.name, CameraRoleName(camera.role), camera.pod.empty() ? "-" : camera.pod,
        fmt::format("{}x{}", camera.width, camera.height), camera.intrinsics.fx,
        fmt::format("[{:.1f}, {:.1f}, {:.1f}]", c.x(), c.y(), c.z()), d.x(), d.y(), d.z());
  }
  return text;
}

PointProjection ProjectPoint(const Rig& rig, camera_id_t camera_id,
                             const Eigen::Vector3d& point_in_world) {
  const RigCamera& camera = rig.Camera(camera_id);
  PointProjection projection;
  projection.camera_id = camera.id;
  projection.camera_name = camera.name;
  projection.through_glass = camera.role == CameraRole::kBelow;
  projection.point_in_world = point_in_world;
  const ProjectionResult result = rig.Project(camera_id, point_in_world);
  projection.status = result.status;
  if (!result.ok()) return projection;
  projection.pixel = result.pixel;
  const PinholeCamera pinhole = camera.Pinhole();
  projection.in_image = pinhole.InImage(result.pixel);
  if (projection.through_glass) {
    const RefractiveCamera refractive(pinhole, camera.cam_from_world, *rig.plate);
    if (const std::optional<WorldRay> ray = refractive.Unproject(result.pixel)) {
      projection.glass_crossing_in_world = ray->origin;
    }
  }
  return projection;
}

nlohmann::json PointProjectionJson(const PointProjection& p) {
  nlohmann::json json = {{"camera_id", p.camera_id},
                         {"camera_name", p.camera_name},
                         {"point_in_world_m", Array3(p.point_in_world)},
                         {"through_glass", p.through_glass},
                         {"status", ProjectionStatusName(p.status)},
                         {"visible", p.visible()}};
  if (p.status == ProjectionStatus::kOk) {
    json["pixel"] = {p.pixel.x(), p.pixel.y()};
    json["in_image"] = p.in_image;
    if (p.through_glass) json["glass_crossing_in_world_m"] = Array3(p.glass_crossing_in_world);
  } else {
    json["reason"] = ProjectionStatusMessage(p.status);
  }
  return json;
}

std::string PointProjectionText(const PointProjection& p) {
  const std::string point = fmt::format("({:.4f}, {:.4f}, {:.4f}) m", p.point_in_world.x(),
                                        p.point_in_world.y(), p.point_in_world.z());
  const std::string camera = fmt::format("camera {} ({})", p.camera_id, p.camera_name);
  if (p.status != ProjectionStatus::kOk) {
    return fmt::format("point {} is not visible in {}: {}\n", point, camera,
                       ProjectionStatusMessage(p.status));
  }
  std::string text = fmt::format("point {} -> pixel ({:.3f}, {:.3f}) in {}{}\n", point, p.pixel.x(),
                                 p.pixel.y(), camera, p.through_glass ? ", through the glass" : "");
  if (p.through_glass) {
    const Eigen::Vector3d c = DisplayMm(p.glass_crossing_in_world);
    text += fmt::format("  the ray leaves the glass top surface at ({:.2f}, {:.2f}, {:.2f}) mm\n",
                        c.x(), c.y(), c.z());
  }
  if (!p.in_image) {
    text +=
        "  not visible: the pixel lies outside the image (pixel centres at integers, the "
        "sensor spans [-0.5, width - 0.5] x [-0.5, height - 0.5])\n";
  }
  return text;
}

}  // namespace footscan
