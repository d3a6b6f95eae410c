// Calibration data from plain image files (real cameras, OpenCV's chessboard set) rather than
// a recorded session. Each camera is one source: a directory (every .png/.jpg/.jpeg/.bmp/.tif
// in it) or a file pattern with one '*' in the file name ("data/left*.jpg"). Images of
// different cameras belong to the same frame (one board pose) when the part matched by '*'
// (or, for directories, the file stem) is the same: left01.jpg and right01.jpg are frame "01".
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "calib/calibrate.h"
#include "calib/detect.h"

namespace footscan {

class ProgressReporter;

struct ImageSetDetections {
  CalibrationData data;              // cameras named after their source, role above
  std::vector<std::string> frame_keys;  // per frame, the matched key ("01")
  std::vector<std::vector<std::string>> rejected;  // per camera, "file: reason"
  int num_images = 0;                // images read over all cameras
};

// The image files of one source, sorted, with their frame keys. Throws NotFound if none.
std::vector<std::pair<std::string, std::filesystem::path>> ListImageSource(const std::string& source);

// Reads and detects every image. Throws NotFound if a source has no image, IoError if one
// cannot be read, and NotFound if the board is found in no image at all.
ImageSetDetections DetectInImageSources(const std::vector<std::string>& sources,
                                        const BoardDefinition& board,
                                        const DetectOptions& options = {},
                                        ProgressReporter* progress = nullptr);

}  // namespace footscan
