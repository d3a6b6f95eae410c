// Calibration observations of a calibration scene without rendering: every board corner of
// every pose projected by the true rig into every camera that sees that face (through the
// glass where the ray crosses it, calib/plate_crossing.h), plus Gaussian pixel noise, as
// CalibrationData for calib/calibrate.h. This isolates the scene's geometry (which poses,
// which parts of each image) from the renderer and the detector: the accuracy a scene allows
// is measured in seconds instead of a render of minutes (sim/calib_scenes_accuracy_test.cc).
// Partial views count, as ChArUco detects partial boards: a face is observed if at least
// min_corners of its corners are margin_px inside the image and the camera sees it less
// obliquely than max_view_angle_deg (the detector fails beyond).
#pragma once

#include <cstdint>

#include "calib/calibrate.h"
#include "calib/rig.h"
#include "sim/calib_scenes.h"

namespace footscan {

struct CalibObservationOptions {
  double noise_px = 0.12;   // Gaussian noise per axis, px, >= 0 (0.12: the detector's 0.17 RMS)
  uint64_t seed = 1;        // random seed of the noise
  int min_corners = 6;      // fewer corners of a face in a camera: no view (DetectOptions's), >= 4
  double margin_px = 3.0;   // corners this close to the image border are not observed, px, >= 0
  double max_view_angle_deg = 70.0;  // a face seen more obliquely is not detected, deg, (0, 90]
  void Check() const;       // throws InvalidArgument naming the field
};

struct CalibObservations {
  CalibrationData data;     // cameras with the true intrinsics (a session's prior) and identity
                            // poses, the true plate; one frame per scene pose
  double noise_rms_px = 0.0;  // RMS (2-D) of the noise actually added
};

// The scene must hold a single board (CalibScene::boards of size 1, as MakeCalibScene makes
// by default); throws InvalidArgument otherwise.
CalibObservations ObserveCalibScene(const Rig& truth, const CalibScene& scene,
                                    const CalibObservationOptions& options = {});

}  // namespace footscan
