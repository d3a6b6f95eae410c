#include "calib/board.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>
#include <numbers>

#include "core/error.h"

namespace footscan {
namespace {

BoardDefinition Charuco(int squares_x, int squares_y) {
  BoardDefinition board;
  board.id = fmt::format("charuco-{}x{}", squares_x, squares_y);
  board.squares_x = squares_x;
  board.squares_y = squares_y;
  board.square_size_m = 0.03;
  board.marker_size_m = 0.022;
  board.dictionary = "DICT_5X5_250";
  return board;
}

cv::Ptr<cv::aruco::CharucoBoard> OpenCvBoard(const BoardDefinition& board) {
  return cv::aruco::CharucoBoard::create(
      board.squares_x, board.squares_y, static_cast<float>(board.square_size_m),
      static_cast<float>(board.marker_size_m),
      cv::aruco::getPredefinedDictionary(FindArucoDictionary(board.dictionary)->opencv_id));
}

std::filesystem::path TempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("footscan_board_test_" + name);
}

// Corners and markers agree with cv::aruco::CharucoBoard (OpenCV 4.6) for odd and even rows.
TEST(Board, CornersAndMarkersMatchOpenCv) {
  for (const auto& [sx, sy] : {std::pair{4, 3}, std::pair{4, 4}, std::pair{9, 7}, std::pair{8, 6}}) {
    const BoardDefinition board = Charuco(sx, sy);
    const cv::Ptr<cv::aruco::CharucoBoard> reference = OpenCvBoard(board);
    const std::vector<Eigen::Vector3d> corners = BoardCornerPositions(board);
    ASSERT_EQ(corners.size(), reference->chessboardCorners.size());
    for (size_t i = 0; i < corners.size(); ++i) {
      const cv::Point3f& expected = reference->chessboardCorners[i];
      EXPECT_NEAR(corners[i].x(), expected.x, 1e-7) << board.id << " corner " << i;
      EXPECT_NEAR(corners[i].y(), expected.y, 1e-7) << board.id << " corner " << i;
      EXPECT_EQ(corners[i].z(), 0.0);
    }
    const BoardMarkers markers = BoardMarkerPositions(board);
    ASSERT_EQ(markers.ids.size(), reference->ids.size());
    for (size_t m = 0; m < markers.ids.size(); ++m) {
      EXPECT_EQ(markers.ids[m], reference->ids[m]);
      for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(markers.corners[m][k].x(), reference->objPoints[m][k].x, 1e-7);
        EXPECT_NEAR(markers.corners[m][k].y(), reference->objPoints[m][k].y, 1e-7);
      }
    }
  }
}

// The rendered texture, detected by OpenCV's own ChArUco detector, shows every corner id where
// the board frame puts it (the fixed expectation that catches a change of pattern convention).
TEST(Board, TextureDetectsAtExpectedPixels) {
  for (const auto& [sx, sy] : {std::pair{5, 4}, std::pair{5, 5}}) {
    BoardDefinition board = Charuco(sx, sy);
    board.first_marker_id = 20;
    const BoardTexture texture = RenderBoardTexture(board, BoardFace::kFront, 60);
    ASSERT_EQ(texture.image.type(), CV_8UC1);
    EXPECT_NEAR(texture.margin_m, board.margin_m, 0.5 / texture.pixels_per_m);
    const cv::Ptr<cv::aruco::CharucoBoard> reference = OpenCvBoard(board);
    std::vector<int> ids(board.NumMarkers());
    for (int i = 0; i < board.NumMarkers(); ++i) ids[i] = 20 + i;
    reference->ids = ids;

    // A sharp, pixel-aligned pattern biases cornerSubPix; a mild blur (as optics give) does not.
    cv::Mat image;
    cv::GaussianBlur(texture.image, image, cv::Size(0, 0), 1.5);
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids;
    cv::aruco::detectMarkers(image, reference->dictionary, marker_corners, marker_ids);
    ASSERT_EQ(static_cast<int>(marker_ids.size()), board.NumMarkers()) << board.id;
    std::vector<cv::Point2f> charuco_corners;
    std::vector<int> charuco_ids;
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, image, reference,
                                         charuco_corners, charuco_ids);
    ASSERT_EQ(static_cast<int>(charuco_ids.size()), board.NumCorners()) << board.id;
    // OpenCV 4.6's interpolation is off by up to ~1.2 px on such synthetic images (its
    // refinement window reaches the markers); it names the corners, a small-window
    // cornerSubPix then locates them.
    std::vector<cv::Point2f> refined = charuco_corners;
    cv::cornerSubPix(image, refined, cv::Size(4, 4), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-4));
    const std::vector<Eigen::Vector3d> corners = BoardCornerPositions(board);
    for (size_t i = 0; i < charuco_ids.size(); ++i) {
      const Eigen::Vector3d& p = corners[charuco_ids[i]];
      const double u = (p.x() + texture.margin_m) * texture.pixels_per_m - 0.5;
      const double v = (p.y() + texture.margin_m) * texture.pixels_per_m - 0.5;
      EXPECT_NEAR(charuco_corners[i].x, u, 3.0) << board.id << " id " << charuco_ids[i];
      EXPECT_NEAR(charuco_corners[i].y, v, 3.0) << board.id << " id " << charuco_ids[i];
      EXPECT_NEAR(refined[i].x, u, 0.02) << board.id << " id " << charuco_ids[i];
      EXPECT_NEAR(refined[i].y, v, 0.02) << board.id << " id " << charuco_ids[i];
    }
  }
}

