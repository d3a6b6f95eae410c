// Scene files of kind "calibration": every CalibSceneOptions field the file exposes (pose
// count, volume, boards under the glass, edge poses) is read, written back by ToJson and read
// again to the same scene, reaches the scene that is rendered (MakeCalibScene), and bad values
// are reported with the file, the JSON path of the field and the expectation.
#include "sim/sim_scene_file.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "core/error.h"
#include "core/json_io.h"
#include "sim/ground_truth.h"
#include "sim/sim_record_scene.h"

namespace footscan {
namespace {

nlohmann::json CalibrationDoc() {
  return ReadJsonFile(std::filesystem::path(FOOTSCAN_SOURCE_DIR) /
                      "tests/data/sim-scenes/calibration.json");
}

// The message of the ParseError that parsing `doc` throws ("" if none is thrown).
std::string ParseErrorOf(const nlohmann::json& doc) {
  try {
    ParseSimScene(doc, "scene.json");
  } catch (const ParseError& e) {
    return e.what();
  }
  return "";
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(SimSceneFile, CalibrationFieldsAreRead) {
  nlohmann::json doc = CalibrationDoc();
  doc["calibration"] = {{"moving_poses", 48},           {"seed", 3},
                        {"edge_fraction", 2.0 / 3.0},   {"below_fraction", 0.5},
                        {"volume_half_x_m", 0.10},      {"volume_half_y_m", 0.06},
                        {"max_attempts", 300},          {"below_min_gap_m", 0.02},
                        {"below_max_depth_m", 0.05},    {"below_max_tilt_rad", 0.2},
                        {"glass_margin_m", 0.02},       {"edge_min_distance_m", 0.25},
                        {"edge_max_distance_m", 0.33},  {"edge_min_tilt_rad", 0.4},
                        {"edge_max_tilt_rad", 0.7},     {"edge_min_inset", 0.15},
                        {"edge_max_inset", 0.25},       {"edge_min_visible", 0.5}};
  const CalibSceneOptions o = ParseSimScene(doc, "scene.json").calibration;
  EXPECT_EQ(o.moving_poses, 48);
  EXPECT_EQ(o.seed, 3u);
  EXPECT_EQ(o.edge_fraction, 2.0 / 3.0);
  EXPECT_EQ(o.below_fraction, 0.5);
  EXPECT_EQ(o.volume_half_x_m, 0.10);
  EXPECT_EQ(o.volume_half_y_m, 0.06);
  EXPECT_EQ(o.max_attempts, 300);
  EXPECT_EQ(o.below_min_gap_m, 0.02);
  EXPECT_EQ(o.below_max_depth_m, 0.05);
  EXPECT_EQ(o.below_max_tilt_rad, 0.2);
  EXPECT_EQ(o.glass_margin_m, 0.02);
  EXPECT_EQ(o.edge_min_distance_m, 0.25);
  EXPECT_EQ(o.edge_max_distance_m, 0.33);
  EXPECT_EQ(o.edge_min_tilt_rad, 0.4);
  EXPECT_EQ(o.edge_max_tilt_rad, 0.7);
  EXPECT_EQ(o.edge_min_inset, 0.15);
  EXPECT_EQ(o.edge_max_inset, 0.25);
  EXPECT_EQ(o.edge_min_visible, 0.5);
  // Fields the file leaves out keep the defaults of CalibSceneOptions.
  const CalibSceneOptions defaults;
  EXPECT_EQ(o.min_height_m, defaults.min_height_m);
  EXPECT_EQ(o.max_tilt_rad, defaults.max_tilt_rad);
  EXPECT_EQ(o.moving_board, defaults.moving_board);
}

// Without the new keys (every scene file written before them) the edge poses stay off.
TEST(SimSceneFile, EdgePosesAreOffUnlessAsked) {
  const SimScene scene = ParseSimScene(CalibrationDoc(), "calibration.json");
  EXPECT_EQ(scene.calibration.edge_fraction, 0.0);
  EXPECT_EQ(scene.calibration.below_fraction, CalibSceneOptions().below_fraction);
}

TEST(SimSceneFile, CalibrationSceneRoundTripsThroughToJson) {
  nlohmann::json doc = CalibrationDoc();
  doc["calibration"]["edge_fraction"] = 2.0 / 3.0;
  doc["calibration"]["below_fraction"] = 0.3;
  doc["calibration"]["edge_max_inset"] = 0.27;
  doc["calibration"]["max_framesets"] = 7;
  const SimScene scene = ParseSimScene(doc, "scene.json");
  const nlohmann::json written = scene.ToJson();
  const SimScene back = ParseSimScene(written, "scene.json");
  // ToJson writes every field, so a second round gives the same document.
  EXPECT_EQ(back.ToJson(), written);
  EXPECT_EQ(written["calibration"].size(), 24u);
  EXPECT_EQ(back.calibration.edge_fraction, 2.0 / 3.0);  // doubles to the last bit
  EXPECT_EQ(back.calibration.below_fraction, 0.3);
  EXPECT_EQ(back.calibration.edge_max_inset, 0.27);
  EXPECT_EQ(back.max_framesets, 7);
  // Through a file as well (what sim record writes as SESSION/truth/scene.json).
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "footscan_sim_scene_file_test_scene.json";
  WriteSimSceneFile(path, scene);
  EXPECT_EQ(ReadSimSceneFile(path).ToJson(), written);
  std::filesystem::remove(path);
}

// The file's edge_fraction reaches the scene that sim record renders: the lab rig's 48-pose
// scene of seed 3 has two thirds of the poses above the glass over an image corner.
TEST(SimSceneFile, EdgeFractionReachesTheRenderedScene) {
  nlohmann::json doc = CalibrationDoc();
  doc["calibration"] = {{"moving_poses", 48}, {"seed", 3}, {"edge_fraction", 2.0 / 3.0}};
  const SimSceneRenderer renderer(ParseSimScene(doc, "scene.json"));
  const GroundTruth truth = renderer.TruthHeader();
  ASSERT_TRUE(truth.calibration);
  const std::vector<CalibBoardPose>& poses = truth.calibration->poses;
  const auto moving_above = std::count_if(poses.begin(), poses.end(), [](const auto& p) {
    return !p.on_glass && !p.below_glass;
  });
  const auto edge = std::count_if(poses.begin(), poses.end(),
                                  [](const auto& p) { return p.edge_quadrant >= 0; });
  EXPECT_EQ(moving_above, 36);  // 48 moving poses, a quarter under the glass
  EXPECT_EQ(edge, 24);          // two thirds of 36
}

TEST(SimSceneFile, BadCalibrationFieldsAreNamed) {
  nlohmann::json doc = CalibrationDoc();
  doc["calibration"]["edge_fraction"] = 1.5;
  std::string error = ParseErrorOf(doc);
  EXPECT_TRUE(Contains(error, "scene.json")) << error;
  EXPECT_TRUE(Contains(error, "/calibration/edge_fraction")) << error;
  EXPECT_TRUE(Contains(error, "must be in [0, 1]")) << error;

  doc = CalibrationDoc();
  doc["calibration"]["edge_fraction"] = "2/3";  // not a number
  error = ParseErrorOf(doc);
  EXPECT_TRUE(Contains(error, "/calibration/edge_fraction")) << error;

  // A bound against another field names the field that fails.
  doc = CalibrationDoc();
  doc["calibration"]["edge_min_distance_m"] = 0.40;
  doc["calibration"]["edge_max_distance_m"] = 0.30;
  error = ParseErrorOf(doc);
  EXPECT_TRUE(Contains(error, "/calibration/edge_max_distance_m")) << error;
  EXPECT_TRUE(Contains(error, "must be > 0.4")) << error;

  // A failing field the file does not have is named on the calibration object.
  doc = CalibrationDoc();
  doc["calibration"]["edge_min_tilt_rad"] = 1.0;  // above the default edge_max_tilt_rad
  error = ParseErrorOf(doc);
  EXPECT_TRUE(Contains(error, "/calibration: CalibSceneOptions::edge_max_tilt_rad")) << error;

  doc = CalibrationDoc();
  doc["calibration"]["below_fraction"] = 0.95;
  error = ParseErrorOf(doc);
  EXPECT_TRUE(Contains(error, "/calibration/below_fraction")) << error;
  EXPECT_TRUE(Contains(error, "must be in [0, 0.9]")) << error;

  doc = CalibrationDoc();
  doc["calibration"]["max_attempts"] = 0;
  EXPECT_TRUE(Contains(ParseErrorOf(doc), "/calibration/max_attempts"));

  doc = CalibrationDoc();
  doc["calibration"]["edge_fractoin"] = 0.5;  // a typo
  EXPECT_TRUE(Contains(ParseErrorOf(doc), "edge_fractoin"));
}

}  // namespace
}  // namespace footscan
