// The accuracy the demo's calibration scene allows (issue 7): the 48-pose lab scene of
// sim/calib_scenes.h (seed 3) observed without rendering (sim/calib_scene_observations.h:
// true projections through the glass + 0.12 px per axis, the detector's 0.17 px RMS; every
// face seen within 70 deg, partial views of 6 corners and more, as ObserveCalibScene gives
// them) and calibrated by CalibrateRig from the glass plate's nominal thickness (0.5 mm off).
// Before session 6 these observations did not converge (5.8-8 px after the first adjustment,
// cameras below 4-5 mm off, docs/calibration.md): the bundle adjustment could not move a
// board lying on the glass into it by the noise (its projection failed below the top), and
// the chained start took the views through the glass for pinhole views.
#include <gtest/gtest.h>

#include "calib/calib_eval.h"
#include "calib/calibrate.h"
#include "sim/calib_scene_observations.h"
#include "sim/calib_scenes.h"
#include "sim/rig_layouts.h"

namespace footscan {
namespace {

Rig LabRig() {
  RigLayoutOptions options;
  options.above_projectors = 0;
  options.below_projectors = 0;
  return MakeRigLayout(options).rig;
}

struct Scene {
  CalibScene scene;
  CalibObservations observations;
};

// The demo's scene (tools/demo.sh: 48 moving poses, seed 3), with `edge_fraction` of each
// camera's poses above the glass over an image corner.
Scene DemoScene(const Rig& rig, double edge_fraction) {
  CalibSceneOptions options;
  options.moving_poses = 48;
  options.seed = 3;
  options.edge_fraction = edge_fraction;
  Scene scene;
  scene.scene = MakeCalibScene(rig, options);
  scene.observations = ObserveCalibScene(rig, scene.scene);
  scene.observations.data.plate->thickness_m += 0.5e-3;  // the nominal thickness is off
  return scene;
}

CalibrateOptions TestOptions() {
  CalibrateOptions options;
  options.bundle.num_threads = 2;
  return options;
}

// The chained start only and one adjustment iteration: what the start gives, without the rest.
CalibrateOptions OneIterationOptions() {
  CalibrateOptions options = TestOptions();
  options.consensus_rounds = 0;
  options.bundle.max_iterations = 1;
  options.bundle.outlier_rounds = 0;
  options.bundle.compute_covariance = false;
  return options;
}

int NumCorners(const CalibrationData& data) {
  int corners = 0;
  for (const CalibrationView& view : data.views) corners += static_cast<int>(view.detection.size());
  return corners;
}

// Converges to the noise (RMS within 10 % of it, no outlier) and meets issue 7's targets but
// the rotations, which 48 poses do not reach (measured 0.035 deg; 72 poses with edge poses
// reach 0.021, docs/calibration.md).
void ExpectConverges(const Scene& scene, const Rig& truth, double max_rotation_deg) {
  const CalibrationResult result = CalibrateRig(scene.observations.data, TestOptions());
  const BundleSummary& summary = result.bundle.summary;
  const double noise = scene.observations.noise_rms_px;
  EXPECT_NEAR(summary.final_rms_px, noise, 0.1 * noise);
  EXPECT_LE(summary.num_outliers, NumCorners(scene.observations.data) / 200);
  const RigCalibrationError error = CompareRigs(result.rig, truth);
  const std::string text = RigCalibrationErrorText(error);
  EXPECT_LT(error.max_center_error_mm, 0.2) << text;
  EXPECT_LT(error.max_rotation_error_deg, max_rotation_deg) << text;
  EXPECT_LT(error.max_focal_error_percent, 0.05) << text;
  ASSERT_TRUE(error.plate_normal_error_deg.has_value());
  EXPECT_LT(*error.plate_normal_error_deg, 0.02) << text;
  EXPECT_LT(*error.plate_thickness_error_mm, 0.1) << text;
}

// Measured (14 Dec 2026): RMS 0.1694 / noise 0.1707 px, 0 outliers of 17118, centres 0.087 mm,
// rotations 0.035 deg, focal 0.016 %, normal 0.017 deg, thickness 0.018 mm.
TEST(CalibSceneAccuracy, DemoSceneConverges) {
  const Rig truth = LabRig();
  ExpectConverges(DemoScene(truth, 0.0), truth, 0.045);
}

// Measured: RMS 0.1698 / 0.1712 px, 0 outliers of 14878, centres 0.079 mm, rotations 0.033
// deg, focal 0.024 %, normal 0.009 deg, thickness 0.009 mm.
TEST(CalibSceneAccuracy, DemoSceneWithEdgePosesConverges) {
  const Rig truth = LabRig();
  ExpectConverges(DemoScene(truth, 2.0 / 3.0), truth, 0.045);
}

// The refractive refinement of the views through the glass (calib/refractive_pnp.h) starts
// the adjustment near the solution: initial RMS 0.87 px instead of 6.96 px from the pinhole
// PnP poses (measured), as the cameras below start within about a millimetre instead of 4-5.
TEST(CalibSceneAccuracy, RefractiveInitialisationStartsNearTheSolution) {
  const Rig truth = LabRig();
  const Scene scene = DemoScene(truth, 0.0);
  CalibrateOptions options = OneIterationOptions();
  const double refractive = CalibrateRig(scene.observations.data, options).bundle.summary.initial_rms_px;
  options.glass_init_rounds = 0;
  const double pinhole = CalibrateRig(scene.observations.data, options).bundle.summary.initial_rms_px;
  EXPECT_LT(refractive, 1.5);
  EXPECT_GT(pinhole, 4.0);
}

// A board lying on the glass (not the world's) started exactly on the top surface: before
// session 6 every step that moved a corner below the top failed to project and Levenberg-
// Marquardt stood still (the thickness stayed 0.5 mm off); now it converges from there.
TEST(CalibSceneAccuracy, AdjustmentMovesBoardsLyingOnTheGlass) {
  const Rig truth = LabRig();
  const Scene scene = DemoScene(truth, 0.0);
  CalibrateOptions options = OneIterationOptions();
  BundleInput input = CalibrateRig(scene.observations.data, options).input;
  int on_glass = 0;
  for (size_t c = 0; c < truth.cameras.size(); ++c) input.cameras[c] = truth.cameras[c];
  for (const CalibBoardPose& pose : scene.scene.poses) {
    input.world_from_board[pose.frameset] = pose.world_from_board;
    input.pose_below_glass[pose.frameset] = pose.below_glass;
    on_glass += pose.on_glass && pose.frameset != 0;
  }
  ASSERT_GE(on_glass, 2);
  BundleOptions bundle = options.bundle;
  bundle.max_iterations = 100;
  const BundleResult result = RunBundleAdjustment(input, bundle);
  EXPECT_NEAR(result.summary.final_rms_px, scene.observations.noise_rms_px,
              0.1 * scene.observations.noise_rms_px);
  ASSERT_TRUE(result.plate.has_value());
  EXPECT_LT(std::abs(result.plate->thickness_m - truth.plate->thickness_m), 0.1e-3);
}

}  // namespace
}  // namespace footscan
