#include "calib/plate_crossing.h"

#include <array>

#include "core/error.h"

namespace footscan {

bool BelowGlassMiddle(const GlassPlate& plate, const Eigen::Vector3d& point_in_world) {
  return plate.normal.normalized().dot(point_in_world) < plate.offset_m - 0.5 * plate.thickness_m;
}

ProjectionResult ProjectAcrossPlate(const RigCamera& camera, const GlassPlate* plate,
                                    const Eigen::Vector3d& point_in_world) {
  const bool point_below = plate != nullptr && BelowGlassMiddle(*plate, point_in_world);
  const PlateCrossing crossing = CrossingFor(camera.role, point_below);
  const std::array<double, kPinholeNumParams> intrinsics = camera.intrinsics.ToArray();
  const double* q = camera.cam_from_world.rotation.coeffs().data();
  const double* t = camera.cam_from_world.translation.data();
  ProjectionResult result;
  if (crossing == PlateCrossing::kNone) {
    if (!PinholeProject(intrinsics.data(), q, t, point_in_world.data(), result.pixel.data())) {
      result.status = ProjectionStatus::kBehindCamera;
    }
    return result;
  }
  if (plate == nullptr) throw FailedPrecondition("ProjectAcrossPlate: a camera below the glass needs a plate");
  std::array<double, kPlateNumParams> parameters = plate->ToArray();
  if (crossing == PlateCrossing::kDownward) {
    const std::array<double, kPlateNumParams> upright = parameters;
    FlippedPlate(upright.data(), parameters.data());
  }
  result.status = RefractiveProject(intrinsics.data(), q, t, parameters.data(),
                                    plate->refractive_index, point_in_world.data(),
                                    result.pixel.data());
  return result;
}

}  // namespace footscan
