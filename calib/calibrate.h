// Multi-camera calibration from board detections: per-camera intrinsics initialisation
// (Zhang's method, cv::calibrateCamera on each camera's own views), extrinsics and board poses
// initialised over the co-visibility graph (calib/view_graph.h), then one bundle adjustment
// over everything including the glass plate (calib/bundle.h). The adjustment is run from two
// starts, the chained view graph and its consensus re-selection (calib/view_consensus.h), and
// the solution with the smaller median residual is kept: on 48-pose sessions either start
// alone lands in a wrong minimum on some data (centres millimetres off, docs/calibration.md).
//
// World frame (ARCHITECTURE.md): the frame `world_frame_index` shows the double-sided board
// lying on the glass, centred on the marks: its pose is held at
// BoardLyingOnGlass(board, world_board_center_xy, world_board_yaw_rad), so the world origin is
// the centre of the glass top, +z up and +x along the plate's long axis; the cameras above
// see its front face, the cameras below its back face through the glass, and the board's known
// thickness ties both sides. Plain image sets (no plate) take the first camera as the world.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/bundle.h"
#include "calib/detect.h"
#include "calib/rig.h"

namespace footscan {

class ProgressReporter;

// One accepted face detection: camera `camera_index` saw the board at frame `frame_index`
// (the board poses are shared by all cameras of a frame, as one trigger fires them).
struct CalibrationView {
  int camera_index = 0;
  int frame_index = 0;
  BoardDetection detection;
};

struct CalibrationData {
  BoardDefinition board;
  std::vector<RigCamera> cameras;  // names, roles, image sizes; intrinsics used if fx > 0
  std::optional<GlassPlate> plate;  // nominal plate (index fixed; normal and thickness refined)
  int num_frames = 0;
  std::vector<CalibrationView> views;
};

enum class WorldFrame { kBoardOnGlass, kFirstCamera };

struct CalibrateOptions {
  BundleOptions bundle;
  WorldFrame world = WorldFrame::kBoardOnGlass;  // how the world frame is fixed
  int world_frame_index = 0;                     // frame of the board on the glass, >= 0
  Eigen::Vector2d world_board_center_xy = Eigen::Vector2d::Zero();  // its centre on the glass, m
  double world_board_yaw_rad = 0.0;                                  // its yaw about +z, rad
  bool use_given_intrinsics = true;  // start from the cameras' intrinsics when fx > 0
  int init_fix_k3 = 1;               // 1: hold k3 = 0 in the initial calibrateCamera
  int init_max_views = 30;           // views per camera for the initial calibrateCamera, >= 3
  int consensus_rounds = 3;  // > 0: also solve from the consensus start (view_consensus.h), >= 0
  // Rounds of refining the views through the glass refractively and chaining again
  // (calib/refractive_pnp.h) before the adjustment; 0: pinhole PnP poses only, >= 0.
  int glass_init_rounds = 2;

  void Check() const;
};

struct CalibrationResult {
  Rig rig;                                // calibrated cameras and plate
  std::vector<std::optional<Rigid3d>> world_from_board;  // per frame (nullopt: not seen)
  BundleInput input;                      // the problem solved (for reports and exports)
  BundleResult bundle;
  double init_rms_px = 0.0;               // mean per-camera RMS of the initial calibrateCamera
};

// Runs the whole calibration. Throws InvalidArgument for inconsistent data, NotFound if a
// camera has no usable detection, FailedPrecondition naming the cameras when the co-visibility
// graph is not connected.
CalibrationResult CalibrateRig(const CalibrationData& data, const CalibrateOptions& options,
                               ProgressReporter* progress = nullptr);

}  // namespace footscan
