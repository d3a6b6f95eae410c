// Board detection: finds the corners of a calibration board (calib/board.h) in a grey image,
// with subpixel refinement and per-image rejection of detections that cannot serve
// calibration (too few corners, degenerate layout, too small in the image).
//
// Chessboards: cv::findChessboardCorners + cv::cornerSubPix; every inner corner is returned,
// ids as BoardCornerPositions numbers them (row-major from the top-left, x fastest). A plain
// chessboard has no marked origin, so a view may be turned 180 degrees (each view has its own
// pose in calibration, so this is harmless for intrinsics; multi-camera rigs use ChArUco).
// ChArUco boards (OpenCV 4.6 pattern): cv::aruco::detectMarkers, marker ids split per face
// (double-sided boards number the back's markers after the front's), then
// cv::aruco::interpolateCornersCharuco and the same subpixel refinement.
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

#include "calib/board.h"

namespace footscan {

struct DetectOptions {
  int min_corners = 6;                 // fewer corners on a face: rejected, >= 4
  double min_area_fraction = 0.002;    // hull of the corners / image area below this: rejected
  int subpixel_half_window_px = 5;     // cv::cornerSubPix half window (winSize), >= 1
  int subpixel_max_iterations = 30;    // cv::cornerSubPix iterations, >= 1
  double subpixel_epsilon_px = 0.1;    // cv::cornerSubPix stop when a step is below this, > 0
  bool adaptive_chessboard = true;     // cv::CALIB_CB_ADAPTIVE_THRESH | NORMALIZE_IMAGE (default)

  // Throws InvalidArgument naming the field.
  void Check() const;
};

// The corners of one face of the board seen in one image (pixel centres at integers).
struct BoardDetection {
  BoardFace face = BoardFace::kFront;
  std::vector<int> corner_ids;          // ids into BoardCornerPositions(board, face)
  std::vector<Eigen::Vector2d> pixels;  // same order as corner_ids
  size_t size() const { return corner_ids.size(); }
};

// What detection found in one image: the accepted faces, and why others were rejected.
struct ImageDetection {
  std::vector<BoardDetection> faces;   // 0, 1 (or 2 if both faces are somehow visible)
  std::vector<std::string> rejected;   // readable reasons, e.g. "front: 4 corners < 6"
};

// Detects `board` in an 8-bit grey (or BGR, converted) image. Throws InvalidArgument for an
// empty image or an invalid board.
ImageDetection DetectBoard(const cv::Mat& image, const BoardDefinition& board,
                           const DetectOptions& options = {});

// The reason a detection is unusable for calibration, or nullopt if it is fine.
std::optional<std::string> FindDetectionProblem(const BoardDetection& detection,
                                                const BoardDefinition& board,
                                                const cv::Size& image_size,
                                                const DetectOptions& options);

}  // namespace footscan
