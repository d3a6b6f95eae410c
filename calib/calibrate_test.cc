// Calibration of the simulated lab rig from synthetic corner observations (exact projection
// of the true board corners through the camera models, across the glass where the ray crosses
// it, + 0.2 px Gaussian noise per axis): accuracy against the truth, why the boards under the
// glass are needed, the refraction-off comparison, and the errors for broken input.
#include "calib/calibrate.h"

#include <gtest/gtest.h>

#include "calib/calib_eval.h"
#include "calib/calibrate_synthetic.h"
#include "calib/example_rigs.h"
#include "core/error.h"

namespace footscan {
namespace {

// Corner noise of 0.2 px RMS (2-D, as the reprojection RMS is measured): 0.2 / sqrt(2) per axis.
constexpr double kNoisePerAxisPx = 0.2 / 1.4142135623730951;

SyntheticCalibration LabScene(int num_poses, uint64_t seed = 7) {
  SyntheticCalibrationOptions options;
  options.num_poses = num_poses;
  options.seed = seed;
  options.noise_px = kNoisePerAxisPx;
  return MakeSyntheticCalibration(MakeExampleLabRig(), LabCalibrationBoard(), options);
}

CalibrateOptions LabOptions() {
  CalibrateOptions options;
  options.bundle.num_threads = 2;
  return options;
}

// Issue 7's scale: 200 board poses (a quarter of them held under the glass), 0.2 px corner
// noise (2-D RMS).
const SyntheticCalibration& SharedScene() {
  static const SyntheticCalibration scene = LabScene(200);
  return scene;
}

const CalibrationResult& SharedResult() {
  static const CalibrationResult result = CalibrateRig(SharedScene().data, LabOptions());
  return result;
}

TEST(CalibrateLabRigTest, EveryCameraSeesTheBoardOnTheGlassAndUnderIt) {
  const SyntheticCalibration& scene = SharedScene();
  const Rig truth = MakeExampleLabRig();
  std::vector<bool> sees_world(scene.data.cameras.size(), false);
  std::vector<int> under_glass_views(scene.data.cameras.size(), 0);
  for (const CalibrationView& view : scene.data.views) {
    const bool below_camera = scene.data.cameras[view.camera_index].role == CameraRole::kBelow;
    if (view.frame_index == 0) sees_world[view.camera_index] = true;
    if (view.frame_index == 0 && below_camera) {
      EXPECT_EQ(view.detection.face, BoardFace::kBack);
    }
    const Eigen::Vector3d center = scene.world_from_board[view.frame_index].translation;
    if (center.z() < -truth.plate->thickness_m) {
      ++under_glass_views[view.camera_index];
      // Under the glass the front face is up (seen through the glass), the back face down.
      EXPECT_EQ(view.detection.face, below_camera ? BoardFace::kBack : BoardFace::kFront);
    }
  }
  // Every camera below sees its back face; the steepest cameras above see its front face (the
  // others are tied to the world through the held poses). Every camera sees boards held
  // under the glass: from above through the glass at steep incidence.
  int above_seeing = 0;
  for (size_t c = 0; c < sees_world.size(); ++c) {
    if (scene.data.cameras[c].role == CameraRole::kBelow) {
      EXPECT_TRUE(sees_world[c]) << c;
    }
    if (scene.data.cameras[c].role == CameraRole::kAbove && sees_world[c]) ++above_seeing;
    EXPECT_GE(under_glass_views[c], 5) << scene.data.cameras[c].name;
  }
  EXPECT_GE(above_seeing, 2);
  EXPECT_NEAR(scene.measured_noise_rms_px, 0.2, 0.005);
}

TEST(CalibrateLabRigTest, AccuracyWithEstimatedThickness) {
  const SyntheticCalibration& scene = SharedScene();
  const CalibrationResult& result = SharedResult();
  const BundleSummary& summary = result.bundle.summary;
  // Reprojection RMS within 10 % of the noise actually added (2-D RMS).
  EXPECT_NEAR(summary.final_rms_px, scene.measured_noise_rms_px, 0.1 * scene.measured_noise_rms_px);
  EXPECT_EQ(summary.num_outliers, 0);
  const RigCalibrationError error = CompareRigs(result.rig, MakeExampleLabRig());
  // Issue 7's targets, the thickness estimated (the boards under the glass make it observable;
  // the nominal is 0.5 mm off). Measured: centres 0.043 mm, rotations 0.015 deg, focal
  // 0.010 %, normal 0.009 deg, thickness 0.023 mm. The rotations have the least margin: a
  // camera's pan trades against its principal point and tangential distortion (at 0.2 px per
  // axis they reach 0.021-0.024 deg; docs/calibration.md).
  EXPECT_LT(error.max_center_error_mm, 0.2) << RigCalibrationErrorText(error);
  EXPECT_LT(error.max_rotation_error_deg, 0.02) << RigCalibrationErrorText(error);
  EXPECT_LT(error.max_focal_error_percent, 0.05) << RigCalibrationErrorText(error);
  ASSERT_TRUE(error.plate_normal_error_deg.has_value());
  EXPECT_LT(*error.plate_normal_error_deg, 0.02) << RigCalibrationErrorText(error);
  EXPECT_LT(*error.plate_thickness_error_mm, 0.1) << RigCalibrationErrorText(error);
  // The reported uncertainty explains the thickness error (within 4 standard deviations).
  ASSERT_TRUE(summary.covariance_ok) << summary.covariance_message;
  EXPECT_GT(summary.plate_thickness_stddev_m * 1e3, 0.0);
  EXPECT_LT(summary.plate_thickness_stddev_m * 1e3, 0.05);
  EXPECT_LT(*error.plate_thickness_error_mm, 4 * summary.plate_thickness_stddev_m * 1e3)
      << "stddev " << summary.plate_thickness_stddev_m * 1e3 << " mm";
  for (const BundleCameraSummary& camera : summary.cameras) {
    EXPECT_GT(camera.intrinsics_stddev[0], 0.0);
    EXPECT_LT(camera.intrinsics_stddev[0], 0.5);
  }
}

// Without boards under the glass the thickness trades against the heights of the cameras
// below (the paraxial image depends on z - thickness (1 - 1/n) only, REFRACTION.md): its
// standard deviation grows from hundredths of a millimetre to millimetres.
TEST(CalibrateLabRigTest, ThicknessNeedsBoardsUnderTheGlass) {
  SyntheticCalibrationOptions options;
  options.num_poses = 40;
  options.noise_px = kNoisePerAxisPx;
  options.below_fraction = 0.0;
  const SyntheticCalibration above_only =
      MakeSyntheticCalibration(MakeExampleLabRig(), LabCalibrationBoard(), options);
  options.below_fraction = 0.25;
  const SyntheticCalibration with_below =
      MakeSyntheticCalibration(MakeExampleLabRig(), LabCalibrationBoard(), options);
  const BundleSummary above_summary = CalibrateRig(above_only.data, LabOptions()).bundle.summary;
  const BundleSummary below_summary = CalibrateRig(with_below.data, LabOptions()).bundle.summary;
  ASSERT_TRUE(above_summary.covariance_ok && below_summary.covariance_ok);
  EXPECT_GT(above_summary.plate_thickness_stddev_m * 1e3, 1.0);
  EXPECT_LT(below_summary.plate_thickness_stddev_m * 1e3, 0.1);
}

TEST(CalibrateLabRigTest, RefractionOffGivesAClearlyWorseRig) {
  const SyntheticCalibration& scene = SharedScene();
  CalibrateOptions options = LabOptions();
  options.bundle.refraction = false;
  options.bundle.compute_covariance = false;
  const CalibrationResult result = CalibrateRig(scene.data, options);
  const Rig truth = MakeExampleLabRig();
  const RigCalibrationError error = CompareRigs(result.rig, truth);
  const RigCalibrationError refractive_error = CompareRigs(SharedResult().rig, truth);
  // Cameras under the glass absorb the slab into their position: errors of millimetres
  // instead of hundredths.
  double worst_below_center_mm = 0.0;
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    if (truth.cameras[c].role == CameraRole::kBelow) {
      worst_below_center_mm = std::max(worst_below_center_mm, error.cameras[c].center_error_mm);
    }
  }
  EXPECT_GT(worst_below_center_mm, 2.0) << RigCalibrationErrorText(error);
  EXPECT_GT(worst_below_center_mm, 10 * refractive_error.max_center_error_mm);
  EXPECT_GT(error.max_rotation_error_deg, 3 * refractive_error.max_rotation_error_deg);
  // The cameras above seeing the boards under the glass through it cannot explain them by a
  // pinhole: the reprojection error grows too.
  EXPECT_GT(result.bundle.summary.final_rms_px, 1.2 * SharedResult().bundle.summary.final_rms_px);
}

TEST(CalibrateLabRigTest, DisconnectedCamerasAreNamed) {
  SyntheticCalibration scene = LabScene(12, 11);
  // Give the cameras below their own board poses, seen by no camera above and not the one on
  // the glass: they cannot be tied to the world.
  const int frames = scene.data.num_frames;
  std::vector<CalibrationView> views;
  for (CalibrationView view : scene.data.views) {
    if (scene.data.cameras[view.camera_index].role == CameraRole::kBelow) {
      if (view.frame_index == 0) continue;
      view.frame_index += frames;
    }
    views.push_back(view);
  }
  scene.data.views = views;
  scene.data.num_frames = 2 * frames;
  try {
    CalibrateRig(scene.data, LabOptions());
    FAIL() << "expected FailedPrecondition";
  } catch (const FailedPrecondition& error) {
    const std::string message = error.what();
    for (const RigCamera& camera : scene.data.cameras) {
      const bool named = message.find(camera.name) != std::string::npos;
      EXPECT_EQ(named, camera.role == CameraRole::kBelow) << camera.name << ": " << message;
    }
  }
}

TEST(CalibrateLabRigTest, MissingBoardOnGlassAndNoDetectionsAreErrors) {
  SyntheticCalibration scene = LabScene(8, 3);
  CalibrateOptions options = LabOptions();
  options.world_frame_index = 100;
  EXPECT_THROW(CalibrateRig(scene.data, options), FailedPrecondition);
  scene.data.views.clear();
  EXPECT_THROW(CalibrateRig(scene.data, LabOptions()), NotFound);
}

}  // namespace
}  // namespace footscan
namespace footscan {
TEST(CalibrateLabRigTest, BackCornersAreFrontFromBackOfFaceCorners) {
  const BoardDefinition board = LabCalibrationBoard();
  const auto face = BoardCornerPositions(board, BoardFace::kFront);
  const auto back = BoardCornerPositions(board, BoardFace::kBack);
  const Rigid3d front_from_back = FrontFromBack(board);
  for (size_t i = 0; i < face.size(); ++i) EXPECT_LT((front_from_back * face[i] - back[i]).norm(), 1e-12) << i;
}
}  // namespace footscan
