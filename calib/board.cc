#include "calib/board.h"

#include <fmt/format.h>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "core/json_io.h"

namespace footscan {

std::string_view BoardTypeName(BoardType type) {
  return type == BoardType::kCharuco ? "charuco" : "chessboard";
}

std::optional<BoardType> ParseBoardType(std::string_view name) {
  if (name == "charuco") return BoardType::kCharuco;
  if (name == "chessboard") return BoardType::kChessboard;
  return std::nullopt;
}

namespace {

struct NamedDictionary {
  const char* name;
  int opencv_id;
  int num_markers;
};

// cv::aruco::PREDEFINED_DICTIONARY_NAME of OpenCV 4.6 and the size of each dictionary.
constexpr std::array<NamedDictionary, 21> kDictionaries = {{
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50, 50},
    {"DICT_4X4_100", cv::aruco::DICT_4X4_100, 100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250, 250},
    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000, 1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50, 50},
    {"DICT_5X5_100", cv::aruco::DICT_5X5_100, 100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250, 250},
    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000, 1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50, 50},
    {"DICT_6X6_100", cv::aruco::DICT_6X6_100, 100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250, 250},
    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000, 1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50, 50},
    {"DICT_7X7_100", cv::aruco::DICT_7X7_100, 100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250, 250},
    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000, 1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL, 1024},
    {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5, 30},
    {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9, 35},
    {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10, 2320},
    {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11, 587},
}};

Eigen::Vector3d ToFront(const BoardDefinition& board, BoardFace face, double x, double y) {
  if (face == BoardFace::kFront) return {x, y, 0.0};
  return {x, board.PatternHeight() - y, board.Thickness()};
}

}  // namespace

std::optional<ArucoDictionaryInfo> FindArucoDictionary(std::string_view name) {
  for (const NamedDictionary& entry : kDictionaries) {
    if (name == entry.name) return ArucoDictionaryInfo{entry.opencv_id, entry.num_markers};
  }
  return std::nullopt;
}

std::vector<std::string> ArucoDictionaryNames() {
  std::vector<std::string> names;
  for (const NamedDictionary& entry : kDictionaries) names.emplace_back(entry.name);
  return names;
}

int BoardDefinition::NumMarkers() const {
  return type == BoardType::kCharuco ? (squares_x * squares_y) / 2 : 0;
}

int BoardDefinition::FirstMarkerId(BoardFace face) const {
  if (face == BoardFace::kFront || !double_sided) return first_marker_id;
  const int back = double_sided->back_first_marker_id;
  return back >= 0 ? back : first_marker_id + NumMarkers();
}

std::optional<BoardDefinition::Problem> BoardDefinition::FindProblem() const {
  auto problem = [](std::string field, std::string expectation) {
    return std::optional<Problem>(Problem{std::move(field), std::move(expectation)});
  };
  if (id.empty()) return problem("id", "must not be empty");
  if (squares_x < 2) return problem("squares_x", fmt::format("must be >= 2, got {}", squares_x));
  if (squares_y < 2) return problem("squares_y", fmt::format("must be >= 2, got {}", squares_y));
  // A printed board of more than 1000 squares a side is no calibration target; the bound keeps
  // corner counts (and what is allocated from them) far from int overflow.
  if (squares_x > kMaxBoardSquares) {
    return problem("squares_x", fmt::format("must be <= {}, got {}", kMaxBoardSquares, squares_x));
  }
  if (squares_y > kMaxBoardSquares) {
    return problem("squares_y", fmt::format("must be <= {}, got {}", kMaxBoardSquares, squares_y));
  }
  if (!(square_size_m > 0.0) || !std::isfinite(square_size_m)) {
    return problem("square_size_m", fmt::format("must be > 0 (metres), got {}", square_size_m));
  }
  if (!(margin_m >= 0.0) || !std::isfinite(margin_m)) {
    return problem("margin_m", fmt::format("must be >= 0 (metres), got {}", margin_m));
  }
  if (double_sided) {
    if (!(double_sided->thickness_m > 0.0) || !std::isfinite(double_sided->thickness_m)) {
      return problem("double_sided/thickness_m",
                     fmt::format("must be > 0 (metres), got {}", double_sided->thickness_m));
    }
    if (double_sided->back_first_marker_id < -1) {
      return problem("double_sided/back_first_marker_id",
                     fmt::format("must be >= 0 (or -1: after the front's markers), got {}",
                                 double_sided->back_first_marker_id));
    }
  }
  if (type == BoardType::kChessboard) return std::nullopt;

  if (!(marker_size_m > 0.0 && marker_size_m < square_size_m)) {
    return problem("marker_size_m", fmt::format("must be in (0, square_size_m = {}), got {}",
                                                square_size_m, marker_size_m));
  }
  const std::optional<ArucoDictionaryInfo> info = FindArucoDictionary(dictionary);
  if (!info) {
    return problem("dictionary", fmt::format("must be an OpenCV 4.6 ArUco dictionary such as "
                                             "\"DICT_5X5_250\", got \"{}\"", dictionary));
  }
  if (first_marker_id < 0) {
    return problem("first_marker_id", fmt::format("must be >= 0, got {}", first_marker_id));
  }
  const int markers = NumMarkers();
  if (first_marker_id + markers > info->num_markers) {
    return problem("first_marker_id",
                   fmt::format("{} + {} markers exceed the {} markers of {}", first_marker_id,
                               markers, info->num_markers, dictionary));
  }
  if (double_sided) {
    const int back = FirstMarkerId(BoardFace::kBack);
    if (back + markers > info->num_markers) {
      return problem("double_sided/back_first_marker_id",
                     fmt::format("{} + {} markers exceed the {} markers of {}", back, markers,
                                 info->num_markers, dictionary));
    }
    if (back < first_marker_id + markers && first_marker_id < back + markers) {
      return problem("double_sided/back_first_marker_id",
                     fmt::format("back ids [{}, {}) overlap the front ids [{}, {})", back,
                                 back + markers, first_marker_id, first_marker_id + markers));
    }
  }
  return std::nullopt;
}

