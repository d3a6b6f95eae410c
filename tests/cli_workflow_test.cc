// End to end through the footscan command as a user runs it: build the foot model, inspect,
// pose and measure it, check the lab rig and project through the glass, list devices.
// Each step's --json output is parsed and checked with stated tolerances.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/image.h"
#include "fitting/supr_io.h"
#include "sim/ground_truth.h"
#include "fitting/supr_test_models.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

struct CliRun {
  int code;
  std::string out;
  std::string err;
};

CliRun Footscan(std::vector<std::string> args) {
  args.insert(args.begin(), "footscan");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  testing::internal::CaptureStdout();
  const int code = RunFootscan(static_cast<int>(argv.size()), argv.data(), out, err);
  const std::string captured = testing::internal::GetCapturedStdout();
  return {code, out.str() + captured, err.str()};
}

nlohmann::json Json(const CliRun& run) {
  EXPECT_EQ(run.code, 0) << run.err;
  return nlohmann::json::parse(run.out);
}

class CliWorkflow : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("footscan_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
};
fs::path CliWorkflow::dir_;

TEST_F(CliWorkflow, BuildInspectPoseAndMeasureTheFootModel) {
  const std::string model = (dir_ / "foot.npz").string();
  ASSERT_EQ(Footscan({"model", "build", "-o", model, "--quiet"}).code, 0);
  const nlohmann::json info = Json(Footscan({"model", "info", model, "--json"}));
  EXPECT_EQ(info["vertices"], 266);
  EXPECT_EQ(info["faces"], 515);
  EXPECT_EQ(info["joints"].size(), 13u);
  EXPECT_GE(info["shape_coeffs"].get<int>(), 16);

  const std::string mesh = (dir_ / "mean.ply").string();
  ASSERT_EQ(Footscan({"model", "pose", model, "-o", mesh, "--frame", "world"}).code, 0);
  const nlohmann::json m = Json(Footscan({"measure", mesh, "--json"}));
  // The mean foot of a 220-300 mm population (docs/foot-model.md): length within it, width
  // about 0.37-0.41 of the length, heel narrower than the ball.
  const double length = m["foot_length_m"], ball = m["ball_width_m"], heel = m["heel_width_m"];
  EXPECT_GT(length, 0.220);
  EXPECT_LT(length, 0.300);
  EXPECT_NEAR(ball / length, 0.39, 0.04);
  EXPECT_LT(heel, ball);
}

TEST_F(CliWorkflow, BadModelFileGivesAClearError) {
  const fs::path bad = dir_ / "not-a-model.npz";
  { std::ofstream(bad) << "not a zip"; }
  const CliRun run = Footscan({"model", "info", bad.string()});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("not-a-model.npz"), std::string::npos) << run.err;
}

TEST_F(CliWorkflow, LabRigChecksAndProjectsThroughTheGlass) {
  const std::string rig = std::string(FOOTSCAN_SOURCE_DIR) + "/tests/data/rigs/lab.json";
  const nlohmann::json check = Json(Footscan({"rig", "check", rig, "--json"}));
  ASSERT_EQ(check["cameras"].size(), 12u);
  // A point on the glass top near the centre: every camera under the glass that sees it
  // reports a pixel inside its image; the answer goes through the plate.
  int below_visible = 0;
  for (const auto& camera : check["cameras"]) {
    const CliRun run = Footscan({"rig", "project", rig, "--camera",
                              std::to_string(camera["id"].get<int>()), "0.06", "0", "0", "--json"});
    const nlohmann::json p = Json(run);
    if (camera["role"] == "below" && p["visible"].get<bool>()) {
      ++below_visible;
      EXPECT_GE(p["pixel"][0].get<double>(), -0.5);
      EXPECT_LE(p["pixel"][0].get<double>(), 1279.5);
    }
  }
  EXPECT_GE(below_visible, 2);
}

TEST_F(CliWorkflow, SeparatesAPartModelFromAFullModel) {
  RandomSuprModelOptions options;
  options.num_vertices = 400;
  options.num_joints = 24;
  options.num_shape_coeffs = 12;
  const std::string full = (dir_ / "full.npz").string();
  SaveSuprModel(full, MakeRandomSuprModel(options));
  const fs::path list = dir_ / "part-vertices.txt";
  {
    std::ofstream out(list);
    out << "# the first 120 vertices\n";
    for (int v = 0; v < 120; ++v) out << v << (v % 10 == 9 ? "\n" : " ");
  }
  const std::string part = (dir_ / "part.npz").string();
  const nlohmann::json summary = Json(Footscan({"model", "separate", full, "--part", "foot-right",
                                               "--vertices", list.string(), "--components", "6",
                                               "-o", part, "--json"}));
  EXPECT_EQ(summary["vertices"], 120);
  const nlohmann::json info = Json(Footscan({"model", "info", part, "--json"}));
  EXPECT_EQ(info["vertices"], 120);
  EXPECT_EQ(info["shape_coeffs"], 6);
  EXPECT_EQ(info["joints"].size(), summary["joints"].size());
  const CliRun tree = Footscan({"model", "info", part, "--tree"});
  EXPECT_EQ(tree.code, 0);
  EXPECT_FALSE(tree.out.empty());
  // The region rule needs the SMPL-X right ankle (joint 8) or a joint named right_ankle.
  options.num_joints = 5;
  SaveSuprModel(full, MakeRandomSuprModel(options));
  const CliRun no_ankle = Footscan({"model", "separate", full, "--part", "foot-right", "-o", part});
  EXPECT_EQ(no_ankle.code, 1);
  EXPECT_NE(no_ankle.err.find("--vertices"), std::string::npos) << no_ankle.err;
}

TEST_F(CliWorkflow, SimRenderWritesImagesMasksAndTruth) {
  const fs::path out = dir_ / "render";
  const nlohmann::json summary =
      Json(Footscan({"sim", "render", "-o", out.string(), "--cameras", "9", "--samples-per-axis",
                     "1", "--time", "0.5", "--json"}));
  EXPECT_EQ(summary["cameras"], 1);
  EXPECT_GT(summary["model_vertices_in_contact"].get<int>(), 0);
  // The rest sole sinks up to ~1 cm under load (docs/simulation.md); at half load, millimetres.
  EXPECT_GT(summary["max_deformation_mm"].get<double>(), 0.5);
  EXPECT_LT(summary["max_deformation_mm"].get<double>(), 12.0);
  const Image mask = ReadImage(out / "masks" / "below-heel-a.png");
  int foreground = 0;
  for (int y = 0; y < mask.height(); ++y)
    for (int x = 0; x < mask.width(); ++x) foreground += mask.Row(y)[x] == 255 ? 1 : 0;
  EXPECT_GT(foreground, mask.width() * mask.height() / 20) << "the sole fills the heel view";
  const GroundTruth truth = ReadGroundTruth(out / "truth");
  ASSERT_EQ(truth.framesets.size(), 1u);
  EXPECT_GE(truth.framesets[0].fine_vertices.col(2).minCoeff(), 0.0) << "nothing below the glass";
}

TEST_F(CliWorkflow, DevicesListsSimCameras) {
  const nlohmann::json devices = Json(Footscan({"devices", "--sim", "3", "--no-aravis", "--json"}));
  int sim = 0;
  for (const auto& camera : devices["cameras"]) {
    sim += camera["uri"].get<std::string>().rfind("sim:", 0) == 0 ? 1 : 0;
  }
  EXPECT_EQ(sim, 3);
}

}  // namespace
}  // namespace footscan
