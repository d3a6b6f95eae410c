// The calibration scene reaches every part of every camera's image (edge poses,
// sim/calib_scenes.h), and the geometry it gives allows issue 7's accuracy: observed without
// rendering (sim/calib_scene_observations.h) with the detector's noise and calibrated.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <set>
#include <utility>

#include "calib/calibrate.h"
#include "core/error.h"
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

// The demo's scene (tools/demo.sh: 48 moving poses, seed 3) with edge poses: two of the
// three poses each camera gets above the glass.
CalibSceneOptions DemoScene() {
  CalibSceneOptions options;
  options.moving_poses = 48;
  options.seed = 3;
  options.edge_fraction = 2.0 / 3.0;
  return options;
}

struct Coverage {
  std::vector<std::array<int, 9>> cells;  // per camera: corners per third x third of the image
  std::vector<double> fine;               // per camera: share of 32 x 32 px cells seen
  std::vector<double> border;             // the same within a sixth of the image size of its edges
};

Coverage MeasureCoverage(const CalibrationData& data) {
  Coverage coverage;
  coverage.cells.assign(data.cameras.size(), {});
  std::vector<std::set<std::pair<int, int>>> fine(data.cameras.size());
  for (const CalibrationView& view : data.views) {
    const RigCamera& camera = data.cameras[view.camera_index];
    for (const Eigen::Vector2d& p : view.detection.pixels) {
      const int col = std::min(2, static_cast<int>(3 * p.x() / camera.width));
      const int row = std::min(2, static_cast<int>(3 * p.y() / camera.height));
      ++coverage.cells[view.camera_index][3 * row + col];
      fine[view.camera_index].insert({static_cast<int>(p.x()) / 32, static_cast<int>(p.y()) / 32});
    }
  }
  for (size_t c = 0; c < data.cameras.size(); ++c) {
    const int cols = (data.cameras[c].width + 31) / 32, rows = (data.cameras[c].height + 31) / 32;
    auto in_border = [&](const std::pair<int, int>& cell) {
      return 6 * cell.first < cols || 6 * (cols - 1 - cell.first) < cols || 6 * cell.second < rows ||
             6 * (rows - 1 - cell.second) < rows;
    };
    int border_cells = 0, border_seen = 0;
    for (int i = 0; i < cols; ++i) {
      for (int j = 0; j < rows; ++j) border_cells += in_border({i, j});
    }
    for (const auto& cell : fine[c]) border_seen += in_border(cell);
    coverage.fine.push_back(static_cast<double>(fine[c].size()) / (cols * rows));
    coverage.border.push_back(static_cast<double>(border_seen) / border_cells);
  }
  return coverage;
}

// Every camera sees board corners in each of the 9 cells of a 3 x 3 grid over its image (at
// least 10; measured 13-429), and more of its image border (the 32 px cells within a sixth
// of the image size of its edges; measured 0.37-0.54 per camera, mean 0.45) than without the
// edge poses (0.31-0.42, mean 0.37), observed as the detector would (faces seen within 70 deg,
// 6 corners or more, partial views included).
TEST(CalibSceneCoverage, CornersInEveryPartOfEveryImage) {
  const Rig rig = LabRig();
  const CalibScene scene = MakeCalibScene(rig, DemoScene());
  const Coverage coverage = MeasureCoverage(ObserveCalibScene(rig, scene).data);
  CalibSceneOptions centred = DemoScene();
  centred.edge_fraction = 0.0;
  const Coverage before = MeasureCoverage(ObserveCalibScene(rig, MakeCalibScene(rig, centred)).data);
  int edge_poses = 0;
  for (const CalibBoardPose& pose : scene.poses) edge_poses += pose.edge_quadrant >= 0;
  EXPECT_EQ(edge_poses, 24);  // two of the three poses each of the 12 cameras gets above
  double border = 0.0, border_before = 0.0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    for (int cell = 0; cell < 9; ++cell) {
      EXPECT_GE(coverage.cells[c][cell], 10) << rig.cameras[c].name << " cell " << cell;
    }
    EXPECT_GE(coverage.border[c], 0.33) << rig.cameras[c].name;
    border += coverage.border[c] / rig.cameras.size();
    border_before += before.border[c] / rig.cameras.size();
  }
  EXPECT_GT(border, border_before + 0.05);
}

