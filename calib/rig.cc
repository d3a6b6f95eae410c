#include "calib/rig.h"

#include "core/error.h"

#include <fmt/format.h>

#include <cmath>
#include <set>

namespace footscan {

std::string_view CameraRoleName(CameraRole role) {
  return role == CameraRole::kAbove ? "above" : "below";
}

std::optional<CameraRole> ParseCameraRole(std::string_view name) {
  if (name == "above") return CameraRole::kAbove;
  if (name == "below") return CameraRole::kBelow;
  return std::nullopt;
}

namespace {

std::optional<RigProblem> FindPlateProblem(const GlassPlate& plate) {
  const double norm = plate.normal.norm();
  if (!(std::abs(norm - 1.0) <= 1e-6)) {
    return RigProblem{"/plate/normal",
                      fmt::format("must be a unit vector (norm 1 +- 1e-6), got norm {}", norm)};
  }
  if (!std::isfinite(plate.offset_m)) return RigProblem{"/plate/offset_m", "must be finite"};
  if (!(plate.thickness_m > 0.0)) {
    return RigProblem{"/plate/thickness_m", fmt::format("must be > 0, got {}", plate.thickness_m)};
  }
  if (!(plate.refractive_index > 1.0)) {
    return RigProblem{
        "/plate/refractive_index",
        fmt::format("must be > 1 (glass is about 1.52), got {}", plate.refractive_index)};
  }
  if (!(plate.size_x_m > 0.0) || !(plate.size_y_m > 0.0)) {
    return RigProblem{"/plate/size_m", fmt::format("must be two numbers > 0, got [{}, {}]",
                                                   plate.size_x_m, plate.size_y_m)};
  }
  return std::nullopt;
}

std::optional<RigProblem> FindIntrinsicsProblem(const RigCamera& camera, const std::string& path) {
  const BrownConradyIntrinsics& in = camera.intrinsics;
  if (camera.model != kPinholeBrownConradyModel) {
    return RigProblem{path + "/model", fmt::format("must be \"{}\", got \"{}\"",
                                                   kPinholeBrownConradyModel, camera.model)};
  }
  if (!(camera.width > 0) || !(camera.height > 0)) {
    return RigProblem{path + "/image_size", fmt::format("must be two integers > 0, got [{}, {}]",
                                                        camera.width, camera.height)};
  }
  if (!(in.fx > 0.0))
    return RigProblem{path + "/intrinsics/fx", fmt::format("must be > 0, got {}", in.fx)};
  if (!(in.fy > 0.0))
    return RigProblem{path + "/intrinsics/fy", fmt::format("must be > 0, got {}", in.fy)};
  if (!(in.cx >= -0.5 && in.cx <= camera.width - 0.5)) {
    return RigProblem{
        path + "/intrinsics/cx",
        fmt::format("must lie in the image, [-0.5, {}], got {}", camera.width - 0.5, in.cx)};
  }
  if (!(in.cy >= -0.5 && in.cy <= camera.height - 0.5)) {
    return RigProblem{
        path + "/intrinsics/cy",
        fmt::format("must lie in the image, [-0.5, {}], got {}", camera.height - 0.5, in.cy)};
  }
  const std::array<double, kPinholeNumParams> params = in.ToArray();
  const char* names[] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
  for (int i = 4; i < kPinholeNumParams; ++i) {
    if (!std::isfinite(params[i])) {
      return RigProblem{path + "/intrinsics/" + names[i], "must be a finite number"};
    }
  }
  return std::nullopt;
}

std::optional<RigProblem> FindPlacementProblem(const RigCamera& camera, const std::string& path,
                                               const std::optional<GlassPlate>& plate) {
  const double q_norm = camera.cam_from_world.rotation.norm();
  if (!(std::abs(q_norm - 1.0) <= 1e-6)) {
    return RigProblem{path + "/cam_from_world/rotation_xyzw",
                      fmt::format("must be a unit quaternion, got norm {}", q_norm)};
  }
  if (!camera.cam_from_world.translation.allFinite()) {
    return RigProblem{path + "/cam_from_world/translation_m", "must be finite"};
  }
  if (!plate) {
    if (camera.role == CameraRole::kBelow) {
      return RigProblem{path + "/role",
                        "is \"below\" but the rig has no \"plate\": a camera under the glass needs "
                        "the plate to project through it (add a \"plate\" object)"};
    }
    return std::nullopt;
  }
  const double height = plate->normal.dot(camera.center_in_world()) - plate->offset_m;
  if (camera.role == CameraRole::kBelow && !(height < -plate->thickness_m)) {
    return RigProblem{path + "/cam_from_world",
                      fmt::format("puts a \"below\" camera {:.4f} m from the glass top surface; it "
                                  "must be below the bottom surface (< {:.4f} m)",
                                  height, -plate->thickness_m)};
  }
  if (camera.role == CameraRole::kAbove && !(height > 0.0)) {
    return RigProblem{
        path + "/cam_from_world",
        fmt::format("puts an \"above\" camera {:.4f} m from the glass top surface; it "
                    "must be above it (> 0)",
                    height)};
  }
  return std::nullopt;
}

}  // namespace

std::optional<RigProblem> Rig::FindProblem() const {
  if (cameras.empty()) return RigProblem{"/cameras", "must list at least one camera"};
  if (!(trigger.frame_rate_hz > 0.0)) {
    return RigProblem{"/trigger/frame_rate_hz",
                      fmt::format("must be > 0, got {}", trigger.frame_rate_hz)};
  }
  if (plate) {
    if (auto problem = FindPlateProblem(*plate)) return problem;
  }
  std::set<camera_id_t> ids;
  std::set<std::string> names;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const RigCamera& camera = cameras[i];
    const std::string path = fmt::format("/cameras/{}", i);
    if (camera.id == kInvalidId<camera_id_t>) {
      return RigProblem{path + "/id", fmt::format("must be < {}", kInvalidId<camera_id_t>)};
    }
    if (!ids.insert(camera.id).second) {
      return RigProblem{path + "/id", fmt::format("duplicate camera id {}", camera.id)};
    }
    if (camera.name.empty()) return RigProblem{path + "/name", "must not be empty"};
    if (!names.insert(camera.name).second) {
      return RigProblem{path + "/name", fmt::format("duplicate camera name \"{}\"", camera.name)};
    }
    if (auto problem = FindIntrinsicsProblem(camera, path)) return problem;
    if (auto problem = FindPlacementProblem(camera, path, plate)) return problem;
  }
  return std::nullopt;
}

