#include "calib/detect.h"

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <fmt/format.h>

#include "core/error.h"
#include "core/options.h"

namespace footscan {
namespace {

cv::Mat ToGrey(const cv::Mat& image) {
  if (image.empty()) throw InvalidArgument("DetectBoard: the image is empty");
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  } else {
    grey = image;
  }
  if (grey.depth() != CV_8U) grey.convertTo(grey, CV_8U);
  return grey;
}

void RefineSubpixel(const cv::Mat& grey, const DetectOptions& options,
                    std::vector<cv::Point2f>* corners) {
  if (corners->empty()) return;
  const int half = options.subpixel_half_window_px;
  cv::cornerSubPix(grey, *corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT,
                                    options.subpixel_max_iterations, options.subpixel_epsilon_px));
}

BoardDetection MakeDetection(BoardFace face, const std::vector<int>& ids,
                             const std::vector<cv::Point2f>& corners) {
  BoardDetection detection;
  detection.face = face;
  detection.corner_ids = ids;
  detection.pixels.reserve(corners.size());
  for (const cv::Point2f& corner : corners) detection.pixels.emplace_back(corner.x, corner.y);
  return detection;
}

std::optional<BoardDetection> DetectChessboard(const cv::Mat& grey, const BoardDefinition& board,
                                               const DetectOptions& options) {
  const cv::Size pattern(board.squares_x - 1, board.squares_y - 1);
  std::vector<cv::Point2f> corners;
  const int flags = options.adaptive_chessboard
                        ? cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE
                        : 0;
  if (!cv::findChessboardCorners(grey, pattern, corners, flags)) return std::nullopt;
  RefineSubpixel(grey, options, &corners);
  std::vector<int> ids(corners.size());
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  return MakeDetection(BoardFace::kFront, ids, corners);
}

// The corners of one face from the markers of that face (ids in [first, first + count)).
std::optional<BoardDetection> DetectCharucoFace(const cv::Mat& grey, const BoardDefinition& board,
                                                BoardFace face,
                                                const std::vector<std::vector<cv::Point2f>>& markers,
                                                const std::vector<int>& marker_ids,
                                                const DetectOptions& options) {
  const int first = board.FirstMarkerId(face);
  const int count = board.NumMarkers();
  std::vector<std::vector<cv::Point2f>> face_markers;
  std::vector<int> face_ids;
  for (size_t i = 0; i < marker_ids.size(); ++i) {
    if (marker_ids[i] >= first && marker_ids[i] < first + count) {
      face_markers.push_back(markers[i]);
      face_ids.push_back(marker_ids[i]);
    }
  }
  if (face_ids.empty()) return std::nullopt;
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(FindArucoDictionary(board.dictionary)->opencv_id);
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
      board.squares_x, board.squares_y, static_cast<float>(board.square_size_m),
      static_cast<float>(board.marker_size_m), dictionary);
  std::vector<int> ids(count);
  for (int i = 0; i < count; ++i) ids[i] = first + i;
  charuco->ids = ids;
  std::vector<cv::Point2f> corners;
  std::vector<int> corner_ids;
  cv::aruco::interpolateCornersCharuco(face_markers, face_ids, grey, charuco, corners, corner_ids);
  if (corner_ids.empty()) return std::nullopt;
  RefineSubpixel(grey, options, &corners);
  return MakeDetection(face, corner_ids, corners);
}

}  // namespace

void DetectOptions::Check() const {
  OptionChecker check("DetectOptions");
  check.GreaterEqual("min_corners", min_corners, 4);
  check.InRange("min_area_fraction", min_area_fraction, 0.0, 1.0);
  check.GreaterEqual("subpixel_half_window_px", subpixel_half_window_px, 1);
  check.GreaterEqual("subpixel_max_iterations", subpixel_max_iterations, 1);
  check.Greater("subpixel_epsilon_px", subpixel_epsilon_px, 0.0);
}

std::optional<std::string> FindDetectionProblem(const BoardDetection& detection,
                                                const BoardDefinition& board,
                                                const cv::Size& image_size,
                                                const DetectOptions& options) {
  const char* face = detection.face == BoardFace::kFront ? "front" : "back";
  if (static_cast<int>(detection.size()) < options.min_corners) {
    return fmt::format("{}: {} corners < min_corners {}", face, detection.size(),
                       options.min_corners);
  }
  std::vector<cv::Point2f> points;
  for (const Eigen::Vector2d& pixel : detection.pixels) {
    if (!(pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() <= image_size.width - 0.5 &&
          pixel.y() <= image_size.height - 0.5)) {
      return fmt::format("{}: corner ({:.1f}, {:.1f}) outside the image", face, pixel.x(),
                         pixel.y());
    }
    points.emplace_back(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()));
  }
  // Corners on one row or column of the board do not fix a homography (collinear).
  const int columns = board.squares_x - 1;
  bool one_row = true;
  bool one_column = true;
  for (int id : detection.corner_ids) {
    one_row = one_row && id / columns == detection.corner_ids.front() / columns;
    one_column = one_column && id % columns == detection.corner_ids.front() % columns;
  }
  if (one_row || one_column) return fmt::format("{}: corners are collinear on the board", face);
  std::vector<cv::Point2f> hull;
  cv::convexHull(points, hull);
  const double area_fraction =
      cv::contourArea(hull) / (static_cast<double>(image_size.width) * image_size.height);
  if (area_fraction < options.min_area_fraction) {
    return fmt::format("{}: board covers {:.4f} of the image < min_area_fraction {}", face,
                       area_fraction, options.min_area_fraction);
  }
  return std::nullopt;
}

ImageDetection DetectBoard(const cv::Mat& image, const BoardDefinition& board,
                           const DetectOptions& options) {
  board.Check();
  options.Check();
  const cv::Mat grey = ToGrey(image);
  std::vector<BoardDetection> candidates;
  if (board.type == BoardType::kChessboard) {
    if (auto detection = DetectChessboard(grey, board, options)) candidates.push_back(*detection);
  } else {
    const cv::Ptr<cv::aruco::Dictionary> dictionary =
        cv::aruco::getPredefinedDictionary(FindArucoDictionary(board.dictionary)->opencv_id);
    std::vector<std::vector<cv::Point2f>> markers;
    std::vector<int> marker_ids;
    cv::aruco::detectMarkers(grey, dictionary, markers, marker_ids);
    std::vector<BoardFace> faces = {BoardFace::kFront};
    if (board.double_sided) faces.push_back(BoardFace::kBack);
    for (BoardFace face : faces) {
      if (auto detection = DetectCharucoFace(grey, board, face, markers, marker_ids, options)) {
        candidates.push_back(*detection);
      }
    }
  }
  ImageDetection result;
  for (BoardDetection& candidate : candidates) {
    if (auto problem = FindDetectionProblem(candidate, board, grey.size(), options)) {
      result.rejected.push_back(*problem);
    } else {
      result.faces.push_back(std::move(candidate));
    }
  }
  return result;
}

}  // namespace footscan
