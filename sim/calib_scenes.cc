#include "sim/calib_scenes.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <set>

#include "calib/plate_crossing.h"
#include "core/error.h"
#include "core/options.h"

namespace footscan {

BoardDefinition CalibSceneOptions::DefaultMovingBoard() {
  BoardDefinition board;
  board.id = "charuco-9x7-20mm-double";
  board.type = BoardType::kCharuco;
  board.squares_x = 9;
  board.squares_y = 7;
  board.square_size_m = 0.020;
  board.marker_size_m = 0.015;
  board.dictionary = "DICT_5X5_100";
  board.margin_m = 0.008;
  board.double_sided = DoubleSidedOptions{0.005, -1};
  return board;
}

BoardDefinition CalibSceneOptions::DefaultGlassBoard() { return DefaultMovingBoard(); }

void CalibSceneOptions::Check() const {
  moving_board.Check();
  glass_board.Check();
  OptionChecker check("CalibSceneOptions");
  check.GreaterEqual("moving_poses", moving_poses, 0);
  check.Greater("min_height_m", min_height_m, 0.0);
  check.Greater("max_height_m", max_height_m, min_height_m);
  check.GreaterEqual("volume_half_x_m", volume_half_x_m, 0.0);
  check.GreaterEqual("volume_half_y_m", volume_half_y_m, 0.0);
  check.InRange("max_tilt_rad", max_tilt_rad, 0.0, 1.2);
  check.GreaterEqual("image_margin_px", image_margin_px, 0.0);
  check.GreaterEqual("max_attempts", max_attempts, 1);
  check.InRange("below_fraction", below_fraction, 0.0, 0.9);
  check.Greater("below_min_gap_m", below_min_gap_m, 0.0);
  check.Greater("below_max_depth_m", below_max_depth_m, below_min_gap_m);
  check.InRange("below_max_tilt_rad", below_max_tilt_rad, 0.0, 1.2);
  check.GreaterEqual("glass_margin_m", glass_margin_m, 0.0);
  check.InRange("edge_fraction", edge_fraction, 0.0, 1.0);
  check.Greater("edge_min_distance_m", edge_min_distance_m, 0.0);
  check.Greater("edge_max_distance_m", edge_max_distance_m, edge_min_distance_m);
  check.InRange("edge_min_tilt_rad", edge_min_tilt_rad, 0.0, 1.2);
  check.InRange("edge_max_tilt_rad", edge_max_tilt_rad, edge_min_tilt_rad, 1.2);
  check.InRange("edge_min_inset", edge_min_inset, 0.0, 0.5);
  check.InRange("edge_max_inset", edge_max_inset, edge_min_inset, 0.5);
  check.That("edge_min_visible", edge_min_visible, edge_min_visible > 0.0 && edge_min_visible <= 1.0,
             "must be in (0, 1]");
  check.That("moving_board", moving_board.id,
             below_fraction == 0.0 || moving_board.double_sided.has_value(),
             "must be double-sided to be held under the glass (below_fraction > 0)");
  check.That("glass_board", glass_board.id, !glass_poses || glass_board.double_sided.has_value(),
             "must be double-sided to be seen from above and below");
  check.That("glass_board", glass_board.id,
             glass_board.id != moving_board.id || glass_board == moving_board,
             "must have another id than moving_board, or be the same board");
}

const BoardDefinition& CalibScene::Board(const std::string& id) const {
  for (const BoardDefinition& board : boards) {
    if (board.id == id) return board;
  }
  throw NotFound(fmt::format("CalibScene: no board \"{}\"", id));
}

int CalibScene::FullViews(camera_id_t camera) const {
  return static_cast<int>(std::count_if(sightings.begin(), sightings.end(),
                                        [&](const BoardSighting& s) { return s.camera == camera; }));
}

bool EntersGlassTop(const GlassPlate& plate, const Eigen::Vector3d& camera,
                    const Eigen::Vector3d& point, double margin_m) {
  // The straight line meets the top within millimetres of the refracted ray (the slab only
  // shifts the ray sideways below the top surface).
  const double s = (camera.z() - plate.offset_m) / (camera.z() - point.z());
  const Eigen::Vector3d entry = camera + s * (point - camera);
  return std::abs(entry.x()) <= 0.5 * plate.size_x_m - margin_m &&
         std::abs(entry.y()) <= 0.5 * plate.size_y_m - margin_m;
}

int CornersInView(const Rig& rig, const RigCamera& camera, const BoardDefinition& board,
                  BoardFace face, const Rigid3d& world_from_board, double margin_px,
                  std::vector<Eigen::Vector2d>* pixels, std::vector<int>* corner_ids) {
  if (face == BoardFace::kBack && !board.double_sided) return 0;
  // The viewers of the front face are on board -z, those of the back face on +z.
  const Eigen::Vector3d outward =
      world_from_board.rotation * Eigen::Vector3d(0, 0, face == BoardFace::kFront ? -1.0 : 1.0);
  const Eigen::Vector3d on_face =
      world_from_board * Eigen::Vector3d(0, 0, face == BoardFace::kFront ? 0.0 : board.Thickness());
  if (!((camera.center_in_world() - on_face).dot(outward) > 0.0)) return 0;
  const PinholeCamera pinhole = camera.Pinhole();
  const GlassPlate* plate = rig.plate ? &*rig.plate : nullptr;
  int count = 0;
  const std::vector<Eigen::Vector3d> corners = BoardCornerPositions(board, face);
  for (size_t i = 0; i < corners.size(); ++i) {
    const Eigen::Vector3d point = world_from_board * corners[i];
    const ProjectionResult projection = ProjectAcrossPlate(camera, plate, point);
    if (!projection.ok() || !pinhole.InImage(projection.pixel, margin_px)) continue;
    if (plate != nullptr && camera.role == CameraRole::kAbove && BelowGlassMiddle(*plate, point) &&
        !EntersGlassTop(*plate, camera.center_in_world(), point, 0.0)) {
      continue;
    }
    ++count;
    if (pixels != nullptr) pixels->push_back(projection.pixel);
    if (corner_ids != nullptr) corner_ids->push_back(static_cast<int>(i));
  }
  return count;
}

bool SeesFullBoard(const Rig& rig, const RigCamera& camera, const BoardDefinition& board,
                   BoardFace face, const Rigid3d& world_from_board, double margin_px) {
  if (face == BoardFace::kBack && !board.double_sided) return false;
  return CornersInView(rig, camera, board, face, world_from_board, margin_px) ==
         board.NumCorners();
}

namespace {

// A rotation whose board -z (the front's viewing side) points along `facing`, turned in plane.
Eigen::Matrix3d FacingRotation(const Eigen::Vector3d& facing, double in_plane_rad) {
  const Eigen::Vector3d z_axis = -facing.normalized();
  Eigen::Vector3d reference = std::abs(z_axis.x()) < 0.9 ? Eigen::Vector3d::UnitX()
                                                         : Eigen::Vector3d::UnitY();
  Eigen::Vector3d x_axis = (reference - reference.dot(z_axis) * z_axis).normalized();
  x_axis = Eigen::AngleAxisd(in_plane_rad, z_axis) * x_axis;
  Eigen::Matrix3d rotation;
  rotation << x_axis, z_axis.cross(x_axis), z_axis;
  return rotation;
}

// The lowest point of the board slab (pattern and margin, both faces) in the world.
double LowestZ(const BoardDefinition& board, const Rigid3d& world_from_board) {
  double lowest = 1e9;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner((i & 1) ? board.PatternWidth() + board.margin_m : -board.margin_m,
                                 (i & 2) ? board.PatternHeight() + board.margin_m : -board.margin_m,
                                 (i & 4) ? board.Thickness() : 0.0);
    lowest = std::min(lowest, (world_from_board * corner).z());
  }
  return lowest;
}

// The board pose with the given rotation whose pattern centre (mid-thickness) is at `center`.
Rigid3d BoardPoseCenteredAt(const BoardDefinition& board, const Eigen::Matrix3d& rotation,
                            const Eigen::Vector3d& center) {
  const Eigen::Vector3d pattern_center(0.5 * board.PatternWidth(), 0.5 * board.PatternHeight(),
                                       0.5 * board.Thickness());
  return Rigid3d(Eigen::Quaterniond(rotation), center - rotation * pattern_center);
}

Rigid3d DrawMovingPose(const RigCamera& camera, const CalibSceneOptions& options,
                       std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const BoardDefinition& board = options.moving_board;
  const Eigen::Vector3d center((2 * unit(rng) - 1) * options.volume_half_x_m,
                               (2 * unit(rng) - 1) * options.volume_half_y_m,
                               options.min_height_m +
                                   unit(rng) * (options.max_height_m - options.min_height_m));
  const Eigen::Vector3d to_camera = (camera.center_in_world() - center).normalized();
  // Tilt away from facing the camera about a random axis perpendicular to it.
  Eigen::Vector3d axis = to_camera.unitOrthogonal();
  axis = Eigen::AngleAxisd(2 * std::numbers::pi * unit(rng), to_camera) * axis;
  const Eigen::Vector3d facing =
      Eigen::AngleAxisd(options.max_tilt_rad * unit(rng), axis) * to_camera;
  const Eigen::Matrix3d rotation = FacingRotation(facing, std::numbers::pi * (2 * unit(rng) - 1));
  return BoardPoseCenteredAt(board, rotation, center);
}

// A pose over image corner `quadrant` of `camera`: the board centre on the (pinhole) ray of a
// pixel edge_min..max_inset of the image size in from that corner, edge_min..max_distance_m
// from a camera above (a camera below: at min_height_m..the middle of the volume above the
// glass), its front face turned towards the camera and tilted away by edge_min..max_tilt_rad.
std::optional<Rigid3d> DrawEdgePose(const RigCamera& camera, int quadrant,
                                    const CalibSceneOptions& options, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto between = [&](double lo, double hi) { return lo + unit(rng) * (hi - lo); };
  const double inset_u = between(options.edge_min_inset, options.edge_max_inset);
  const double inset_v = between(options.edge_min_inset, options.edge_max_inset);
  const Eigen::Vector2d pixel((quadrant & 1 ? 1.0 - inset_u : inset_u) * (camera.width - 1),
                              (quadrant & 2 ? 1.0 - inset_v : inset_v) * (camera.height - 1));
  const std::optional<Eigen::Vector3d> ray_in_cam = camera.Pinhole().UnprojectToCam(pixel);
  if (!ray_in_cam) return std::nullopt;
  const Eigen::Vector3d ray = camera.cam_from_world.rotation.inverse() * ray_in_cam->normalized();
  const Eigen::Vector3d origin = camera.center_in_world();
  double distance = between(options.edge_min_distance_m, options.edge_max_distance_m);
  if (camera.role == CameraRole::kBelow) {
    const double height = between(options.min_height_m,
                                  0.5 * (options.min_height_m + options.max_height_m));
    if (ray.z() <= 1e-3) return std::nullopt;
    distance = (height - origin.z()) / ray.z();
  }
  const Eigen::Vector3d center = origin + distance * ray;
  const Eigen::Vector3d to_camera = -ray;
  Eigen::Vector3d axis = to_camera.unitOrthogonal();
  axis = Eigen::AngleAxisd(2 * std::numbers::pi * unit(rng), to_camera) * axis;
  const Eigen::Vector3d facing =
      Eigen::AngleAxisd(between(options.edge_min_tilt_rad, options.edge_max_tilt_rad), axis) *
      to_camera;
  const Eigen::Matrix3d rotation = FacingRotation(facing, std::numbers::pi * (2 * unit(rng) - 1));
  return BoardPoseCenteredAt(options.moving_board, rotation, center);
}

// Whether enough of the board's front face is in `camera`'s image, with a corner in the third
// of the image at `quadrant` along both axes (the part an edge pose is for).
bool CoversImageCorner(const Rig& rig, const RigCamera& camera, const CalibSceneOptions& options,
                       const Rigid3d& pose, int quadrant) {
  std::vector<Eigen::Vector2d> pixels;
  const int seen = CornersInView(rig, camera, options.moving_board, BoardFace::kFront, pose,
                                 options.image_margin_px, &pixels);
  if (seen < options.edge_min_visible * options.moving_board.NumCorners()) return false;
  return std::any_of(pixels.begin(), pixels.end(), [&](const Eigen::Vector2d& p) {
    const double u = p.x() / camera.width, v = p.y() / camera.height;
    return (quadrant & 1 ? u > 2.0 / 3.0 : u < 1.0 / 3.0) &&
           (quadrant & 2 ? v > 2.0 / 3.0 : v < 1.0 / 3.0);
  });
}

// A board under the glass, front face up, its normal halfway between the vertical and the
// direction to `camera` (above), tilted at random; the cameras below see its back face.
Rigid3d DrawBelowGlassPose(const RigCamera& camera, const GlassPlate& plate,
                           const CalibSceneOptions& options, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const BoardDefinition& board = options.moving_board;
  const double bottom = plate.offset_m - plate.thickness_m;
  const Eigen::Vector3d center(
      (2 * unit(rng) - 1) * options.volume_half_x_m, (2 * unit(rng) - 1) * options.volume_half_y_m,
      bottom - options.below_min_gap_m -
          unit(rng) * (options.below_max_depth_m - options.below_min_gap_m));
  const Eigen::Vector3d up =
      ((camera.center_in_world() - center).normalized() + Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Vector3d axis = up.unitOrthogonal();
  axis = Eigen::AngleAxisd(2 * std::numbers::pi * unit(rng), up) * axis;
  const Eigen::Vector3d facing = Eigen::AngleAxisd(options.below_max_tilt_rad * unit(rng), axis) * up;
  const Eigen::Matrix3d rotation = FacingRotation(facing, std::numbers::pi * (2 * unit(rng) - 1));
  return BoardPoseCenteredAt(board, rotation, center);
}

// The highest point of the board slab in the world.
double HighestZ(const BoardDefinition& board, const Rigid3d& world_from_board) {
  double highest = -1e9;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner((i & 1) ? board.PatternWidth() + board.margin_m : -board.margin_m,
                                 (i & 2) ? board.PatternHeight() + board.margin_m : -board.margin_m,
                                 (i & 4) ? board.Thickness() : 0.0);
    highest = std::max(highest, (world_from_board * corner).z());
  }
  return highest;
}

// Whether item k is one of a regular interleaving with the given share (k = 3, 7, 11, ... for
// a quarter; k = 1, 2, 4, 5, ... for two thirds).
bool InShare(int k, double fraction) {
  return std::floor((k + 1) * fraction + 1e-9) > std::floor(k * fraction + 1e-9);
}

}  // namespace