void BoardDefinition::Check() const {
  if (const std::optional<Problem> found = FindProblem()) {
    const std::string name = id.empty() ? "?" : id;
    throw InvalidArgument(fmt::format("BoardDefinition[{}]::{}: {}", name, found->field,
                                      found->expectation));
  }
}

std::vector<Eigen::Vector3d> BoardCornerPositions(const BoardDefinition& board, BoardFace face) {
  board.Check();
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(board.NumCorners());
  const double s = board.square_size_m;
  for (int row = 0; row + 1 < board.squares_y; ++row) {
    for (int col = 0; col + 1 < board.squares_x; ++col) {
      corners.push_back(ToFront(board, face, (col + 1) * s, (row + 1) * s));
    }
  }
  return corners;
}

BoardMarkers BoardMarkerPositions(const BoardDefinition& board, BoardFace face) {
  board.Check();
  BoardMarkers markers;
  if (board.type != BoardType::kCharuco) return markers;
  const double s = board.square_size_m;
  const double inset = 0.5 * (s - board.marker_size_m);
  const double m = board.marker_size_m;
  int next_id = board.FirstMarkerId(face);
  for (int row = 0; row < board.squares_y; ++row) {
    for (int col = 0; col < board.squares_x; ++col) {
      if ((row + col) % 2 == 0) continue;  // black square (0, 0) at the top-left
      const double x0 = col * s + inset, y0 = row * s + inset;
      markers.ids.push_back(next_id++);
      markers.corners.push_back({ToFront(board, face, x0, y0), ToFront(board, face, x0 + m, y0),
                                 ToFront(board, face, x0 + m, y0 + m),
                                 ToFront(board, face, x0, y0 + m)});
    }
  }
  return markers;
}

Rigid3d FrontFromBack(const BoardDefinition& board) {
  if (!board.double_sided) {
    throw InvalidArgument(fmt::format("FrontFromBack: board \"{}\" is single-sided", board.id));
  }
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX())),
                 Eigen::Vector3d(0.0, board.PatternHeight(), board.Thickness()));
}

Rigid3d BoardLyingOnGlass(const BoardDefinition& board, const Eigen::Vector2d& center_xy,
                          double yaw_rad) {
  board.Check();
  // Rx(pi) turns the front face's -z (where its viewers are) to world +z.
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).matrix();
  const Eigen::Matrix3d rotation =
      yaw * Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).matrix();
  const Eigen::Vector3d pattern_center(0.5 * board.PatternWidth(), 0.5 * board.PatternHeight(),
                                       0.0);
  Eigen::Vector3d translation = Eigen::Vector3d(center_xy.x(), center_xy.y(), 0.0) -
                                rotation * pattern_center;
  translation.z() = board.Thickness();
  return Rigid3d(Eigen::Quaterniond(rotation), translation);
}

