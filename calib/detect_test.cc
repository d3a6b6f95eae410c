// Board detection on rendered board textures (calib/board.h RenderBoardTexture) placed in a
// white image: every corner must be found at its analytic pixel, with the right ids and face.
// The 6-row board checks OpenCV 4.6's pattern for an even number of rows.
#include "calib/detect.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace footscan {
namespace {

BoardDefinition Charuco(int squares_x, int squares_y) {
  BoardDefinition board;
  board.id = "test-charuco";
  board.squares_x = squares_x;
  board.squares_y = squares_y;
  board.square_size_m = 0.025;
  board.marker_size_m = 0.018;
  board.dictionary = "DICT_5X5_100";
  board.double_sided = DoubleSidedOptions{0.005, -1};
  return board;
}

constexpr int kPixelsPerSquare = 40;
constexpr int kOffset = 30;  // texture placed at (30, 30) in the image

cv::Mat Image(const BoardTexture& texture) {
  cv::Mat image(texture.image.rows + 2 * kOffset, texture.image.cols + 2 * kOffset, CV_8UC1,
                cv::Scalar(255));
  texture.image.copyTo(image(cv::Rect(kOffset, kOffset, texture.image.cols, texture.image.rows)));
  cv::GaussianBlur(image, image, cv::Size(3, 3), 0.7);
  return image;
}

// Pixel of a face-frame point: u = (x + margin) ppm - 0.5 (board.h), shifted by the offset.
Eigen::Vector2d ExpectedPixel(const BoardTexture& texture, int id, const BoardDefinition& board) {
  const int columns = board.squares_x - 1;
  const double x = (id % columns + 1) * board.square_size_m;
  const double y = (id / columns + 1) * board.square_size_m;
  return Eigen::Vector2d((x + texture.margin_m) * texture.pixels_per_m - 0.5 + kOffset,
                         (y + texture.margin_m) * texture.pixels_per_m - 0.5 + kOffset);
}

void ExpectAllCorners(const BoardDefinition& board, BoardFace face) {
  const BoardTexture texture = RenderBoardTexture(board, face, kPixelsPerSquare);
  const ImageDetection detection = DetectBoard(Image(texture), board);
  ASSERT_EQ(detection.faces.size(), 1u) << (detection.rejected.empty() ? "" : detection.rejected[0]);
  const BoardDetection& found = detection.faces[0];
  EXPECT_EQ(found.face, face);
  ASSERT_EQ(static_cast<int>(found.size()), board.NumCorners());
  for (size_t i = 0; i < found.size(); ++i) {
    const Eigen::Vector2d expected = ExpectedPixel(texture, found.corner_ids[i], board);
    EXPECT_LT((found.pixels[i] - expected).norm(), 0.15) << "corner " << found.corner_ids[i];
  }
}

TEST(DetectTest, CharucoFrontFaceAllCornersAtTheirPixels) { ExpectAllCorners(Charuco(9, 7), BoardFace::kFront); }
TEST(DetectTest, CharucoBackFaceIsRecognisedByItsMarkerIds) { ExpectAllCorners(Charuco(9, 7), BoardFace::kBack); }
TEST(DetectTest, CharucoEvenRowsUseTheOpenCv46Pattern) { ExpectAllCorners(Charuco(8, 6), BoardFace::kFront); }

TEST(DetectTest, BlankImageHasNoDetectionAndSmallBoardIsRejected) {
  const BoardDefinition board = Charuco(9, 7);
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(200));
  EXPECT_TRUE(DetectBoard(blank, board).faces.empty());
  BoardDetection tiny{BoardFace::kFront, {0, 1, 8, 9, 10, 17}, {}};
  for (int i = 0; i < 6; ++i) tiny.pixels.emplace_back(100 + i % 3, 100 + i / 3);
  EXPECT_TRUE(FindDetectionProblem(tiny, board, cv::Size(640, 480), DetectOptions{}).has_value());
  BoardDetection row{BoardFace::kFront, {0, 1, 2, 3, 4, 5}, {}};
  for (int i = 0; i < 6; ++i) row.pixels.emplace_back(100 + 50 * i, 100);
  const auto problem = FindDetectionProblem(row, board, cv::Size(640, 480), DetectOptions{});
  ASSERT_TRUE(problem.has_value());
  EXPECT_NE(problem->find("collinear"), std::string::npos);
  EXPECT_THROW(DetectBoard(cv::Mat(), board), InvalidArgument);
}

}  // namespace
}  // namespace footscan
