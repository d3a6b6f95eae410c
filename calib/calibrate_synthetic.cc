#include "calib/calibrate_synthetic.h"

#include <cmath>
#include <optional>
#include <random>

#include "calib/plate_crossing.h"
#include "core/error.h"
#include "core/options.h"

namespace footscan {
namespace {

constexpr double kDegree = M_PI / 180.0;

// A held board centred at `center` whose board z axis is `z_axis` (unit), turned by `spin`
// about it.
Rigid3d HeldBoardPose(const BoardDefinition& board, const Eigen::Vector3d& center,
                      const Eigen::Vector3d& z_axis, double spin) {
  const Eigen::Quaterniond align = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), z_axis);
  const Eigen::Quaterniond rotation =
      align * Eigen::Quaterniond(Eigen::AngleAxisd(spin, Eigen::Vector3d::UnitZ()));
  const Eigen::Vector3d pattern_center(board.PatternWidth() / 2, board.PatternHeight() / 2,
                                       board.Thickness() / 2);
  return Rigid3d(rotation, center - rotation * pattern_center);
}

// A random unit vector within `max_angle` of `axis`.
Eigen::Vector3d Perturb(const Eigen::Vector3d& axis, double max_angle, std::mt19937_64& random) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Eigen::Vector3d other = std::abs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d tilt_axis =
      Eigen::AngleAxisd(unit(random) * 2 * M_PI, axis) * axis.cross(other).normalized();
  return Eigen::AngleAxisd(unit(random) * max_angle, tilt_axis) * axis;
}

// Whether a camera at `center` sees `face` of the board at `world_from_board` obliquely enough.
bool FacesCamera(const Rigid3d& world_from_board, BoardFace face, const Eigen::Vector3d& center,
                 double thickness, double max_view_angle_rad) {
  // The front face is seen from board z < 0, the back face (at z = thickness) from z > t.
  const Eigen::Vector3d outward_in_board =
      Eigen::Vector3d(0.0, 0.0, face == BoardFace::kFront ? -1.0 : 1.0);
  const Eigen::Vector3d on_face(0.0, 0.0, face == BoardFace::kFront ? 0.0 : thickness);
  const Eigen::Vector3d outward = world_from_board.rotation * outward_in_board;
  const Eigen::Vector3d to_camera = (center - world_from_board * on_face).normalized();
  return outward.dot(to_camera) > std::cos(max_view_angle_rad);
}


// The corners of both faces of a board at `pose`, in the world.
std::vector<Eigen::Vector3d> OutlineInWorld(const BoardDefinition& board, const Rigid3d& pose) {
  std::vector<Eigen::Vector3d> outline;
  for (double x : {0.0, board.PatternWidth()}) {
    for (double y : {0.0, board.PatternHeight()}) {
      for (double z : {0.0, board.Thickness()}) outline.push_back(pose * Eigen::Vector3d(x, y, z));
    }
  }
  return outline;
}

// A board held above the glass, facing a camera chosen at random (the front face to a camera
// above, the back face to one below) within max_tilt_deg, so that every camera gets
// well-conditioned views; nullopt if a corner comes too close to the glass.
std::optional<Rigid3d> HeldPose(const Rig& truth, const BoardDefinition& board,
                                const SyntheticCalibrationOptions& options, std::mt19937_64& random) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const RigCamera& target = truth.cameras[random() % truth.cameras.size()];
  Eigen::Vector3d center((2 * unit(random) - 1) * options.half_range_x_m,
                         (2 * unit(random) - 1) * options.half_range_y_m,
                         options.min_height_m + unit(random) * (options.max_height_m - options.min_height_m));
  if (target.role == CameraRole::kAbove && unit(random) < options.fill_fraction) {
    // On the ray of a random pixel, so that the board lands anywhere in the image.
    const Eigen::Vector2d pixel(unit(random) * (target.width - 1), unit(random) * (target.height - 1));
    const std::optional<Eigen::Vector3d> ray = target.Pinhole().UnprojectToCam(pixel);
    if (!ray) return std::nullopt;
    const double distance = options.fill_min_distance_m +
                            unit(random) * (options.fill_max_distance_m - options.fill_min_distance_m);
    center = target.cam_from_world.Inverse() * (distance * ray->normalized());
  }
  const Eigen::Vector3d to_camera = (target.center_in_world() - center).normalized();
  const Eigen::Vector3d z_axis = target.role == CameraRole::kAbove ? -to_camera : to_camera;
  const Rigid3d pose = HeldBoardPose(board, center, Perturb(z_axis, options.max_tilt_deg * kDegree, random),
                                     unit(random) * 2 * M_PI);
  for (const Eigen::Vector3d& corner : OutlineInWorld(board, pose)) {
    if (corner.z() <= options.min_height_m) return std::nullopt;
  }
  return pose;
}