CalibScene MakeCalibScene(const Rig& rig, const CalibSceneOptions& options) {
  rig.Check();
  options.Check();
  CalibScene scene;
  scene.boards = {options.moving_board};
  if (options.glass_poses && options.glass_board.id != options.moving_board.id) {
    scene.boards.push_back(options.glass_board);
  }
  std::mt19937_64 rng(options.seed * 0x2545F4914F6CDD1Dull + 5);
  std::uniform_real_distribution<double> yaw(-0.3, 0.3);
  const bool has_below = rig.plate && options.below_fraction > 0.0;
  std::vector<const RigCamera*> above;
  for (const RigCamera& camera : rig.cameras) {
    if (camera.role == CameraRole::kAbove) above.push_back(&camera);
  }
  auto add = [&](const std::string& board_id, const Rigid3d& pose, bool on_glass, bool below,
                 camera_id_t aimed_at) {
    scene.poses.push_back({static_cast<int>(scene.poses.size()), board_id, pose, on_glass, below,
                           aimed_at, -1});
  };
  // Frameset 0: the board on the marks (centre, yaw 0), the world frame of the calibration.
  if (options.glass_poses) {
    add(options.glass_board.id, BoardLyingOnGlass(options.glass_board, Eigen::Vector2d::Zero(), 0.0),
        true, false, kInvalidId<camera_id_t>);
  }
  int num_above_poses = 0, num_below_poses = 0;
  std::vector<int> aimed_above(rig.cameras.size(), 0), edge_poses(rig.cameras.size(), 0);
  for (int k = 0; k < options.moving_poses; ++k) {
    const bool below = has_below && !above.empty() && InShare(k, options.below_fraction);
    const size_t index = num_above_poses % rig.cameras.size();
    const RigCamera& camera = below ? *above[num_below_poses % above.size()] : rig.cameras[index];
    // Image corners in turn, the second camera of a pair on the other diagonal first.
    const bool edge = !below && InShare(aimed_above[index], options.edge_fraction);
    static constexpr int kQuadrants[2][4] = {{0, 3, 1, 2}, {1, 2, 0, 3}};
    const int quadrant = edge ? kQuadrants[index % 2][edge_poses[index] % 4] : -1;
    bool found = false;
    for (int attempt = 0; attempt < options.max_attempts && !found; ++attempt) {
      std::optional<Rigid3d> drawn;
      if (below) {
        drawn = DrawBelowGlassPose(camera, *rig.plate, options, rng);
      } else if (edge) {
        drawn = DrawEdgePose(camera, quadrant, options, rng);
      } else {
        drawn = DrawMovingPose(camera, options, rng);
      }
      if (!drawn) continue;
      const Rigid3d& pose = *drawn;
      if (below) {
        const double bottom = rig.plate->offset_m - rig.plate->thickness_m;
        if (HighestZ(options.moving_board, pose) > bottom - options.below_min_gap_m) continue;
      } else if (LowestZ(options.moving_board, pose) < 0.002) {
        continue;  // keep 2 mm above the glass
      }
      if (edge ? !CoversImageCorner(rig, camera, options, pose, quadrant)
               : !SeesFullBoard(rig, camera, options.moving_board, BoardFace::kFront, pose,
                                options.image_margin_px)) {
        continue;
      }
      if (below && !EntersGlassTop(*rig.plate, camera.center_in_world(),
                                   pose * Eigen::Vector3d(0.5 * options.moving_board.PatternWidth(),
                                                          0.5 * options.moving_board.PatternHeight(), 0),
                                   options.glass_margin_m)) {
        continue;
      }
      add(options.moving_board.id, pose, false, below, camera.id);
      scene.poses.back().edge_quadrant = quadrant;
      found = true;
    }
    if (!found) {
      throw NumericalError(fmt::format(
          "MakeCalibScene: no pose of board \"{}\" {} camera {} ({}) in {} attempts; make the "
          "board smaller or the volume larger", options.moving_board.id,
          below ? "under the glass fully visible to"
                : (edge ? fmt::format("over image corner {} of", quadrant) : "fully visible to"),
          camera.id, camera.name, options.max_attempts));
    }
    if (below) {
      ++num_below_poses;
    } else {
      ++num_above_poses;
      edge_poses[index] += edge;
      ++aimed_above[index];
    }
  }
  if (options.glass_poses) {
    // Over every pod under the glass.
    std::set<double> xs;
    for (const RigCamera& camera : rig.cameras) {
      if (camera.role == CameraRole::kBelow) xs.insert(std::round(camera.center_in_world().x() * 1e6) / 1e6);
    }
    for (double x : xs) {
      if (x == 0.0) continue;  // the world pose is there already
      add(options.glass_board.id, BoardLyingOnGlass(options.glass_board, Eigen::Vector2d(x, 0.0), yaw(rng)),
          true, false, kInvalidId<camera_id_t>);
    }
  }
  for (const CalibBoardPose& pose : scene.poses) {
    const BoardDefinition& board = scene.Board(pose.board_id);
    for (const RigCamera& camera : rig.cameras) {
      for (BoardFace face : {BoardFace::kFront, BoardFace::kBack}) {
        if (SeesFullBoard(rig, camera, board, face, pose.world_from_board, options.image_margin_px)) {
          scene.sightings.push_back({pose.frameset, camera.id, face});
        }
      }
    }
  }
  return scene;
}

}  // namespace footscan
