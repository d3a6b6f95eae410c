// CompareDetectionsWithTruth on synthetic detections of the lab rig (exact projections of the
// true board corners, across the glass where the ray crosses it): without noise every error is
// zero; a known offset added to one camera's corners is found as that camera's bias and in
// its kind of view, and a corner moved 3 px counts as far.
#include "calib/detection_truth.h"

#include <gtest/gtest.h>

#include "calib/calibrate_synthetic.h"
#include "calib/example_rigs.h"
#include "core/error.h"

namespace footscan {
namespace {

struct Scene {
  Rig truth = MakeExampleLabRig();
  SyntheticCalibration synthetic;
  std::vector<std::optional<Rigid3d>> poses;
};

Scene MakeScene() {
  Scene scene;
  SyntheticCalibrationOptions options;
  options.num_poses = 16;
  options.noise_px = 0.0;
  options.seed = 5;
  scene.synthetic = MakeSyntheticCalibration(scene.truth, LabCalibrationBoard(), options);
  for (const Rigid3d& pose : scene.synthetic.world_from_board) scene.poses.emplace_back(pose);
  return scene;
}

TEST(DetectionTruthTest, ExactDetectionsHaveNoError) {
  const Scene scene = MakeScene();
  const DetectionTruthReport report =
      CompareDetectionsWithTruth(scene.synthetic.data, scene.truth, scene.poses);
  EXPECT_EQ(report.num_views, static_cast<int>(scene.synthetic.data.views.size()));
  EXPECT_GT(report.all.num_corners, 1000);
  EXPECT_EQ(report.all.num_corners,
            report.direct.num_corners + report.upward.num_corners + report.downward.num_corners);
  // Every kind of view occurs: cameras below through the glass, cameras above down through it.
  EXPECT_GT(report.upward.num_corners, 100);
  EXPECT_GT(report.downward.num_corners, 100);
  EXPECT_LT(report.all.max_px, 1e-6);
  EXPECT_LT(report.all.rms_px, 1e-6);
  EXPECT_EQ(report.all.num_far, 0);
}

TEST(DetectionTruthTest, OffsetOfOneCameraIsItsBias) {
  Scene scene = MakeScene();
  // The first camera below the glass: all its views look up through the glass (or at boards
  // under it directly).
  int below = -1;
  for (size_t c = 0; c < scene.synthetic.data.cameras.size(); ++c) {
    if (below < 0 && scene.synthetic.data.cameras[c].role == CameraRole::kBelow) below = static_cast<int>(c);
  }
  ASSERT_GE(below, 0);
  const Eigen::Vector2d offset(0.3, -0.2);
  bool moved_one = false;
  for (CalibrationView& view : scene.synthetic.data.views) {
    if (view.camera_index != below) continue;
    for (Eigen::Vector2d& pixel : view.detection.pixels) pixel += offset;
    if (!moved_one) {
      view.detection.pixels[0] += Eigen::Vector2d(3.0, 0.0);  // 3.3 px off in all
      moved_one = true;
    }
  }
  const DetectionTruthReport report =
      CompareDetectionsWithTruth(scene.synthetic.data, scene.truth, scene.poses);
  const DetectionCameraTruth& camera = report.cameras[below];
  const int n = camera.all.num_corners;
  ASSERT_GT(n, 50);
  // Mean: the offset plus the one corner's 3 px over n corners.
  EXPECT_NEAR(camera.all.mean_px.x(), 0.3 + 3.0 / n, 1e-6);
  EXPECT_NEAR(camera.all.mean_px.y(), -0.2, 1e-6);
  EXPECT_NEAR(camera.all.median_px, offset.norm(), 1e-6);
  EXPECT_NEAR(camera.all.rms_px, offset.norm(), 1e-6);  // the far corner is left out
  EXPECT_EQ(camera.all.num_far, 1);
  EXPECT_NEAR(camera.all.max_px, (offset + Eigen::Vector2d(3.0, 0.0)).norm(), 1e-6);
  EXPECT_GT(camera.max_view_bias_px, offset.norm() - 1e-6);
  EXPECT_EQ(camera.all.num_corners, camera.direct.num_corners + camera.through.num_corners);
  EXPECT_GT(camera.through.num_corners, 0);
  // The other cameras are untouched.
  for (size_t c = 0; c < report.cameras.size(); ++c) {
    if (static_cast<int>(c) != below) {
      EXPECT_LT(report.cameras[c].all.max_px, 1e-6) << c;
    }
  }
  const nlohmann::json json = DetectionTruthJson(report);
  EXPECT_EQ(json["cameras"][below]["all"]["num_far"], 1);
  EXPECT_NEAR(json["cameras"][below]["all"]["mean_px"][1].get<double>(), -0.2, 1e-6);
  EXPECT_NE(DetectionTruthText(report).find(camera.name), std::string::npos);
}

TEST(DetectionTruthTest, MissingCameraAndWrongFrameCountAreErrors) {
  Scene scene = MakeScene();
  Rig truth = scene.truth;
  truth.cameras.pop_back();
  EXPECT_THROW(CompareDetectionsWithTruth(scene.synthetic.data, truth, scene.poses), InvalidArgument);
  scene.poses.pop_back();
  EXPECT_THROW(CompareDetectionsWithTruth(scene.synthetic.data, scene.truth, scene.poses),
               InvalidArgument);
}

}  // namespace
}  // namespace footscan