void Rig::Check() const {
  if (auto problem = FindProblem()) {
    throw InvalidArgument(
        fmt::format("Rig \"{}\": {}: {}", name, problem->field, problem->expectation));
  }
}

const RigCamera& Rig::Camera(camera_id_t id) const {
  for (const RigCamera& camera : cameras) {
    if (camera.id == id) return camera;
  }
  std::string known;
  for (const RigCamera& camera : cameras)
    known += (known.empty() ? "" : ", ") + std::to_string(camera.id);
  throw NotFound(fmt::format("rig \"{}\" has no camera with id {} (its ids: {})", name, id, known));
}

ProjectionResult Rig::Project(camera_id_t id, const Eigen::Vector3d& point_in_world) const {
  const RigCamera& camera = Camera(id);
  const std::array<double, kPinholeNumParams> params = camera.intrinsics.ToArray();
  ProjectionResult result;
  if (plate && plate->normal.dot(point_in_world) - plate->offset_m < -1e-9) {
    result.status = ProjectionStatus::kPointBelowGlassTop;
    return result;
  }
  if (camera.role == CameraRole::kAbove) {
    if (!PinholeProject(params.data(), camera.cam_from_world.rotation.coeffs().data(),
                        camera.cam_from_world.translation.data(), point_in_world.data(),
                        result.pixel.data())) {
      result.status = ProjectionStatus::kBehindCamera;
    }
    return result;
  }
  if (!plate) throw FailedPrecondition("Rig::Project: a camera below the glass needs a plate");
  const std::array<double, kPlateNumParams> plate_params = plate->ToArray();
  result.status =
      RefractiveProject(params.data(), camera.cam_from_world.rotation.coeffs().data(),
                        camera.cam_from_world.translation.data(), plate_params.data(),
                        plate->refractive_index, point_in_world.data(), result.pixel.data());
  return result;
}

}  // namespace footscan
