// Calibration scenes: where the boards are in every frameset of a simulated calibration
// session, with the ground truth of what every camera sees.
//  - Moving poses: a ChArUco board (calib/board.h) held in the volume above the glass. Pose k
//    aims at camera k mod N (round robin, so every camera gets its share): a random centre in
//    the working volume (seeded), the printed face turned towards that camera with a random
//    tilt and in-plane rotation, redrawn until the whole board is inside the camera's image.
//    For cameras under the glass the board is double-sided or faces down, above the glass.
//  - Edge poses: a share (edge_fraction) of the poses a camera gets above the glass put the
//    board over one of its image corners instead (quadrants in turn, the two cameras of a pod
//    taking opposite diagonals), nearer the camera and tilted 30-45 deg: its projection runs
//    over the image borders (only part of it in view: ChArUco detects partial boards), so
//    corners are seen in every part of every image. The whole-board poses alone put corners
//    only in the middle of each image, where the principal point is not separated from the
//    camera's rotation (docs/calibration.md).
//  - Under-glass poses: a share (below_fraction) of the moving poses holds the double-sided
//    board under the glass, its front face up and tilted towards a camera above (round robin
//    over the cameras above), which sees it through the slab at steep incidence: this is what
//    makes the glass thickness observable (docs/calibration.md); the cameras below see its
//    back face directly.
//  - Glass poses: a double-sided board lying on the glass top (calib/board.h
//    BoardLyingOnGlass), its front seen from above and its back through the glass from below,
//    so the plate's position is observable (REFRACTION.md). The first is frameset 0, centred
//    on the plate with yaw 0 ("on the marks"): it defines the world frame for calibration
//    (calib/calibrate.h, world_frame_index 0). The others (over each pod under the glass,
//    random yaw) come after the moving poses.
// By default one double-sided board serves every role, as in the lab
// procedure: `footscan calibrate` uses one board per session.
// A pose is world_from_board (board frame of calib/board.h).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/rig.h"
#include "core/rigid3.h"

namespace footscan {

struct CalibSceneOptions {
  BoardDefinition moving_board = DefaultMovingBoard();  // the hand-held board
  BoardDefinition glass_board = DefaultGlassBoard();    // double-sided, lies on the glass
  int moving_poses = 96;               // framesets with the moving board, >= 0
  double below_fraction = 0.25;        // share of moving poses under the glass, [0, 0.9]
  double below_min_gap_m = 0.01;       // board under the glass: its top this far below, m, > 0
  double below_max_depth_m = 0.07;     // its centre at most this far below the bottom, m
  double below_max_tilt_rad = 0.26;    // random tilt about its aim, [0, 1.2]
  double glass_margin_m = 0.01;        // rays from above enter the glass this far inside, m
  double min_height_m = 0.03;          // board centre height above the glass, metres, > 0
  double max_height_m = 0.20;          // metres, > min_height_m
  double volume_half_x_m = 0.12;       // centre within +-this of the plate centre along x
  double volume_half_y_m = 0.08;       // and y, metres, >= 0
  double max_tilt_rad = 0.45;          // random tilt away from facing the camera, [0, 1.2]
  double image_margin_px = 10.0;       // every corner this far inside the image, >= 0
  int max_attempts = 200;              // redraws per pose before giving up, >= 1
  // Share of a camera's poses over an image corner, [0, 1]. 0 (the default) keeps the scenes
  // of earlier sessions bit for bit (the demo's). Rendered at 2/3 (48 poses), `footscan
  // calibrate` settles in a wrong minimum (0.53 px, centres 4.9 mm off):
  // docs/calibration-rendered-edge.md.
  double edge_fraction = 0.0;
  double edge_min_distance_m = 0.24;   // edge pose (camera above): board centre distance, m, > 0
  double edge_max_distance_m = 0.36;   // metres, > edge_min_distance_m
  double edge_min_tilt_rad = 0.52;     // edge pose: tilt away from facing the camera, [0, 1.2]
  double edge_max_tilt_rad = 0.79;     // radians (30-45 deg), >= edge_min_tilt_rad, <= 1.2
  double edge_min_inset = 0.12;        // board centre at this share of the image size from the
  double edge_max_inset = 0.30;        // corner (both axes), [0, 0.5], >= edge_min_inset
  double edge_min_visible = 0.4;       // share of the face's corners in the aimed image, (0, 1]
  bool glass_poses = true;             // add the boards lying on the glass
  uint64_t seed = 1;

  // Both: ChArUco 9 x 7 of 20 mm (15 mm markers), DICT_5X5_100, double-sided 5 mm, 8 mm
  // margin: one board in every role (48 corners a face, whole in every lab camera's view).
  static BoardDefinition DefaultMovingBoard();
  static BoardDefinition DefaultGlassBoard();
  void Check() const;  // throws InvalidArgument naming the field
};

struct CalibBoardPose {
  int frameset = 0;             // index of the frameset (one pose per frameset)
  std::string board_id;         // which board of the scene
  Rigid3d world_from_board;
  bool on_glass = false;        // lying on the glass top
  bool below_glass = false;     // held under the glass
  camera_id_t aimed_at = kInvalidId<camera_id_t>;  // the camera a moving pose was drawn for
  int edge_quadrant = -1;       // edge pose: image corner of aimed_at (0 top left, 1 top right,
                                // 2 bottom left, 3 bottom right); -1: whole-board pose
};

// Which face of a board a camera sees fully (all corners in the image, face towards it).
struct BoardSighting {
  int frameset = 0;
  camera_id_t camera = 0;
  BoardFace face = BoardFace::kFront;
};

struct CalibScene {
  std::vector<BoardDefinition> boards;  // moving board first, then the glass board (if another)
  std::vector<CalibBoardPose> poses;    // one per frameset
  std::vector<BoardSighting> sightings;  // ground truth of the full-board views
  const BoardDefinition& Board(const std::string& id) const;
  int FullViews(camera_id_t camera) const;  // sightings of a camera
};

// Whether `camera` sees face `face` of the board at world_from_board entirely: every corner
// projects (through the glass when the camera and the corner are on either side of it,
// calib/plate_crossing.h) at least margin_px inside the image, and the face is turned towards
// the camera. Corners seen through the glass from above must enter its top inside the plate.
bool SeesFullBoard(const Rig& rig, const RigCamera& camera, const BoardDefinition& board,
                   BoardFace face, const Rigid3d& world_from_board, double margin_px);

// How many corners of face `face` of the board `camera` sees (projecting margin_px inside its
// image, through the glass where it lies between them, the face turned towards the camera);
// corners seen from above through the glass must enter its top inside the plate. The pixels
// and corner ids (BoardCornerPositions order) of those corners are appended if asked for.
int CornersInView(const Rig& rig, const RigCamera& camera, const BoardDefinition& board,
                  BoardFace face, const Rigid3d& world_from_board, double margin_px,
                  std::vector<Eigen::Vector2d>* pixels = nullptr,
                  std::vector<int>* corner_ids = nullptr);

// Whether the line from a camera above the glass to a point under it meets the glass top at
// least margin_m inside the plate's outline (the refracted ray enters within millimetres).
bool EntersGlassTop(const GlassPlate& plate, const Eigen::Vector3d& camera_center,
                    const Eigen::Vector3d& point_in_world, double margin_m);

// Throws NumericalError naming the camera if no pose fully visible to it is found.
CalibScene MakeCalibScene(const Rig& rig, const CalibSceneOptions& options = {});

}  // namespace footscan
