// Calibration boards: ChArUco boards (OpenCV 4.6 aruco) and plain chessboards, optionally
// double-sided (a slab of known thickness with a pattern on each face, for the board lying on
// the glass that the cameras above and below both see, REFRACTION.md). One definition serves
// the simulator (which renders the board's texture) and calibration (which detects it and needs
// the 3D position of every corner). Stored as a versioned JSON file (docs/formats.md).
//
// Board frame: OpenCV 4.6's. The origin is the outer top-left corner of the pattern as printed,
// x to the right along the squares_x squares, y down along the squares_y squares, z = x × y
// into the board: a camera that sees the printed face looks along +z, points on its side have
// z < 0. Square (0, 0) (top-left) is black. ChArUco corner id c = row * (squares_x - 1) + col
// sits at ((col + 1) s, (row + 1) s, 0), as cv::aruco::CharucoBoard::chessboardCorners numbers
// them; markers sit in the white squares, row by row, ids first_marker_id, first_marker_id + 1,
// ... This is the 4.6 pattern: OpenCV before 4.6 (and 4.7+ with setLegacyPattern(true)) started
// boards with an even number of rows with a white square, i.e. a different board.
//
// Double-sided: the front face is the z = 0 plane; the back face is the plane z = thickness,
// printed facing +z, with a pattern of the same layout whose own frame ("back frame", the same
// convention seen from behind) is the front frame turned 180 degrees about x:
//   front_from_back = [Rx(pi) | (0, squares_y s, thickness)], (x, y, 0)_back -> (x, H - y, t).
// Its markers carry ids from back_first_marker_id, so a detector knows which face it sees.
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/rigid3.h"

namespace footscan {

// Upper bound of squares_x and squares_y a board file may give (checked on load).
inline constexpr int kMaxBoardSquares = 1000;

inline constexpr int kBoardFormatVersion = 1;
inline constexpr std::string_view kBoardFormatName = "footscan-board";

enum class BoardType { kCharuco, kChessboard };
std::string_view BoardTypeName(BoardType type);  // "charuco" / "chessboard"
std::optional<BoardType> ParseBoardType(std::string_view name);

// The ArUco dictionaries of OpenCV 4.6 by name ("DICT_5X5_100"): the cv::aruco enum value and
// the number of markers; nullopt for an unknown name.
struct ArucoDictionaryInfo {
  int opencv_id = 0;
  int num_markers = 0;
};
std::optional<ArucoDictionaryInfo> FindArucoDictionary(std::string_view name);
std::vector<std::string> ArucoDictionaryNames();

enum class BoardFace { kFront, kBack };

struct DoubleSidedOptions {
  double thickness_m = 0.005;  // distance between the two printed faces, metres, > 0
  int back_first_marker_id = -1;  // first marker id of the back face (-1: after the front's)
  bool operator==(const DoubleSidedOptions&) const = default;
};

struct BoardDefinition {
  std::string id;                      // unique name, e.g. "charuco-9x7-30mm"
  BoardType type = BoardType::kCharuco;
  int squares_x = 9;                   // squares along board x, >= 2
  int squares_y = 7;                   // squares along board y, >= 2
  double square_size_m = 0.030;        // side of a chessboard square, metres, > 0
  double marker_size_m = 0.022;        // ArUco marker side (charuco), (0, square_size_m)
  std::string dictionary = "DICT_5X5_250";  // ArUco dictionary (charuco)
  int first_marker_id = 0;             // id of the first marker of the front face, >= 0
  double margin_m = 0.01;              // white border around the pattern, metres, >= 0
  std::optional<DoubleSidedOptions> double_sided;  // absent: printed on one face only

  int NumCorners() const { return (squares_x - 1) * (squares_y - 1); }
  // Markers per face: the white squares, floor(squares_x squares_y / 2) (0 for chessboards).
  int NumMarkers() const;
  // First marker id of a face (the back's default follows the front's markers).
  int FirstMarkerId(BoardFace face) const;
  // Pattern size (squares only, no margin), metres.
  double PatternWidth() const { return squares_x * square_size_m; }
  double PatternHeight() const { return squares_y * square_size_m; }
  double Thickness() const { return double_sided ? double_sided->thickness_m : 0.0; }

  // The first problem as {JSON field, expectation}, or nullopt if the board is valid: sizes
  // positive, marker inside its square, dictionary known and large enough for the markers of
  // both faces, back ids not overlapping the front's.
  struct Problem {
    std::string field;        // e.g. "marker_size_m"
    std::string expectation;  // e.g. "must be < square_size_m = 0.03, got 0.04"
  };
  std::optional<Problem> FindProblem() const;
  // Throws InvalidArgument "BoardDefinition[charuco-9x7]::marker_size_m = 0.04: must be ...".
  void Check() const;
  bool operator==(const BoardDefinition&) const = default;
};

// Corners of one face in the board frame (front frame for both faces; ids per face from 0).
std::vector<Eigen::Vector3d> BoardCornerPositions(const BoardDefinition& board,
                                                  BoardFace face = BoardFace::kFront);
// The four corners of every marker of a face in the board frame, in OpenCV's order (top-left,
// top-right, bottom-right, bottom-left as printed), and the marker ids. Empty for chessboards.
struct BoardMarkers {
  std::vector<int> ids;
  std::vector<std::array<Eigen::Vector3d, 4>> corners;
};
BoardMarkers BoardMarkerPositions(const BoardDefinition& board, BoardFace face = BoardFace::kFront);
// front_from_back for a double-sided board (InvalidArgument for a single-sided one).
Rigid3d FrontFromBack(const BoardDefinition& board);
// The pose world_from_board of a board lying on the glass top (z = 0) with its back face down,
// the front face up (seen from above) and the back face seen from below through the glass,
// the pattern centred at `center_xy` and turned by `yaw_rad` about world z.
Rigid3d BoardLyingOnGlass(const BoardDefinition& board, const Eigen::Vector2d& center_xy,
                          double yaw_rad);

// The texture of one face as an 8-bit grey image (0 black, 255 white) covering the pattern and
// its margin: pixel (u, v), centre at integer coordinates, shows the face-frame point
//   x = (u + 0.5) / pixels_per_m - margin_m,  y = (v + 0.5) / pixels_per_m - margin_m.
// The pattern is drawn by cv::aruco::CharucoBoard::draw (4.6 pattern) for ChArUco boards.
struct BoardTexture {
  cv::Mat image;               // CV_8UC1
  double pixels_per_m = 0.0;   // texture resolution
  double margin_m = 0.0;       // the board's margin
  // Grey level in [0, 1] at a face-frame point (x, y), bilinear; white outside the image.
  double Sample(double x_in_face, double y_in_face) const;
};
// pixels_per_square: texture pixels per square side (>= 8; markers need about 6 x 6 cells).
BoardTexture RenderBoardTexture(const BoardDefinition& board, BoardFace face,
                                int pixels_per_square = 120);

// File IO: {"format": "footscan-board", "version": 1, "boards": [...]} (docs/formats.md).
// Load validates every board and throws ParseError naming the file and field.
std::vector<BoardDefinition> LoadBoardFile(const std::filesystem::path& path);
void SaveBoardFile(const std::filesystem::path& path, const std::vector<BoardDefinition>& boards);
// The board `id` of a file (NotFound listing the ids there are).
BoardDefinition LoadBoard(const std::filesystem::path& path, std::string_view id);

}  // namespace footscan