TEST(Board, ChessboardTextureAndSample) {
  BoardDefinition board;
  board.id = "chess";
  board.type = BoardType::kChessboard;
  board.squares_x = 6;
  board.squares_y = 5;
  board.square_size_m = 0.02;
  board.margin_m = 0.005;
  const BoardTexture texture = RenderBoardTexture(board, BoardFace::kFront, 40);
  EXPECT_EQ(texture.image.cols, 6 * 40 + 2 * 10);
  EXPECT_NEAR(texture.Sample(0.01, 0.01), 0.0, 1e-9);  // square (0, 0) is black
  EXPECT_NEAR(texture.Sample(0.03, 0.01), 1.0, 1e-9);
  EXPECT_NEAR(texture.Sample(0.03, 0.03), 0.0, 1e-9);
  EXPECT_NEAR(texture.Sample(-0.003, 0.05), 1.0, 1e-9);  // margin
  EXPECT_NEAR(texture.Sample(5.0, 5.0), 1.0, 1e-9);      // off the board
  EXPECT_EQ(BoardMarkerPositions(board).ids.size(), 0u);
  EXPECT_EQ(BoardCornerPositions(board).size(), 20u);
}

TEST(Board, DoubleSidedFacesAndLyingOnGlass) {
  BoardDefinition board = Charuco(7, 5);
  board.double_sided = DoubleSidedOptions{0.004, -1};
  EXPECT_EQ(board.FirstMarkerId(BoardFace::kBack), 17);
  const Rigid3d front_from_back = FrontFromBack(board);
  const std::vector<Eigen::Vector3d> front = BoardCornerPositions(board, BoardFace::kFront);
  const std::vector<Eigen::Vector3d> back = BoardCornerPositions(board, BoardFace::kBack);
  ASSERT_EQ(front.size(), back.size());
  const BoardMarkers back_markers = BoardMarkerPositions(board, BoardFace::kBack);
  EXPECT_EQ(back_markers.ids.front(), 17);
  for (size_t i = 0; i < back.size(); ++i) {
    EXPECT_NEAR(back[i].z(), 0.004, 1e-15);
    // Back corner i in the back frame is corner i of an ordinary board seen from behind.
    const Eigen::Vector3d in_back_frame = front_from_back.Inverse() * back[i];
    EXPECT_NEAR((in_back_frame - front[i]).norm(), 0.0, 1e-12) << i;
  }
  const Rigid3d world_from_board = BoardLyingOnGlass(board, Eigen::Vector2d(0.01, -0.02), 0.3);
  for (size_t i = 0; i < back.size(); ++i) {
    EXPECT_NEAR((world_from_board * front[i]).z(), 0.004, 1e-12);
    EXPECT_NEAR((world_from_board * back[i]).z(), 0.0, 1e-12);
  }
  // The front face's viewers (board -z) are above the glass, the back face's (+z) below.
  EXPECT_NEAR((world_from_board.rotation * -Eigen::Vector3d::UnitZ()).z(), 1.0, 1e-12);
  const Eigen::Vector3d centre = world_from_board * Eigen::Vector3d(0.105, 0.075, 0.0);
  EXPECT_NEAR(centre.x(), 0.01, 1e-12);
  EXPECT_NEAR(centre.y(), -0.02, 1e-12);
  EXPECT_THROW(FrontFromBack(Charuco(7, 5)), InvalidArgument);
  EXPECT_THROW(RenderBoardTexture(Charuco(7, 5), BoardFace::kBack), InvalidArgument);
}

