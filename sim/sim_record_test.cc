// `sim record` end to end: a scene file rendered through the sim camera backend and the
// capture Recorder into a session that SessionReader reads back with frames bit-identical to a
// direct RenderFrameset of the same scene, and the ground truth beside it read back (foot and
// calibration scenes). Small: 2 cameras (one above, one below the glass), 320 x 256, 1 spp.
#include "sim/sim_record.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "calib/board.h"
#include "calib/detect.h"
#include "calib/plate_crossing.h"
#include "capture/session_reader.h"
#include "capture/session_tools.h"
#include "core/error.h"
#include "core/json_io.h"
#include "sim/ground_truth.h"
#include "sim/sim_record_scene.h"

namespace footscan {
namespace {

std::filesystem::path TempDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("footscan_sim_record_test_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

std::filesystem::path SceneFile(const std::string& name) {
  return std::filesystem::path(FOOTSCAN_SOURCE_DIR) / "tests/data/sim-scenes" / name;
}

bool SameBytes(const Image& a, const Image& b) {
  if (a.width() != b.width() || a.height() != b.height()) return false;
  for (int y = 0; y < a.height(); ++y) {
    if (std::memcmp(a.Row(y), b.Row(y), static_cast<size_t>(a.width())) != 0) return false;
  }
  return true;
}

// Every frame of the session equals the direct render of its frameset.
void ExpectFramesEqualDirectRender(const std::filesystem::path& session, const SimScene& scene) {
  const SimSceneRenderer renderer(scene);
  Expected<SessionReader> reader = SessionReader::Open(session);
  ASSERT_TRUE(reader) << reader.status().ToString();
  ASSERT_EQ(reader->num_framesets(), static_cast<uint64_t>(renderer.num_framesets()));
  EXPECT_EQ(reader->manifest().complete_framesets, reader->num_framesets());
  for (int k = 0; k < renderer.num_framesets(); ++k) {
    const FramesetRender direct =
        RenderFrameset(renderer.MakeScene(k), renderer.rig(), renderer.RenderOptionsFor(k));
    Expected<Frameset> set = reader->ReadFrameset(static_cast<size_t>(k));
    ASSERT_TRUE(set) << set.status().ToString();
    EXPECT_EQ(set->pulse_id, static_cast<pulse_id_t>(k));
    ASSERT_EQ(set->frames.size(), direct.cameras.size());
    for (size_t slot = 0; slot < direct.cameras.size(); ++slot) {
      ASSERT_TRUE(set->frames[slot]) << "frameset " << k << " slot " << slot;
      EXPECT_EQ(set->frames[slot]->meta.frame.camera_id, direct.cameras[slot].camera_id);
      // The frame is stamped with the scene time of its frameset.
      EXPECT_EQ(set->frames[slot]->meta.frame.device_timestamp_ns,
                std::llround(renderer.TimeOf(k) * 1e9));
      EXPECT_TRUE(SameBytes(set->frames[slot]->image, direct.cameras[slot].image))
          << "frameset " << k << " camera " << direct.cameras[slot].camera_name;
    }
  }
  Expected<VerifyReport> verify = VerifySession(session);
  ASSERT_TRUE(verify) << verify.status().ToString();
  EXPECT_TRUE(verify->ok());
}

TEST(SimRecord, FootSceneSessionMatchesDirectRenderAndTruthReadsBack) {
  const SimScene scene = ReadSimSceneFile(SceneFile("test-small.json"));
  const std::filesystem::path session = TempDir("foot") / "session";
  const SimRecordSummary summary = RecordSimSession(scene, session);
  EXPECT_EQ(summary.framesets_rendered, 2);
  EXPECT_EQ(summary.recorder.stop_reason, "frame_count") << summary.BriefReport();
  EXPECT_EQ(summary.recorder.complete_framesets, 2u);
  ExpectFramesEqualDirectRender(session, scene);

  const GroundTruth truth = ReadGroundTruth(session / "truth");
  EXPECT_EQ(truth.kind, "foot");
  EXPECT_EQ(truth.subject.side, "left");
  ASSERT_EQ(truth.rig.cameras.size(), 2u);
  EXPECT_EQ(truth.rig.cameras[0].width, 320);
  ASSERT_EQ(truth.framesets.size(), 2u);
  const SimSceneRenderer renderer(scene);
  for (int k = 0; k < 2; ++k) {
    std::optional<TruthFrameset> direct;
    const FramesetRender render = RenderFrameset(renderer.MakeScene(k, &direct), renderer.rig(),
                                                 renderer.RenderOptionsFor(k));
    ASSERT_TRUE(direct);
    EXPECT_EQ(truth.framesets[k].frameset, static_cast<frameset_id_t>(k));
    EXPECT_DOUBLE_EQ(truth.framesets[k].time_s, 0.5 + k / 60.0);
    EXPECT_EQ(truth.framesets[k].model_contact, direct->model_contact);
    // float32 PLY: better than 1 um.
    EXPECT_LT((truth.framesets[k].fine_vertices - direct->fine_vertices).cwiseAbs().maxCoeff(),
              1e-6);
    for (const CameraRender& camera : render.cameras) {
      const Image mask = ReadImage(TruthMaskPath(session / "truth", truth, k, camera.camera_name));
      EXPECT_TRUE(SameBytes(mask, camera.mask)) << camera.camera_name;
    }
  }
  // The scene as recorded, every field written out, parses to the same scene.
  const SimScene again = ReadSimSceneFile(session / "truth" / "scene.json");
  EXPECT_EQ(again.ToJson(), scene.ToJson());
  std::filesystem::remove_all(session.parent_path());
}

TEST(SimRecord, CalibrationSceneRecordsBoardsAndTheirTruePoses) {
  nlohmann::json doc = ReadJsonFile(SceneFile("calibration.json"));
  doc["rig"] = {{"width", 320}, {"height", 256}, {"cameras", {2, 9}}};
  doc["render"]["samples_per_axis"] = 1;
  doc["calibration"]["moving_poses"] = 2;
  const SimScene scene = ParseSimScene(doc, "calibration.json");
  const std::filesystem::path session = TempDir("calibration") / "session";
  const SimRecordSummary summary = RecordSimSession(scene, session);
  // The board on the glass at the centre (the world frame), 2 moving poses, then the board on
  // the glass over camera 9's pod.
  EXPECT_EQ(summary.framesets_rendered, 4);
  ExpectFramesEqualDirectRender(session, scene);

  const GroundTruth truth = ReadGroundTruth(session / "truth");
  EXPECT_EQ(truth.kind, "calibration");
  EXPECT_TRUE(truth.framesets.empty());
  ASSERT_TRUE(truth.calibration);
  ASSERT_EQ(truth.calibration->boards.size(), 1u);  // one double-sided board in every role
  EXPECT_EQ(LoadBoardFile(session / "boards.json"), truth.calibration->boards);
  ASSERT_EQ(truth.calibration->poses.size(), 4u);
  const CalibScene direct = MakeCalibScene(SimSceneRenderer(scene).rig(), scene.calibration);
  for (size_t k = 0; k < 4; ++k) {
    const CalibBoardPose& a = direct.poses[k];
    const CalibBoardPose& b = truth.calibration->poses[k];
    EXPECT_EQ(b.frameset, static_cast<int>(k));
    EXPECT_EQ(b.board_id, a.board_id);
    EXPECT_EQ(b.on_glass, a.on_glass);
    EXPECT_EQ(b.aimed_at, a.aimed_at);
    EXPECT_LT((b.world_from_board.translation - a.world_from_board.translation).norm(), 1e-12);
    EXPECT_LT(b.world_from_board.rotation.angularDistance(a.world_from_board.rotation), 1e-12);
  }
  EXPECT_TRUE(truth.calibration->poses[0].on_glass);
  EXPECT_TRUE(truth.calibration->poses[3].on_glass);
  // Camera 9 (below the glass) sees the back of the board lying on the glass.
  bool below_sees_back = false;
  for (const BoardSighting& s : truth.calibration->sightings) {
    below_sees_back |= s.camera == 9 && s.face == BoardFace::kBack &&
                       truth.calibration->poses[static_cast<size_t>(s.frameset)].on_glass;
  }
  EXPECT_TRUE(below_sees_back);
  std::filesystem::remove_all(session.parent_path());
}

// The rendered calibration frames are what calibration needs: every full-board sighting of the
// truth is detected (calib/detect.h) in the recorded frame, the face right, and its corners
// lie where the true rig projects the true board pose, through the glass where the ray
// crosses it: upwards for the camera below, downwards for the camera above seeing the board
// held under the glass (half of the 4 moving poses here).
TEST(SimRecord, CalibrationBoardsAreDetectedWhereTheTruthProjectsThem) {
  nlohmann::json doc = ReadJsonFile(SceneFile("calibration.json"));
  doc["rig"] = {{"width", 640}, {"height", 512}, {"cameras", {3, 10}}};
  doc["calibration"]["moving_poses"] = 4;
  SimScene scene = ParseSimScene(doc, "calibration.json");
  scene.calibration.below_fraction = 0.5;
  const std::filesystem::path session = TempDir("detect") / "session";
  RecordSimSession(scene, session);
  const GroundTruth truth = ReadGroundTruth(session / "truth");
  Expected<SessionReader> reader = SessionReader::Open(session);
  ASSERT_TRUE(reader) << reader.status().ToString();
  ASSERT_TRUE(truth.calibration);
  ASSERT_GE(truth.calibration->sightings.size(), 3u);
  // Detection noise at 640 x 512 (squares of 10-20 px, oblique views) is a few tenths of a
  // pixel per corner; a bias of the rendering would show in every corner of a sighting.
  double worst_px = 0.0, worst_bias_px = 0.0, sum_squared = 0.0;
  int num_corners = 0, under_glass_from_above = 0;
  for (const BoardSighting& sighting : truth.calibration->sightings) {
    const CalibBoardPose& pose = truth.calibration->poses[static_cast<size_t>(sighting.frameset)];
    under_glass_from_above += sighting.camera == 3 && pose.world_from_board.translation.z() < -0.012;
    const BoardDefinition* board = nullptr;
    for (const BoardDefinition& b : truth.calibration->boards) {
      if (b.id == pose.board_id) board = &b;
    }
    ASSERT_NE(board, nullptr);
    Expected<Frameset> set = reader->ReadFrameset(static_cast<size_t>(sighting.frameset));
    ASSERT_TRUE(set) << set.status().ToString();
    const size_t slot = sighting.camera == truth.rig.cameras[0].id ? 0 : 1;
    const ImageDetection found = DetectBoard(ToCvMat(set->frames[slot]->image.view()), *board);
    const BoardDetection* face = nullptr;
    for (const BoardDetection& d : found.faces) {
      if (d.face == sighting.face) face = &d;
    }
    ASSERT_NE(face, nullptr) << "frameset " << sighting.frameset << " camera " << sighting.camera;
    EXPECT_GE(face->size(), static_cast<size_t>(board->NumCorners() / 2));
    const std::vector<Eigen::Vector3d> corners = BoardCornerPositions(*board, sighting.face);
    // Per sighting, the mean offset (a rendering or model bias) and every corner's error.
    Eigen::Vector2d mean_error = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < face->size(); ++i) {
      const ProjectionResult projected = ProjectAcrossPlate(
          truth.rig.Camera(sighting.camera), &*truth.rig.plate,
          pose.world_from_board * corners[static_cast<size_t>(face->corner_ids[i])]);
      ASSERT_TRUE(projected.ok());
      const Eigen::Vector2d error = face->pixels[i] - projected.pixel;
      mean_error += error / static_cast<double>(face->size());
      sum_squared += error.squaredNorm();
      ++num_corners;
      worst_px = std::max(worst_px, error.norm());
    }
    worst_bias_px = std::max(worst_bias_px, mean_error.norm());
  }
  EXPECT_EQ(under_glass_from_above, 2);  // both boards under the glass, seen through it
  const double rms_px = std::sqrt(sum_squared / std::max(1, num_corners));
  RecordProperty("corner_rms_px", std::to_string(rms_px));
  RecordProperty("worst_sighting_bias_px", std::to_string(worst_bias_px));
  RecordProperty("worst_corner_error_px", std::to_string(worst_px));
  EXPECT_LT(worst_bias_px, 0.15);
  EXPECT_LT(rms_px, 0.4);
  EXPECT_LT(worst_px, 2.0);
  std::filesystem::remove_all(session.parent_path());
}

// Truth folders of version 1 (before kind, masks and calibration) still read, as kind foot.
TEST(SimRecord, TruthVersion1StillReads) {
  const SimScene scene = ReadSimSceneFile(SceneFile("test-small.json"));
  const SimSceneRenderer renderer(scene);
  GroundTruth truth = renderer.TruthHeader();
  std::optional<TruthFrameset> frameset;
  (void)renderer.MakeScene(0, &frameset);
  truth.framesets.push_back(*frameset);
  const std::filesystem::path dir = TempDir("v1");
  WriteGroundTruth(dir, truth);
  nlohmann::json index = ReadJsonFile(dir / "truth.json");
  EXPECT_EQ(index["version"], kTruthFormatVersion);  // 3: with the shank
  index["version"] = 1;
  index.erase("kind");
  WriteJsonFileAtomic(dir / "truth.json", index);
  const GroundTruth back = ReadGroundTruth(dir);
  EXPECT_EQ(back.kind, "foot");
  EXPECT_TRUE(back.masks.empty());
  EXPECT_FALSE(back.calibration);
  ASSERT_EQ(back.framesets.size(), 1u);
  EXPECT_EQ(back.framesets[0].model_contact, frameset->model_contact);
  EXPECT_THROW(TruthMaskPath(dir, back, 0, "above-0-a"), FailedPrecondition);
  // A calibration truth without its calibration file is named as such.
  index["version"] = 2;
  index["kind"] = "calibration";
  WriteJsonFileAtomic(dir / "truth.json", index);
  try {
    ReadGroundTruth(dir);
    ADD_FAILURE();
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("/calibration"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(SimSceneFile, BadFieldsAreNamed) {
  nlohmann::json doc = ReadJsonFile(SceneFile("test-small.json"));
  doc["motion"]["typo"] = 1;
  try {
    ParseSimScene(doc, "scene.json");
    ADD_FAILURE();
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("typo"), std::string::npos) << e.what();
  }
  doc = ReadJsonFile(SceneFile("test-small.json"));
  doc["motion"]["type"] = "dancing";
  EXPECT_THROW(ParseSimScene(doc, "scene.json"), ParseError);
  doc = ReadJsonFile(SceneFile("test-small.json"));
  doc["kind"] = "calibration";  // a foot's subject in a calibration scene
  EXPECT_THROW(ParseSimScene(doc, "scene.json"), ParseError);
  doc = ReadJsonFile(SceneFile("test-small.json"));
  doc["motion"]["frames"] = 0;
  EXPECT_THROW(ParseSimScene(doc, "scene.json"), ParseError);
  doc = ReadJsonFile(SceneFile("test-small.json"));
  doc["version"] = 2;
  EXPECT_THROW(ParseSimScene(doc, "scene.json"), ParseError);
}

TEST(SimSceneFile, ExamplesParse) {
  const SimScene foot = ReadSimSceneFile(SceneFile("foot-rocking.json"));
  EXPECT_EQ(foot.kind, SimSceneKind::kFoot);
  EXPECT_EQ(foot.frames, 3);
  EXPECT_EQ(foot.rig.width, 640);
  EXPECT_DOUBLE_EQ(foot.rig.focal_px, 850.0);  // the lab's 1700 px scaled with the width
  EXPECT_TRUE(foot.projectors);
  const SimScene calibration = ReadSimSceneFile(SceneFile("calibration.json"));
  EXPECT_EQ(calibration.kind, SimSceneKind::kCalibration);
  EXPECT_FALSE(calibration.projectors);
  EXPECT_EQ(calibration.calibration.moving_poses, 96);
}

}  // namespace
}  // namespace footscan
