#include "sim/calib_scenes.h"

#include <gtest/gtest.h>

#include <map>

#include "calib/plate_crossing.h"
#include "core/error.h"
#include "sim/rig_layouts.h"

namespace footscan {
namespace {

RigLayoutOptions NoProjectors() {
  RigLayoutOptions options;
  options.above_projectors = 0;
  options.below_projectors = 0;
  return options;
}

// Every camera of the lab rig sees at least 8 full boards (96 moving poses, 72 above the glass
// over 12 cameras, 24 under it over the 8 cameras above), through the glass where it lies
// between them.
TEST(CalibScenes, EveryCameraSeesFullBoards) {
  const Rig rig = MakeRigLayout(NoProjectors()).rig;
  const CalibScene scene = MakeCalibScene(rig);
  ASSERT_EQ(scene.poses.size(), 96u + 3u);
  for (const RigCamera& camera : rig.cameras) {
    EXPECT_GE(scene.FullViews(camera.id), 8) << camera.name;
  }
  // The ground truth is what the camera models say: re-check every sighting.
  for (const BoardSighting& s : scene.sightings) {
    const CalibBoardPose& pose = scene.poses[s.frameset];
    EXPECT_TRUE(SeesFullBoard(rig, rig.Camera(s.camera), scene.Board(pose.board_id), s.face,
                              pose.world_from_board, 10.0));
  }
  // Moving boards stay above the glass, or under its bottom (12 mm) by at least 10 mm.
  int below = 0;
  for (const CalibBoardPose& pose : scene.poses) {
    if (pose.on_glass) continue;
    below += pose.below_glass;
    for (const Eigen::Vector3d& corner : BoardCornerPositions(scene.Board(pose.board_id))) {
      if (pose.below_glass) {
        EXPECT_LT((pose.world_from_board * corner).z(), -0.022);
      } else {
        EXPECT_GT((pose.world_from_board * corner).z(), 0.0);
      }
    }
  }
  EXPECT_EQ(below, 24);
}

// A board under the glass is seen whole through the glass by the camera above it was aimed
// at, and at least half of its back face's corners by a camera below in most poses (the
// cameras below are only 0.26-0.33 m away: the board is rarely whole in their view); every
// camera above gets 3 such poses.
TEST(CalibScenes, BoardsUnderTheGlassSeenFromAboveAndBelow) {
  const Rig rig = MakeRigLayout(NoProjectors()).rig;
  const CalibScene scene = MakeCalibScene(rig);
  std::map<camera_id_t, int> aimed;
  int seen_below = 0;
  for (const CalibBoardPose& pose : scene.poses) {
    if (!pose.below_glass) continue;
    ++aimed[pose.aimed_at];
    EXPECT_EQ(rig.Camera(pose.aimed_at).role, CameraRole::kAbove);
    bool aimed_sees = false, below_sees = false;
    for (const BoardSighting& s : scene.sightings) {
      if (s.frameset != pose.frameset) continue;
      aimed_sees |= s.camera == pose.aimed_at && s.face == BoardFace::kFront;
      below_sees |= rig.Camera(s.camera).role == CameraRole::kBelow && s.face == BoardFace::kBack;
    }
    EXPECT_TRUE(aimed_sees) << "frameset " << pose.frameset;
    const BoardDefinition& board = scene.Board(pose.board_id);
    for (const RigCamera& camera : rig.cameras) {
      if (camera.role != CameraRole::kBelow) continue;
      int inside = 0;
      for (const Eigen::Vector3d& corner : BoardCornerPositions(board, BoardFace::kBack)) {
        const ProjectionResult p = ProjectAcrossPlate(camera, &*rig.plate, pose.world_from_board * corner);
        inside += p.ok() && camera.Pinhole().InImage(p.pixel, 5.0);
      }
      below_sees |= 2 * inside >= board.NumCorners();
    }
    seen_below += below_sees;
  }
  EXPECT_EQ(aimed.size(), 8u);
  for (const auto& [camera, count] : aimed) EXPECT_EQ(count, 3) << camera;
  EXPECT_GE(seen_below, 16);  // of 24
}

// Frameset 0 is the board on the marks: centred on the plate, yaw 0 (the calibration's world).
TEST(CalibScenes, FirstFramesetIsTheBoardOnTheMarks) {
  const Rig rig = MakeRigLayout(NoProjectors()).rig;
  const CalibScene scene = MakeCalibScene(rig);
  ASSERT_FALSE(scene.poses.empty());
  const CalibBoardPose& world = scene.poses.front();
  EXPECT_TRUE(world.on_glass);
  const Rigid3d expected =
      BoardLyingOnGlass(scene.Board(world.board_id), Eigen::Vector2d::Zero(), 0.0);
  EXPECT_LT((world.world_from_board.translation - expected.translation).norm(), 1e-15);
  EXPECT_LT(world.world_from_board.rotation.angularDistance(expected.rotation), 1e-15);
  EXPECT_EQ(scene.boards.size(), 1u);  // one double-sided board in every role
}

// The board on the glass: its back face lies on the top surface and is seen from below by
// every camera under the pod it lies over, its front from above.
TEST(CalibScenes, GlassBoardSeenFromAboveAndBelow) {
  const Rig rig = MakeRigLayout(NoProjectors()).rig;
  const CalibScene scene = MakeCalibScene(rig);
  int below_views = 0, above_views = 0;
  for (const CalibBoardPose& pose : scene.poses) {
    if (!pose.on_glass) continue;
    const BoardDefinition& board = scene.Board(pose.board_id);
    for (const Eigen::Vector3d& corner : BoardCornerPositions(board, BoardFace::kBack)) {
      EXPECT_NEAR((pose.world_from_board * corner).z(), 0.0, 1e-12);
    }
    for (const BoardSighting& s : scene.sightings) {
      if (s.frameset != pose.frameset) continue;
      const RigCamera& camera = rig.Camera(s.camera);
      EXPECT_EQ(s.face, camera.role == CameraRole::kBelow ? BoardFace::kBack : BoardFace::kFront);
      (camera.role == CameraRole::kBelow ? below_views : above_views)++;
    }
  }
  EXPECT_GE(below_views, 4);  // each of the 4 cameras below sees it at least once
  EXPECT_GE(above_views, 4);
  for (const RigCamera& camera : rig.cameras) {
    if (camera.role != CameraRole::kBelow) continue;
    bool seen = false;
    for (const BoardSighting& s : scene.sightings) {
      seen |= s.camera == camera.id && scene.poses[s.frameset].on_glass;
    }
    EXPECT_TRUE(seen) << camera.name;
  }
}

TEST(CalibScenes, Seeded) {
  const Rig rig = MakeRigLayout(NoProjectors()).rig;
  CalibSceneOptions options;
  options.moving_poses = 24;
  const CalibScene a = MakeCalibScene(rig, options);
  const CalibScene b = MakeCalibScene(rig, options);
  options.seed = 2;
  const CalibScene c = MakeCalibScene(rig, options);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  double same = 0.0, different = 0.0;
  for (size_t k = 0; k < a.poses.size(); ++k) {
    same = std::max(same, (a.poses[k].world_from_board.translation -
                           b.poses[k].world_from_board.translation).norm());
    different = std::max(different, (a.poses[k].world_from_board.translation -
                                     c.poses[k].world_from_board.translation).norm());
  }
  EXPECT_EQ(same, 0.0);
  EXPECT_GT(different, 0.01);
}

TEST(CalibScenes, ImpossibleBoardNamesTheCamera) {
  const Rig rig = MakeRigLayout(NoProjectors()).rig;
  CalibSceneOptions options;
  options.moving_board.square_size_m = 0.2;  // 1.8 m wide: no camera sees it whole
  options.moving_board.marker_size_m = 0.15;
  options.glass_board = options.moving_board;
  options.max_attempts = 5;
  try {
    MakeCalibScene(rig, options);
    ADD_FAILURE();
  } catch (const NumericalError& error) {
    EXPECT_NE(std::string(error.what()).find("above-0-a"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace footscan