// A board held under the glass, front face up, its normal halfway between the vertical and a
// camera above chosen at random (so that both it and the cameras below see a face), tilted at
// random by up to below_max_tilt_deg; nullopt if a corner comes too close to the glass.
std::optional<Rigid3d> BelowGlassPose(const Rig& truth, const BoardDefinition& board,
                                      const SyntheticCalibrationOptions& options,
                                      std::mt19937_64& random) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<const RigCamera*> above;
  for (const RigCamera& camera : truth.cameras) {
    if (camera.role == CameraRole::kAbove) above.push_back(&camera);
  }
  if (above.empty()) return std::nullopt;
  const double bottom = truth.plate->offset_m - truth.plate->thickness_m;
  const Eigen::Vector3d center((2 * unit(random) - 1) * options.half_range_x_m,
                               (2 * unit(random) - 1) * options.half_range_y_m,
                               bottom - options.below_min_gap_m -
                                   unit(random) * (options.below_max_depth_m - options.below_min_gap_m));
  const RigCamera& target = *above[random() % above.size()];
  const Eigen::Vector3d up = ((target.center_in_world() - center).normalized() + Eigen::Vector3d::UnitZ()).normalized();
  const Rigid3d pose = HeldBoardPose(board, center, Perturb(-up, options.below_max_tilt_deg * kDegree, random),
                                     unit(random) * 2 * M_PI);
  for (const Eigen::Vector3d& corner : OutlineInWorld(board, pose)) {
    if (corner.z() >= bottom - options.below_min_gap_m) return std::nullopt;
  }
  return pose;
}

// Whether the line from a camera above to a point under the glass meets the top surface
// `margin` inside the plate's extent (the refracted ray enters within millimetres of it).
bool EntersGlass(const GlassPlate& plate, const Eigen::Vector3d& camera, const Eigen::Vector3d& point,
                 double margin) {
  const double s = (camera.z() - plate.offset_m) / (camera.z() - point.z());
  const Eigen::Vector3d entry = camera + s * (point - camera);
  return std::abs(entry.x()) <= 0.5 * plate.size_x_m - margin &&
         std::abs(entry.y()) <= 0.5 * plate.size_y_m - margin;
}

}  // namespace

void SyntheticCalibrationOptions::Check() const {
  OptionChecker check("SyntheticCalibrationOptions");
  check.GreaterEqual("num_poses", num_poses, 1);
  check.GreaterEqual("noise_px", noise_px, 0.0);
  check.InRange("max_tilt_deg", max_tilt_deg, 0.0, 80.0);
  check.InRange("max_view_angle_deg", max_view_angle_deg, 1.0, 89.0);
  check.Greater("min_height_m", min_height_m, 0.0);
  check.Greater("max_height_m", max_height_m, min_height_m);
  check.InRange("fill_fraction", fill_fraction, 0.0, 1.0);
  check.Greater("fill_min_distance_m", fill_min_distance_m, 0.0);
  check.Greater("fill_max_distance_m", fill_max_distance_m, fill_min_distance_m);
  check.InRange("below_fraction", below_fraction, 0.0, 0.95);
  check.Greater("below_min_gap_m", below_min_gap_m, 0.0);
  check.Greater("below_max_depth_m", below_max_depth_m, below_min_gap_m);
  check.InRange("below_max_tilt_deg", below_max_tilt_deg, 0.0, 80.0);
  check.GreaterEqual("glass_margin_m", glass_margin_m, 0.0);
  check.GreaterEqual("min_corners", min_corners, 4);
  check.GreaterEqual("margin_px", margin_px, 0.0);
}

