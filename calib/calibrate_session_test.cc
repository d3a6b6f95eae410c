// Calibration from a recorded session of rendered chessboard views (2 cameras, 640 x 480,
// 12 framesets): the cameras come from the session, the focal lengths are recovered.
#include "calib/calibrate_session.h"

#include <gtest/gtest.h>

#include "calib/calibrate_session_test_util.h"
#include "calib/rig_io.h"
#include "core/error.h"

namespace footscan {
namespace {

std::filesystem::path TempFolder(const std::string& name) {
  const std::filesystem::path folder =
      std::filesystem::path(FOOTSCAN_BINARY_DIR) / "tmp" / "calibrate_session_test" / name;
  std::filesystem::remove_all(folder);
  std::filesystem::create_directories(folder.parent_path());
  return folder;
}

TEST(CalibrateSessionTest, RecoversFocalLengthsFromRenderedSession) {
  const Rig truth = testing::SessionTestRig();
  const BoardDefinition board = testing::SessionTestBoard();
  const std::filesystem::path folder = TempFolder("ok");
  testing::WriteBoardSession(folder, truth, board, testing::SessionTestPoses(board, 12, 3));
  const SessionDetections detections = DetectInSession(folder, board, std::nullopt);
  EXPECT_EQ(detections.num_images, 24);
  EXPECT_FALSE(detections.prior.has_value());
  ASSERT_EQ(detections.data.cameras.size(), 2u);
  EXPECT_EQ(detections.data.cameras[0].name, "left");
  EXPECT_EQ(detections.data.cameras[1].id, 22u);
  EXPECT_EQ(detections.data.cameras[1].width, 640);
  EXPECT_GE(detections.data.views.size(), 20u);
  EXPECT_EQ(SessionWorldFrame(detections.data), WorldFrame::kFirstCamera);
  CalibrateOptions options;
  options.world = SessionWorldFrame(detections.data);
  options.bundle.num_threads = 2;
  const CalibrationResult result = CalibrateRig(detections.data, options);
  EXPECT_LT(result.bundle.summary.final_rms_px, 0.3);
  for (size_t c = 0; c < 2; ++c) {
    const BrownConradyIntrinsics& k = result.rig.cameras[c].intrinsics;
    const BrownConradyIntrinsics& t = truth.cameras[c].intrinsics;
    EXPECT_NEAR(k.fx, t.fx, 0.005 * t.fx) << c;
    EXPECT_NEAR(k.fy, t.fy, 0.005 * t.fy) << c;
  }
  // The baseline: camera 1 is 0.12 m to the right of camera 0 (the world), within 2 mm.
  EXPECT_NEAR((result.rig.cameras[1].center_in_world() - Eigen::Vector3d(0.12, 0, 0)).norm(), 0.0,
              0.002);
}

TEST(CalibrateSessionTest, TakesRolesAndIntrinsicsFromTheSessionRigOrTheGivenPrior) {
  Rig truth = testing::SessionTestRig();
  const BoardDefinition board = testing::SessionTestBoard();
  const std::filesystem::path folder = TempFolder("with_rig");
  Rig session_rig = truth;
  session_rig.cameras[1].pod = "pod-a";
  testing::WriteBoardSession(folder, truth, board, testing::SessionTestPoses(board, 4, 3), true,
                             RigToJson(session_rig).dump(2));
  const SessionDetections from_session = DetectInSession(folder, board, std::nullopt);
  EXPECT_EQ(from_session.prior_source, (folder / "rig.json").string());
  ASSERT_EQ(from_session.data.cameras.size(), 2u);
  EXPECT_EQ(from_session.data.cameras[1].pod, "pod-a");
  EXPECT_DOUBLE_EQ(from_session.data.cameras[1].intrinsics.fx, 620.0);
  // A given prior wins; cameras are matched by id when the names differ.
  Rig prior = truth;
  prior.cameras[0].name = "renamed";
  prior.cameras[0].intrinsics.fx = 590.0;
  prior.cameras[1].pod = "pod-b";
  const std::filesystem::path prior_file = folder.parent_path() / "prior.json";
  WriteRigFile(prior_file, prior);
  const SessionDetections from_prior = DetectInSession(folder, board, prior_file);
  EXPECT_EQ(from_prior.prior_source, prior_file.string());
  EXPECT_EQ(from_prior.data.cameras[0].name, "left");  // names stay the session's
  EXPECT_DOUBLE_EQ(from_prior.data.cameras[0].intrinsics.fx, 590.0);
  EXPECT_EQ(from_prior.data.cameras[1].pod, "pod-b");
}

TEST(CalibrateSessionTest, NoBoardInAnyFrameIsNotFound) {
  const Rig truth = testing::SessionTestRig();
  const BoardDefinition board = testing::SessionTestBoard();
  const std::filesystem::path folder = TempFolder("empty");
  testing::WriteBoardSession(folder, truth, board, testing::SessionTestPoses(board, 3, 3), false);
  EXPECT_THROW(DetectInSession(folder, board, std::nullopt), NotFound);
  EXPECT_THROW(DetectInSession(TempFolder("missing"), board, std::nullopt), Error);
}

}  // namespace
}  // namespace footscan
