// RefineByConsensus on synthetic views of the lab rig: a board pose and a camera chained
// through a bad view (centimetres and degrees off) are replaced by the transforms their other
// views agree on; the fixed pose is never touched.
#include "calib/view_consensus.h"

#include <gtest/gtest.h>

#include "calib/calibrate_synthetic.h"
#include "calib/example_rigs.h"

namespace footscan {
namespace {

TEST(ViewConsensusTest, BadlyChainedPoseAndCameraAreReplaced) {
  const Rig truth = MakeExampleLabRig();
  SyntheticCalibrationOptions options;
  options.num_poses = 20;
  options.noise_px = 0.0;
  const SyntheticCalibration scene = MakeSyntheticCalibration(truth, LabCalibrationBoard(), options);
  BundleInput input;
  input.cameras = truth.cameras;
  input.world_from_board = scene.world_from_board;
  input.fixed_pose = 0;
  // One edge per view with its exact relative pose, as a perfect PnP would give.
  std::vector<ViewGraphEdge> edges;
  std::vector<int> views_of_pose(scene.world_from_board.size(), 0);
  for (const CalibrationView& view : scene.data.views) {
    edges.push_back({view.camera_index, view.frame_index,
                     truth.cameras[view.camera_index].cam_from_world *
                         scene.world_from_board[view.frame_index],
                     static_cast<int>(view.detection.size())});
    ++views_of_pose[view.frame_index];
  }
  int pose = 1;
  while (views_of_pose[pose] < 3) ++pose;
  const Rigid3d bad = Rigid3d::FromAngleAxis(Eigen::Vector3d(0.0, 0.05, 0.02), Eigen::Vector3d(0.03, -0.02, 0.01));
  input.world_from_board[pose] = bad * input.world_from_board[pose];
  input.cameras[4].cam_from_world = input.cameras[4].cam_from_world * bad;
  input.world_from_board[0] = bad * input.world_from_board[0];  // fixed: must stay
  const Rigid3d fixed_before = input.world_from_board[0];
  const ConsensusSummary summary = RefineByConsensus(scene.data, edges, 3, &input);
  EXPECT_GT(summary.initial_median_px, 1.0);
  EXPECT_GE(summary.num_changed, 2);
  const Rigid3d pose_error = input.world_from_board[pose] * scene.world_from_board[pose].Inverse();
  EXPECT_LT(pose_error.translation.norm(), 1e-9);
  EXPECT_LT(Eigen::AngleAxisd(pose_error.rotation).angle(), 1e-9);
  const Rigid3d camera_error = input.cameras[4].cam_from_world * truth.cameras[4].cam_from_world.Inverse();
  EXPECT_LT(camera_error.translation.norm(), 1e-9);
  EXPECT_LT(Eigen::AngleAxisd(camera_error.rotation).angle(), 1e-9);
  EXPECT_LT((input.world_from_board[0].translation - fixed_before.translation).norm(), 1e-15);
}

}  // namespace
}  // namespace footscan
