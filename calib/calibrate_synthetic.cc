#include "calib/calibrate_synthetic.h"

#include <cmath>
#include <random>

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

}  // namespace

void SyntheticCalibrationOptions::Check() const {
  OptionChecker check("SyntheticCalibrationOptions");
  check.GreaterEqual("num_poses", num_poses, 1);
  check.GreaterEqual("noise_px", noise_px, 0.0);
  check.InRange("max_tilt_deg", max_tilt_deg, 0.0, 80.0);
  check.InRange("max_view_angle_deg", max_view_angle_deg, 1.0, 89.0);
  check.Greater("min_height_m", min_height_m, 0.0);
  check.Greater("max_height_m", max_height_m, min_height_m);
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
    const Eigen::Vector3d center((2 * unit(random) - 1) * options.half_range_x_m,
                                 (2 * unit(random) - 1) * options.half_range_y_m,
                                 options.min_height_m + unit(random) * (options.max_height_m - options.min_height_m));
    // Face a camera chosen at random (the front face to a camera above, the back face to one
    // below), within max_tilt_deg, so that every camera gets well-conditioned views.
    const RigCamera& target = truth.cameras[random() % truth.cameras.size()];
    const Eigen::Vector3d to_camera = (target.center_in_world() - center).normalized();
    const Eigen::Vector3d z_axis = target.role == CameraRole::kAbove ? -to_camera : to_camera;
    const Rigid3d pose = HeldBoardPose(board, center, Perturb(z_axis, options.max_tilt_deg * kDegree, random),
                                       unit(random) * 2 * M_PI);
    bool above_glass = true;
    for (const Eigen::Vector3d& corner : {Eigen::Vector3d(0, 0, 0),
                                          Eigen::Vector3d(board.PatternWidth(), 0, 0),
                                          Eigen::Vector3d(0, board.PatternHeight(), 0),
                                          Eigen::Vector3d(board.PatternWidth(), board.PatternHeight(), 0)}) {
      for (double z : {0.0, board.Thickness()}) {
        above_glass = above_glass && (pose * (corner + Eigen::Vector3d(0, 0, z))).z() > options.min_height_m;
      }
    }
    if (above_glass) result.world_from_board.push_back(pose);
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
          const ProjectionResult projected = truth.Project(camera.id, world_from_board * corners[i]);
          if (!projected.ok() || !pinhole.InImage(projected.pixel, options.margin_px)) continue;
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