TEST(Board, ValidationNamesTheField) {
  auto expect_problem = [](const BoardDefinition& board, const std::string& field) {
    const std::optional<BoardDefinition::Problem> problem = board.FindProblem();
    ASSERT_TRUE(problem.has_value()) << field;
    EXPECT_EQ(problem->field, field) << problem->expectation;
    try {
      board.Check();
      ADD_FAILURE() << "Check() accepted a bad " << field;
    } catch (const InvalidArgument& error) {
      EXPECT_NE(std::string(error.what()).find(field), std::string::npos) << error.what();
    }
  };
  EXPECT_FALSE(Charuco(9, 7).FindProblem().has_value());
  BoardDefinition b = Charuco(9, 7);
  b.marker_size_m = 0.03;
  expect_problem(b, "marker_size_m");
  b = Charuco(9, 7);
  b.dictionary = "DICT_5X5_251";
  expect_problem(b, "dictionary");
  b = Charuco(9, 7);
  b.dictionary = "DICT_4X4_50";
  b.first_marker_id = 30;  // 30 + 31 > 50
  expect_problem(b, "first_marker_id");
  b = Charuco(9, 7);
  b.double_sided = DoubleSidedOptions{0.004, 10};  // overlaps 0..30
  expect_problem(b, "double_sided/back_first_marker_id");
  b.double_sided = DoubleSidedOptions{0.0, -1};
  expect_problem(b, "double_sided/thickness_m");
  b = Charuco(1, 7);
  expect_problem(b, "squares_x");
  // Fuzz findings (now in fuzz/corpus/board_fuzz): no upper bound let corner counts overflow int
  // and a 40000 x 40000 board reserve 38 GB.
  b = Charuco(100000, 7);
  expect_problem(b, "squares_x");
  b = Charuco(9, 40000);
  expect_problem(b, "squares_y");
  b = Charuco(9, 7);
  b.square_size_m = -0.01;
  expect_problem(b, "square_size_m");
}

TEST(Board, FileRoundTrip) {
  BoardDefinition sided = Charuco(9, 7);
  sided.id = "glass";
  sided.double_sided = DoubleSidedOptions{0.005, 100};
  BoardDefinition chess;
  chess.id = "chess";
  chess.type = BoardType::kChessboard;
  chess.squares_x = 10;
  chess.squares_y = 7;
  const std::filesystem::path path = TempPath("roundtrip.json");
  SaveBoardFile(path, {Charuco(9, 7), sided, chess});
  const std::vector<BoardDefinition> loaded = LoadBoardFile(path);
  ASSERT_EQ(loaded.size(), 3u);
  EXPECT_EQ(loaded[0].id, "charuco-9x7");
  EXPECT_EQ(loaded[0].marker_size_m, 0.022);
  EXPECT_EQ(loaded[1].double_sided->thickness_m, 0.005);
  EXPECT_EQ(loaded[1].FirstMarkerId(BoardFace::kBack), 100);
  EXPECT_EQ(loaded[2].type, BoardType::kChessboard);
  EXPECT_EQ(loaded[2].squares_x, 10);
  EXPECT_EQ(LoadBoard(path, "glass").squares_y, 7);
  EXPECT_THROW(LoadBoard(path, "nope"), NotFound);
  std::filesystem::remove(path);
}

TEST(Board, BadFilesNameFileAndField) {
  const std::filesystem::path path = TempPath("bad.json");
  auto expect_error = [&](const std::string& text, const std::string& field) {
    std::ofstream(path) << text;
    try {
      LoadBoardFile(path);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const ParseError& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find(path.string()), std::string::npos) << message;
      EXPECT_NE(message.find(field), std::string::npos) << message;
    }
  };
  const std::string head = R"({"format": "footscan-board", "version": 1, "boards": [)";
  const std::string good =
      R"({"id": "a", "type": "charuco", "squares_x": 5, "squares_y": 4, "square_size_m": 0.03,
          "marker_size_m": 0.02, "dictionary": "DICT_4X4_50"})";
  std::ofstream(path) << head + good + "]}";
  EXPECT_EQ(LoadBoardFile(path).at(0).NumMarkers(), 10);
  expect_error(R"({"format": "footscan-board", "version": 2, "boards": []})", "/version");
  expect_error(R"({"format": "other", "version": 1, "boards": []})", "/format");
  expect_error(head + "]}", "/boards");
  expect_error(head + good + "," + good + "]}", "/boards/1/id");
  expect_error(head + R"({"id": "a", "type": "charuco", "squares_x": 5, "squares_y": 4,
      "square_size_m": 0.03, "marker_size_m": 0.04, "dictionary": "DICT_4X4_50"}]})",
               "/boards/0/marker_size_m");
  expect_error(head + R"({"id": "a", "type": "hexagon", "squares_x": 5, "squares_y": 4,
      "square_size_m": 0.03}]})", "/boards/0/type");
  expect_error(head + R"({"id": "a", "type": "chessboard", "squares_x": 5, "squares_y": 4,
      "square_size_m": 0.03, "squares": 3}]})", "squares");
  expect_error(head + R"({"id": "a", "type": "chessboard", "squares_x": 5,
      "square_size_m": 0.03}]})", "/boards/0/squares_y");
  expect_error(head + R"({"id": "a", "type": "charuco", "squares_x": 5, "squares_y": 4,
      "square_size_m": 0.03, "marker_size_m": 0.02, "dictionary": "DICT_4X4_50",
      "charuco_pattern": "legacy"}]})", "/boards/0/charuco_pattern");
  expect_error(head + R"({"id": "a", "type": "charuco", "squares_x": 5, "squares_y": 4,
      "square_size_m": 0.03, "marker_size_m": 0.02, "dictionary": "DICT_4X4_50",
      "double_sided": {"thickness_m": -1}}]})", "/boards/0/double_sided/thickness_m");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace footscan