// The default (edge_fraction 0) draws the scenes of earlier sessions: no edge pose.
TEST(CalibSceneCoverage, NoEdgePosesByDefault) {
  CalibSceneOptions options;
  options.moving_poses = 24;
  const CalibScene scene = MakeCalibScene(LabRig(), options);
  for (const CalibBoardPose& pose : scene.poses) EXPECT_EQ(pose.edge_quadrant, -1);
}

// An edge pose shows its aimed camera part of the board over the image corner it was drawn
// for, tilted 30-45 deg from facing the camera.
TEST(CalibSceneCoverage, EdgePosesReachTheirImageCorner) {
  const Rig rig = LabRig();
  const CalibSceneOptions options = DemoScene();
  const CalibScene scene = MakeCalibScene(rig, options);
  const BoardDefinition& board = scene.boards.front();
  for (const CalibBoardPose& pose : scene.poses) {
    if (pose.edge_quadrant < 0) continue;
    const RigCamera& camera = rig.Camera(pose.aimed_at);
    std::vector<Eigen::Vector2d> pixels;
    const int seen = CornersInView(rig, camera, board, BoardFace::kFront, pose.world_from_board,
                                   options.image_margin_px, &pixels);
    EXPECT_GE(seen, 0.4 * board.NumCorners()) << "frameset " << pose.frameset;
    bool in_corner = false;
    for (const Eigen::Vector2d& p : pixels) {
      in_corner |= (pose.edge_quadrant & 1 ? p.x() > 2.0 / 3 * camera.width : p.x() < camera.width / 3.0) &&
                   (pose.edge_quadrant & 2 ? p.y() > 2.0 / 3 * camera.height : p.y() < camera.height / 3.0);
    }
    EXPECT_TRUE(in_corner) << "frameset " << pose.frameset;
    const Eigen::Vector3d normal = pose.world_from_board.rotation * Eigen::Vector3d(0, 0, -1);
    const Eigen::Vector3d center =
        pose.world_from_board * Eigen::Vector3d(0.5 * board.PatternWidth(), 0.5 * board.PatternHeight(), 0);
    const double tilt = std::acos(normal.dot((camera.center_in_world() - center).normalized()));
    EXPECT_GT(tilt, options.edge_min_tilt_rad - 0.02) << "frameset " << pose.frameset;
    EXPECT_LT(tilt, options.edge_max_tilt_rad + 0.02) << "frameset " << pose.frameset;
  }
}

// Without noise the observations are the true projections (the scene's own CornersInView), the
// board on the glass at frameset 0 is seen from below by its back face; noise is as asked.
TEST(CalibSceneObservations, TrueProjectionsPlusNoise) {
  const Rig rig = LabRig();
  CalibSceneOptions scene_options;
  scene_options.moving_poses = 12;
  const CalibScene scene = MakeCalibScene(rig, scene_options);
  CalibObservationOptions options;
  options.noise_px = 0.0;
  const CalibObservations exact = ObserveCalibScene(rig, scene, options);
  ASSERT_FALSE(exact.data.views.empty());
  EXPECT_EQ(exact.noise_rms_px, 0.0);
  EXPECT_EQ(exact.data.num_frames, static_cast<int>(scene.poses.size()));
  for (const CalibrationView& view : exact.data.views) {
    const RigCamera& camera = rig.cameras[view.camera_index];
    std::vector<Eigen::Vector2d> pixels;
    std::vector<int> ids;
    CornersInView(rig, camera, scene.boards.front(), view.detection.face,
                  scene.poses[view.frame_index].world_from_board, options.margin_px, &pixels, &ids);
    ASSERT_EQ(ids, view.detection.corner_ids);
    for (size_t i = 0; i < pixels.size(); ++i) EXPECT_EQ(pixels[i], view.detection.pixels[i]);
    if (view.frame_index == 0 && camera.role == CameraRole::kBelow) {
      EXPECT_EQ(view.detection.face, BoardFace::kBack);
    }
  }
  options.noise_px = 0.12;
  const CalibObservations noisy = ObserveCalibScene(rig, scene, options);
  EXPECT_NEAR(noisy.noise_rms_px, 0.12 * std::sqrt(2.0), 0.01);
  options.max_view_angle_deg = 0.0;
  EXPECT_THROW(ObserveCalibScene(rig, scene, options), InvalidArgument);
}

}  // namespace
}  // namespace footscan
