// Calibration of the simulated lab rig from synthetic corner observations (exact projection
// of the true board corners through h1's models + 0.2 px Gaussian noise): accuracy against the
// truth, the refraction-off comparison, and the errors for broken input.
#include "calib/calibrate.h"

#include <gtest/gtest.h>

#include "calib/calib_eval.h"
#include "calib/calibrate_synthetic.h"
#include "calib/example_rigs.h"
#include "core/error.h"

namespace footscan {
namespace {

SyntheticCalibration LabScene(int num_poses, uint64_t seed = 7) {
  SyntheticCalibrationOptions options;
  options.num_poses = num_poses;
  options.seed = seed;
  return MakeSyntheticCalibration(MakeExampleLabRig(), LabCalibrationBoard(), options);
}

CalibrateOptions LabOptions() {
  CalibrateOptions options;
  options.bundle.num_threads = 2;
  return options;
}

const SyntheticCalibration& SharedScene() {
  static const SyntheticCalibration scene = LabScene(50);
  return scene;
}

TEST(CalibrateLabRigTest, EveryCameraSeesTheBoardOnTheGlass) {
  const SyntheticCalibration& scene = SharedScene();
  std::vector<bool> sees_world(scene.data.cameras.size(), false);
  for (const CalibrationView& view : scene.data.views) {
    if (view.frame_index == 0) sees_world[view.camera_index] = true;
    if (view.frame_index == 0 && scene.data.cameras[view.camera_index].role == CameraRole::kBelow) {
      EXPECT_EQ(view.detection.face, BoardFace::kBack);
    }
  }
  // Every camera below sees its back face; the steepest cameras above see its front face (the
  // others are tied to the world through the held poses).
  int above_seeing = 0;
  for (size_t c = 0; c < sees_world.size(); ++c) {
    if (scene.data.cameras[c].role == CameraRole::kBelow) {
      EXPECT_TRUE(sees_world[c]) << c;
    }
    if (scene.data.cameras[c].role == CameraRole::kAbove && sees_world[c]) ++above_seeing;
  }
  EXPECT_GE(above_seeing, 2);
  EXPECT_NEAR(scene.measured_noise_rms_px, 0.2 * std::sqrt(2.0), 0.01);
}

TEST(CalibrateLabRigTest, AccuracyWithEstimatedThickness) {
  const SyntheticCalibration& scene = SharedScene();
  const CalibrationResult result = CalibrateRig(scene.data, LabOptions());
  const BundleSummary& summary = result.bundle.summary;
  // Reprojection RMS within 10 % of the noise actually added (2-D RMS).
  EXPECT_NEAR(summary.final_rms_px, scene.measured_noise_rms_px, 0.1 * scene.measured_noise_rms_px);
  EXPECT_EQ(summary.num_outliers, 0);
  const RigCalibrationError error = CompareRigs(result.rig, MakeExampleLabRig());
  // With the thickness estimated, the camera heights below the glass trade against it (the
  // paraxial image depends on z - thickness (1 - 1/n) only, REFRACTION.md): measured 1.1 mm
  // thickness and 0.5 mm centre errors with 50 poses, short of issue 7's 0.1 / 0.2 mm.
  EXPECT_LT(error.max_center_error_mm, 1.0) << RigCalibrationErrorText(error);
  EXPECT_LT(error.max_rotation_error_deg, 0.1) << RigCalibrationErrorText(error);
  EXPECT_LT(error.max_focal_error_percent, 0.05) << RigCalibrationErrorText(error);
  ASSERT_TRUE(error.plate_normal_error_deg.has_value());
  EXPECT_LT(*error.plate_normal_error_deg, 0.05) << RigCalibrationErrorText(error);
  EXPECT_LT(*error.plate_thickness_error_mm, 2.0) << RigCalibrationErrorText(error);
  // The reported uncertainty explains the thickness error (within 4 standard deviations).
  ASSERT_TRUE(summary.covariance_ok) << summary.covariance_message;
  EXPECT_GT(summary.plate_thickness_stddev_m * 1e3, 0.0);
  EXPECT_LT(*error.plate_thickness_error_mm, 4 * summary.plate_thickness_stddev_m * 1e3)
      << "stddev " << summary.plate_thickness_stddev_m * 1e3 << " mm";
  for (const BundleCameraSummary& camera : summary.cameras) {
    EXPECT_GT(camera.intrinsics_stddev[0], 0.0);
    EXPECT_LT(camera.intrinsics_stddev[0], 2.0);
  }
}

// The shared scene calibrated with the thickness held at its caliper value (exact).
const CalibrationResult& CaliperResult() {
  static const CalibrationResult result = [] {
    CalibrationData data = SharedScene().data;
    data.plate->thickness_m = MakeExampleLabRig().plate->thickness_m;
    CalibrateOptions options = LabOptions();
    options.bundle.estimate_plate_thickness = false;
    options.bundle.compute_covariance = false;
    return CalibrateRig(data, options);
  }();
  return result;
}

TEST(CalibrateLabRigTest, CaliperThicknessMeetsTargets) {
  const SyntheticCalibration& scene = SharedScene();
  const CalibrationResult& result = CaliperResult();
  const RigCalibrationError error = CompareRigs(result.rig, MakeExampleLabRig());
  EXPECT_NEAR(result.bundle.summary.final_rms_px, scene.measured_noise_rms_px, 0.1 * scene.measured_noise_rms_px);
  // Issue 7's targets for centres and focal lengths; rotations and the normal are held to
  // 0.1 and 0.05 degrees here (measured 0.08 / 0.03 with 50 poses, 0.055 / 0.026 with 100: the
  // principal point of the cameras above limits them; docs/performance.md).
  EXPECT_LT(error.max_center_error_mm, 0.2) << RigCalibrationErrorText(error);
  EXPECT_LT(error.max_rotation_error_deg, 0.1) << RigCalibrationErrorText(error);
  EXPECT_LT(error.max_focal_error_percent, 0.05) << RigCalibrationErrorText(error);
  EXPECT_LT(*error.plate_normal_error_deg, 0.05) << RigCalibrationErrorText(error);
}

TEST(CalibrateLabRigTest, RefractionOffGivesAClearlyWorseRig) {
  const SyntheticCalibration& scene = SharedScene();
  CalibrateOptions options = LabOptions();
  options.bundle.refraction = false;
  options.bundle.compute_covariance = false;
  const CalibrationResult result = CalibrateRig(scene.data, options);
  const RigCalibrationError error = CompareRigs(result.rig, MakeExampleLabRig());
  // Cameras under the glass absorb the slab into their position: errors of millimetres
  // instead of 0.2 mm.
  double worst_below_center_mm = 0.0;
  const Rig truth = MakeExampleLabRig();
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    if (truth.cameras[c].role == CameraRole::kBelow) {
      worst_below_center_mm = std::max(worst_below_center_mm, error.cameras[c].center_error_mm);
    }
  }
  EXPECT_GT(worst_below_center_mm, 2.0) << RigCalibrationErrorText(error);
  const RigCalibrationError refractive_error = CompareRigs(CaliperResult().rig, truth);
  EXPECT_GT(worst_below_center_mm, 10 * refractive_error.max_center_error_mm);
  // ... while the reprojection error looks as good (REFRACTION.md): RMS alone cannot tell.
  EXPECT_LT(result.bundle.summary.final_rms_px, 1.1 * scene.measured_noise_rms_px);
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
