// Synthetic calibration observations of a known rig: board poses over the glass (the first
// lying on the glass at the centre, defining the world frame, the others held above it, each
// facing a camera chosen at random within a tilt, and turned at random), a share of them held
// under the glass (tilted towards a camera above, seen from above through the glass and
// directly from below), every board corner projected exactly into every camera that sees that
// face (through the glass where the ray crosses it, calib/plate_crossing.h) plus Gaussian pixel
// noise. No rendering: this isolates the calibration from the detector, so accuracy
// targets can be checked against the exact truth in a fast test.
#pragma once

#include <cstdint>
#include <vector>

#include "calib/board.h"
#include "calib/calibrate.h"
#include "calib/rig.h"

namespace footscan {

struct SyntheticCalibrationOptions {
  int num_poses = 60;              // board poses including the one on the glass, >= 1
  double noise_px = 0.2;           // Gaussian corner noise per axis, px, >= 0
  uint64_t seed = 7;               // random seed
  double max_tilt_deg = 35.0;      // held board: its face is this close to facing a random camera, degrees
  double max_view_angle_deg = 70.0;  // a face is seen if the view is less oblique, degrees
  double min_height_m = 0.02;      // lowest corner of a held board above the glass, m
  double max_height_m = 0.16;      // highest board centre above the glass, m
  double half_range_x_m = 0.12;    // board centres in [-x, x] along the plate, m
  double half_range_y_m = 0.07;    // and [-y, y] across it, m
  // Share of the held poses above the glass placed for a camera above at a random position of
  // its image (corners near the image edges separate the principal point and the tangential
  // distortion from the camera's rotation), at fill_min..fill_max_distance_m from it.
  double fill_fraction = 0.5;
  double fill_min_distance_m = 0.30;  // m, > 0
  double fill_max_distance_m = 0.48;  // m, > fill_min_distance_m
  double below_fraction = 0.25;    // share of held poses under the glass, [0, 1)
  double below_min_gap_m = 0.01;   // highest corner under the glass bottom by at least this, m
  double below_max_depth_m = 0.07;  // board centre at most this far under the bottom, m
  double below_max_tilt_deg = 15.0;  // under the glass: random tilt about the aim, degrees
  double glass_margin_m = 0.01;    // rays from above enter the glass this far inside its edge, m
  int min_corners = 8;             // fewer corners of a face in a camera: not observed
  double margin_px = 3.0;          // corners this close to the image border are dropped, px

  void Check() const;
};

struct SyntheticCalibration {
  CalibrationData data;                     // cameras with zero intrinsics, nominal plate
  std::vector<Rigid3d> world_from_board;    // the true poses (frame 0 on the glass)
  double measured_noise_rms_px = 0.0;       // RMS of the noise actually added (2-D norm)
};

// `truth` must have a plate if it has cameras below. The cameras in `data` keep names, roles
// and sizes but zero intrinsics and identity poses (calibration starts from scratch); the
// plate is the true one with its thickness off by `plate_thickness_error_m` and its normal
// exactly +z (the nominal values a rig file would give).
SyntheticCalibration MakeSyntheticCalibration(const Rig& truth, const BoardDefinition& board,
                                              const SyntheticCalibrationOptions& options,
                                              double plate_thickness_error_m = 0.0005);

// The double-sided ChArUco board used with the lab rig: 9 x 7 squares of 25 mm, 18 mm
// markers, DICT_5X5_100, 5 mm thick.
BoardDefinition LabCalibrationBoard();

}  // namespace footscan
