// Calibration on real images: OpenCV's classic chessboard set (tests/data/opencv-chessboard-
// stereo/README.md has the reference procedure and numbers from OpenCV's own test).
#include "calib/calibrate_images.h"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include <filesystem>

#include "calib/calibrate.h"
#include "core/error.h"

namespace footscan {
namespace {

const std::string kDataDir = std::string(FOOTSCAN_SOURCE_DIR) + "/tests/data/opencv-chessboard-stereo";

// 9 x 6 inner corners, unit squares (as OpenCV's test_calibration.py).
BoardDefinition OpenCvChessboard() {
  BoardDefinition board;
  board.id = "opencv-9x6";
  board.type = BoardType::kChessboard;
  board.squares_x = 10;
  board.squares_y = 7;
  board.square_size_m = 1.0;
  board.marker_size_m = 0.5;
  return board;
}

CalibrateOptions PlainOptions() {
  CalibrateOptions options;
  options.world = WorldFrame::kFirstCamera;
  options.bundle.num_threads = 2;
  return options;
}

TEST(CalibrateImagesTest, DetectsEveryLeftImageWithAllCorners) {
  const ImageSetDetections detections =
      DetectInImageSources({kDataDir + "/left*.jpg"}, OpenCvChessboard());
  EXPECT_EQ(detections.num_images, 13);
  ASSERT_EQ(detections.data.views.size(), 13u);
  for (const CalibrationView& view : detections.data.views) EXPECT_EQ(view.detection.size(), 54u);
  EXPECT_EQ(detections.frame_keys.front(), "01");
  EXPECT_EQ(detections.data.cameras[0].width, 640);
}

TEST(CalibrateImagesTest, LeftCameraMatchesOpenCvReference) {
  const ImageSetDetections detections =
      DetectInImageSources({kDataDir + "/left*.jpg"}, OpenCvChessboard());
  const CalibrationResult result = CalibrateRig(detections.data, PlainOptions());
  // OpenCV's test_calibration.py: RMS 0.196334638034, fx 532.80992189, fy 532.93346422.
  EXPECT_NEAR(result.bundle.summary.final_rms_px, 0.196334638034, 0.01);
  const BrownConradyIntrinsics& k = result.rig.cameras[0].intrinsics;
  EXPECT_NEAR(k.fx, 532.80992189, 0.005 * 532.8);
  EXPECT_NEAR(k.fy, 532.93346422, 0.005 * 532.9);
  EXPECT_NEAR(k.cx, 342.4952186, 3.0);
  EXPECT_NEAR(k.cy, 233.8879292, 3.0);
  EXPECT_EQ(result.bundle.summary.num_outliers, 0);
  EXPECT_TRUE(result.bundle.summary.covariance_ok);
  EXPECT_GT(result.bundle.summary.cameras[0].intrinsics_stddev[0], 0.0);
  EXPECT_LT(result.bundle.summary.cameras[0].intrinsics_stddev[0], 5.0);
}

TEST(CalibrateImagesTest, StereoRigIsAtLeastAsGoodAsStereoCalibrate) {
  const ImageSetDetections detections = DetectInImageSources(
      {kDataDir + "/left*.jpg", kDataDir + "/right*.jpg"}, OpenCvChessboard());
  ASSERT_EQ(detections.data.views.size(), 26u);
  const CalibrationResult result = CalibrateRig(detections.data, PlainOptions());

  // cv::stereoCalibrate on the same detections, intrinsics refined from the per-camera ones.
  std::vector<std::vector<cv::Point3f>> object(13);
  std::vector<std::vector<cv::Point2f>> image[2];
  image[0].resize(13);
  image[1].resize(13);
  const std::vector<Eigen::Vector3d> corners = BoardCornerPositions(OpenCvChessboard());
  for (const CalibrationView& view : detections.data.views) {
    for (size_t i = 0; i < view.detection.size(); ++i) {
      if (view.camera_index == 0) {
        const Eigen::Vector3d& c = corners[view.detection.corner_ids[i]];
        object[view.frame_index].emplace_back(c.x(), c.y(), c.z());
      }
      image[view.camera_index][view.frame_index].emplace_back(view.detection.pixels[i].x(),
                                                               view.detection.pixels[i].y());
    }
  }
  cv::Mat k[2], d[2];
  for (int c = 0; c < 2; ++c) {
    std::vector<cv::Mat> r, t;
    cv::calibrateCamera(object, image[c], cv::Size(640, 480), k[c], d[c], r, t);
  }
  cv::Mat rotation, translation, essential, fundamental;
  const double opencv_rms =
      cv::stereoCalibrate(object, image[0], image[1], k[0], d[0], k[1], d[1], cv::Size(640, 480),
                          rotation, translation, essential, fundamental, cv::CALIB_USE_INTRINSIC_GUESS);
  EXPECT_LE(result.bundle.summary.final_rms_px, opencv_rms + 1e-4);
  // The right camera sits about 3.33 squares to the left of the left one (README).
  const Rigid3d& right_from_left = result.rig.cameras[1].cam_from_world;
  EXPECT_NEAR(right_from_left.translation.norm(), 3.3283, 0.03);
  EXPECT_NEAR(right_from_left.translation.x(), -3.328, 0.03);
  EXPECT_LT(right_from_left.rotation.angularDistance(Eigen::Quaterniond::Identity()), 0.02);
}

TEST(CalibrateImagesTest, WrongBoardFindsNothingAndSaysSo) {
  BoardDefinition wrong = OpenCvChessboard();
  wrong.squares_x = 8;  // 7 x 6 inner corners: not this board
  wrong.squares_y = 5;
  try {
    DetectInImageSources({kDataDir + "/left0*.jpg"}, wrong);
    FAIL() << "expected NotFound";
  } catch (const NotFound& error) {
    EXPECT_NE(std::string(error.what()).find("found in none"), std::string::npos) << error.what();
  }
}

TEST(CalibrateImagesTest, MissingSourceIsNotFound) {
  EXPECT_THROW(DetectInImageSources({kDataDir + "/nothing*.jpg"}, OpenCvChessboard()), NotFound);
  EXPECT_THROW(DetectInImageSources({kDataDir + "/no-such-dir"}, OpenCvChessboard()), NotFound);
}

}  // namespace
}  // namespace footscan
