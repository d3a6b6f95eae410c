// Board detections cached per frameset, so that a calibration killed part way (power cut,
// SIGKILL, Ctrl-C) resumes where it stopped and gives the same rig as an uninterrupted run.
//
// Layout of the cache folder (by default `<report>/detections/`, docs/calibration.md):
//   board.json        the board the detections are of (calib/board.h file format)
//   NNNNNN.json       frameset N: per camera slot the image size, the accepted faces (corner
//                     ids and pixels, written with round-trip precision) and the rejections
// Every file is written atomically (core/json_io.h), so a file that exists is complete. A
// cache made for another board or with other detection options is cleared, not reused.
// Frameset file format "footscan-calib-detections", version 1:
//   {"format": ..., "version": 1, "frameset": N, "options": {...DetectOptions...},
//    "cameras": [{"dropped": false, "width": 1280, "height": 1024,
//                 "faces": [{"face": "front", "corner_ids": [...], "pixels": [[u, v], ...]}],
//                 "rejected": ["front: 4 corners < 6"]}, ...]}
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/detect.h"

namespace footscan {

// What detection gave for one camera slot of one frameset.
struct CachedCameraDetection {
  bool dropped = false;  // the frame was missing from the frameset
  int width = 0;         // image size, px (0 if dropped)
  int height = 0;
  ImageDetection detection;
};

class DetectionCache {
 public:
  // Opens (creating) the cache folder for `board` and `options`; clears files made for
  // another board or other options. Throws IoError if the folder cannot be written.
  DetectionCache(std::filesystem::path folder, const BoardDefinition& board,
                 const DetectOptions& options);

  // The cached detections of frameset `index`, or nullopt if there are none (or the file is
  // unreadable or for another number of cameras: it is then detected again).
  std::optional<std::vector<CachedCameraDetection>> Load(size_t index, size_t num_cameras) const;
  // Writes frameset `index` atomically.
  void Store(size_t index, const std::vector<CachedCameraDetection>& cameras) const;

  const std::filesystem::path& folder() const { return folder_; }
  std::filesystem::path FramesetFile(size_t index) const;

 private:
  std::filesystem::path folder_;
  DetectOptions options_;
  int num_corners_ = 0;  // of the board: cached corner ids must be below it
};

}  // namespace footscan