double BoardTexture::Sample(double x_in_face, double y_in_face) const {
  const double u = (x_in_face + margin_m) * pixels_per_m - 0.5;
  const double v = (y_in_face + margin_m) * pixels_per_m - 0.5;
  if (!(u >= -0.5 && v >= -0.5 && u <= image.cols - 0.5 && v <= image.rows - 0.5)) return 1.0;
  const int u0 = std::clamp(static_cast<int>(std::floor(u)), 0, image.cols - 1);
  const int v0 = std::clamp(static_cast<int>(std::floor(v)), 0, image.rows - 1);
  const int u1 = std::min(u0 + 1, image.cols - 1), v1 = std::min(v0 + 1, image.rows - 1);
  const double fu = std::clamp(u - u0, 0.0, 1.0), fv = std::clamp(v - v0, 0.0, 1.0);
  auto at = [&](int row, int col) { return image.at<uint8_t>(row, col) / 255.0; };
  return (1 - fv) * ((1 - fu) * at(v0, u0) + fu * at(v0, u1)) +
         fv * ((1 - fu) * at(v1, u0) + fu * at(v1, u1));
}

BoardTexture RenderBoardTexture(const BoardDefinition& board, BoardFace face,
                                int pixels_per_square) {
  board.Check();
  if (pixels_per_square < 8) {
    throw InvalidArgument(fmt::format("RenderBoardTexture: pixels_per_square = {}: must be >= 8",
                                      pixels_per_square));
  }
  if (face == BoardFace::kBack && !board.double_sided) {
    throw InvalidArgument(fmt::format("RenderBoardTexture: board \"{}\" has no back face",
                                      board.id));
  }
  const cv::Size pattern_size(board.squares_x * pixels_per_square,
                              board.squares_y * pixels_per_square);
  cv::Mat pattern;
  if (board.type == BoardType::kCharuco) {
    const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
        board.squares_x, board.squares_y, static_cast<float>(board.square_size_m),
        static_cast<float>(board.marker_size_m),
        cv::aruco::getPredefinedDictionary(FindArucoDictionary(board.dictionary)->opencv_id));
    std::vector<int> ids(board.NumMarkers());
    for (int i = 0; i < board.NumMarkers(); ++i) ids[i] = board.FirstMarkerId(face) + i;
    charuco->ids = ids;
    charuco->draw(pattern_size, pattern, 0, 1);
  } else {
    pattern = cv::Mat(pattern_size, CV_8UC1, cv::Scalar(255));
    for (int row = 0; row < board.squares_y; ++row) {
      for (int col = 0; col < board.squares_x; ++col) {
        if ((row + col) % 2 != 0) continue;
        pattern(cv::Rect(col * pixels_per_square, row * pixels_per_square, pixels_per_square,
                         pixels_per_square))
            .setTo(cv::Scalar(0));
      }
    }
  }
  BoardTexture texture;
  texture.pixels_per_m = pixels_per_square / board.square_size_m;
  const int margin_px = static_cast<int>(std::lround(board.margin_m * texture.pixels_per_m));
  texture.margin_m = margin_px / texture.pixels_per_m;  // the margin the image really has
  cv::copyMakeBorder(pattern, texture.image, margin_px, margin_px, margin_px, margin_px,
                     cv::BORDER_CONSTANT, cv::Scalar(255));
  return texture;
}