BoardDefinition LabCalibrationBoard() {
  BoardDefinition board;
  board.id = "lab-charuco-9x7-25mm-double";
  board.type = BoardType::kCharuco;
  board.squares_x = 9;
  board.squares_y = 7;
  board.square_size_m = 0.025;
  board.marker_size_m = 0.018;
  board.dictionary = "DICT_5X5_100";
  board.double_sided = DoubleSidedOptions{0.005, -1};
  return board;
}

SyntheticCalibration MakeSyntheticCalibration(const Rig& truth, const BoardDefinition& board,
                                              const SyntheticCalibrationOptions& options,
                                              double plate_thickness_error_m) {
  truth.Check();
  board.Check();
  options.Check();
  std::mt19937_64 random(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, options.noise_px);
  SyntheticCalibration result;
  result.world_from_board.push_back(BoardLyingOnGlass(board, Eigen::Vector2d::Zero(), 0.0));
  while (static_cast<int>(result.world_from_board.size()) < options.num_poses) {
    const bool below = truth.plate && unit(random) < options.below_fraction;
    const std::optional<Rigid3d> pose =
        below ? BelowGlassPose(truth, board, options, random) : HeldPose(truth, board, options, random);
    if (pose) result.world_from_board.push_back(*pose);
  }
  CalibrationData& data = result.data;
  data.board = board;
  data.num_frames = options.num_poses;
  data.plate = truth.plate;
  if (data.plate) {
    data.plate->normal = Eigen::Vector3d::UnitZ();
    data.plate->thickness_m += plate_thickness_error_m;
  }
  std::vector<BoardFace> faces = {BoardFace::kFront};
  if (board.double_sided) faces.push_back(BoardFace::kBack);
  double noise_sum2 = 0.0;
  int noise_count = 0;
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    const RigCamera& camera = truth.cameras[c];
    const PinholeCamera pinhole = camera.Pinhole();
    RigCamera start = camera;
    start.intrinsics = BrownConradyIntrinsics{};
    start.cam_from_world = Rigid3d::Identity();
    data.cameras.push_back(start);
    for (int f = 0; f < options.num_poses; ++f) {
      const Rigid3d& world_from_board = result.world_from_board[f];
      for (BoardFace face : faces) {
        if (!FacesCamera(world_from_board, face, camera.center_in_world(), board.Thickness(),
                         options.max_view_angle_deg * kDegree)) {
          continue;
        }
        const std::vector<Eigen::Vector3d> corners = BoardCornerPositions(board, face);
        CalibrationView view{static_cast<int>(c), f, BoardDetection{face, {}, {}}};
        double view_sum2 = 0.0;
        for (size_t i = 0; i < corners.size(); ++i) {
          const Eigen::Vector3d point = world_from_board * corners[i];
          const ProjectionResult projected =
              ProjectAcrossPlate(camera, truth.plate ? &*truth.plate : nullptr, point);
          if (!projected.ok() || !pinhole.InImage(projected.pixel, options.margin_px)) continue;
          if (camera.role == CameraRole::kAbove && truth.plate &&
              BelowGlassMiddle(*truth.plate, point) &&
              !EntersGlass(*truth.plate, camera.center_in_world(), point, options.glass_margin_m)) {
            continue;
          }
          const Eigen::Vector2d offset(noise(random), noise(random));
          view_sum2 += offset.squaredNorm();
          view.detection.corner_ids.push_back(static_cast<int>(i));
          view.detection.pixels.push_back(projected.pixel + offset);
        }
        if (static_cast<int>(view.detection.size()) >= options.min_corners) {
          noise_sum2 += view_sum2;
          noise_count += static_cast<int>(view.detection.size());
          data.views.push_back(std::move(view));
        }
      }
    }
  }
  result.measured_noise_rms_px = noise_count > 0 ? std::sqrt(noise_sum2 / noise_count) : 0.0;
  return result;
}

}  // namespace footscan
