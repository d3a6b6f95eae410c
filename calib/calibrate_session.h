// Calibration data from a recorded session (capture/session_reader.h): every frameset is one
// board pose, every camera slot one calibration camera (id and name from the session). Camera
// roles, nominal intrinsics and the glass plate come from a rig prior: the --rig file if given,
// else the rig.json the recorder copied into the session folder, else none (all cameras above,
// roles "under_glass"/"below" in the session taken as below, no plate). Cameras are matched to
// the prior by name, then by id.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calib/calibrate.h"
#include "calib/detect.h"
#include "calib/rig.h"

namespace footscan {

class ProgressReporter;

struct SessionDetections {
  CalibrationData data;                         // frames = the session's framesets
  std::vector<std::vector<std::string>> rejected;  // per camera, "frameset N: reason"
  int num_images = 0;                           // frames read over all cameras
  int num_dropped = 0;                          // frames missing from framesets
  std::optional<Rig> prior;                     // the rig prior used, if any
  std::string prior_source;                     // its file ("" if none)
  int num_cached_framesets = 0;                 // framesets read from the detection cache
};

// Reads every frameset of the session at `folder` and detects the board in every frame (the
// cameras of a frameset in parallel). With `cache_folder` non-empty, the detections of every
// frameset are written there as soon as they are made (calib/detection_cache.h) and framesets
// already there are read instead of detected: a run killed part way resumes, with the same
// detections bit for bit. Throws IoError/NotFound if the session cannot be opened or read,
// NotFound if the board is found in no frame, InvalidArgument if a camera's frames change size.
SessionDetections DetectInSession(const std::filesystem::path& folder, const BoardDefinition& board,
                                  const std::optional<std::filesystem::path>& rig_prior_file,
                                  const DetectOptions& options = {},
                                  ProgressReporter* progress = nullptr,
                                  const std::filesystem::path& cache_folder = {});

// The world frame for the data: the board on the glass if there is a plate and a camera below,
// else the first camera.
WorldFrame SessionWorldFrame(const CalibrationData& data);

}  // namespace footscan