namespace {

nlohmann::json BoardToJson(const BoardDefinition& board) {
  nlohmann::json j = {{"id", board.id},
                      {"type", std::string(BoardTypeName(board.type))},
                      {"squares_x", board.squares_x},
                      {"squares_y", board.squares_y},
                      {"square_size_m", board.square_size_m},
                      {"margin_m", board.margin_m}};
  if (board.type == BoardType::kCharuco) {
    j["marker_size_m"] = board.marker_size_m;
    j["dictionary"] = board.dictionary;
    j["first_marker_id"] = board.first_marker_id;
    j["charuco_pattern"] = "opencv-4.6";
  }
  if (board.double_sided) {
    j["double_sided"] = {{"thickness_m", board.double_sided->thickness_m},
                         {"back_first_marker_id", board.FirstMarkerId(BoardFace::kBack)}};
  }
  return j;
}

BoardDefinition BoardFromJson(const JsonReader& reader) {
  reader.ExpectOnlyKeys({"id", "type", "squares_x", "squares_y", "square_size_m",
                         "marker_size_m", "dictionary", "first_marker_id", "margin_m",
                         "charuco_pattern", "double_sided"});
  BoardDefinition board;
  board.id = reader.Get<std::string>("id");
  const std::string type = reader.Get<std::string>("type");
  const std::optional<BoardType> parsed = ParseBoardType(type);
  if (!parsed) reader.Fail("type", "expected \"charuco\" or \"chessboard\", got \"" + type + "\"");
  board.type = *parsed;
  board.squares_x = reader.Get<int>("squares_x");
  board.squares_y = reader.Get<int>("squares_y");
  board.square_size_m = reader.Get<double>("square_size_m");
  board.margin_m = reader.GetOr<double>("margin_m", 0.0);
  if (board.type == BoardType::kCharuco) {
    board.marker_size_m = reader.Get<double>("marker_size_m");
    board.dictionary = reader.Get<std::string>("dictionary");
    board.first_marker_id = reader.GetOr<int>("first_marker_id", 0);
    const std::string pattern = reader.GetOr<std::string>("charuco_pattern", "opencv-4.6");
    if (pattern != "opencv-4.6") {
      reader.Fail("charuco_pattern",
                  "expected \"opencv-4.6\" (the only ChArUco layout footscan draws and "
                  "detects; regenerate legacy boards), got \"" + pattern + "\"");
    }
  } else {
    for (const char* key : {"marker_size_m", "dictionary", "first_marker_id", "charuco_pattern"}) {
      if (reader.Has(key)) reader.Fail(key, "only ChArUco boards have markers; remove it");
    }
  }
  if (reader.Has("double_sided") && !reader.value()["double_sided"].is_null()) {
    const JsonReader sided = reader.Object("double_sided");
    sided.ExpectOnlyKeys({"thickness_m", "back_first_marker_id"});
    DoubleSidedOptions options;
    options.thickness_m = sided.Get<double>("thickness_m");
    options.back_first_marker_id = sided.GetOr<int>("back_first_marker_id", -1);
    board.double_sided = options;
  }
  if (const std::optional<BoardDefinition::Problem> problem = board.FindProblem()) {
    reader.Fail(problem->field, problem->expectation);
  }
  return board;
}

}  // namespace

std::vector<BoardDefinition> LoadBoardFile(const std::filesystem::path& path) {
  const nlohmann::json doc = ReadJsonFile(path);
  const JsonReader root(doc, path.string());
  root.ExpectOnlyKeys({"format", "version", "boards"});
  const std::string format = root.Get<std::string>("format");
  if (format != kBoardFormatName) {
    root.Fail("format", fmt::format("expected \"{}\", got \"{}\"", kBoardFormatName, format));
  }
  const int version = root.Get<int>("version");
  if (version != kBoardFormatVersion) {
    root.Fail("version", fmt::format("expected {} (this footscan reads board files of version "
                                     "{}), got {}", kBoardFormatVersion, kBoardFormatVersion,
                                     version));
  }
  std::vector<BoardDefinition> boards;
  const std::vector<JsonReader> entries = root.Array("boards");
  if (entries.empty()) root.Fail("boards", "expected at least one board");
  for (const JsonReader& entry : entries) {
    boards.push_back(BoardFromJson(entry));
    for (size_t i = 0; i + 1 < boards.size(); ++i) {
      if (boards[i].id == boards.back().id) {
        entry.Fail("id", fmt::format("duplicate board id \"{}\" (also /boards/{})",
                                     boards.back().id, i));
      }
    }
  }
  return boards;
}

void SaveBoardFile(const std::filesystem::path& path, const std::vector<BoardDefinition>& boards) {
  nlohmann::json list = nlohmann::json::array();
  for (const BoardDefinition& board : boards) {
    board.Check();
    list.push_back(BoardToJson(board));
  }
  WriteJsonFileAtomic(path, {{"format", std::string(kBoardFormatName)},
                             {"version", kBoardFormatVersion},
                             {"boards", list}});
}

BoardDefinition LoadBoard(const std::filesystem::path& path, std::string_view id) {
  const std::vector<BoardDefinition> boards = LoadBoardFile(path);
  std::string ids;
  for (const BoardDefinition& board : boards) {
    if (board.id == id) return board;
    ids += (ids.empty() ? "" : ", ") + board.id;
  }
  throw NotFound(fmt::format("{}: no board \"{}\"; the file has: {}", path.string(), id, ids));
}

}  // namespace footscan
