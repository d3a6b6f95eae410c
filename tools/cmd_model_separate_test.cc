// `footscan model separate` end to end on the synthetic full body (10475 vertices, 75 joints,
// fitting/supr_test_body.h): region rule and vertex list, JSON summary, the written part
// model equals the in-process separation, and `model info --tree` prints its tree.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "fitting/part_model.h"
#include "fitting/part_region.h"
#include "fitting/supr_io.h"
#include "fitting/supr_test_body.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

struct CliRun {
  int code;
  std::string out, err;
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

class CmdModelSeparate : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::path(FOOTSCAN_BINARY_DIR) / "tmp" / "cmd_model_separate_test";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    body_ = new SuprModel(MakeSuprTestBody());
    SaveSuprModel(dir_ / "body.npz", *body_, SuprSaveOptions{.compress = false});  // 140 MB, fast
  }
  static void TearDownTestSuite() {
    delete body_;
    fs::remove_all(dir_);
  }
  static fs::path dir_;
  static SuprModel* body_;
};
fs::path CmdModelSeparate::dir_;
SuprModel* CmdModelSeparate::body_ = nullptr;

TEST_F(CmdModelSeparate, RegionRuleWritesSuprFootAndTree) {
  const std::string part = (dir_ / "foot.npz").string();
  const CliRun run = Footscan({"model", "separate", (dir_ / "body.npz").string(), "--part",
                               "foot-right", "-o", part, "--json"});
  ASSERT_EQ(run.code, 0) << run.err;
  const nlohmann::json summary = nlohmann::json::parse(run.out);
  const std::vector<int> vertices = VerticesSkinnedBelow(*body_, 8);
  EXPECT_EQ(summary["vertices"], static_cast<int>(vertices.size()));
  std::vector<int> expected = {5, 8, 11};
  for (int j = 65; j < 75; ++j) expected.push_back(j);
  EXPECT_EQ(summary["joints"].get<std::vector<int>>(), expected);
  EXPECT_EQ(summary["shape_coeffs"], 9);  // arm length does not move a foot: rank 9 of 10
  // The file holds what the library separates (same options: name, samples, seed).
  PartSeparationOptions options;
  options.name = "footscan-foot-right";
  const SuprModel direct = SeparatePart(*body_, vertices, options);
  const SuprModel loaded = LoadSuprModel(part);
  EXPECT_EQ(loaded.parents, direct.parents);
  EXPECT_EQ(loaded.joint_names, direct.joint_names);
  EXPECT_EQ(loaded.faces, direct.faces);
  EXPECT_LT((loaded.v_template - direct.v_template).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((loaded.j_regressor - direct.j_regressor).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((loaded.shapedirs - direct.shapedirs).cwiseAbs().maxCoeff(), 1e-12);
  const CliRun tree = Footscan({"model", "info", part, "--tree"});
  ASSERT_EQ(tree.code, 0) << tree.err;
  EXPECT_EQ(tree.out.rfind("0 right_knee (root)\n  1 right_ankle (parent 0)\n", 0), 0u) << tree.out;
  EXPECT_NE(tree.out.find("right_toe5_distal (parent 11)"), std::string::npos) << tree.out;
}

TEST_F(CmdModelSeparate, VertexListAndReadableSummary) {
  // The left hand's vertices as a user's list file (comma and newline separated, a comment).
  const std::vector<int> hand = VerticesSkinnedBelow(*body_, 20);
  const fs::path list = dir_ / "hand.txt";
  {
    std::ofstream out(list);
    out << "# left hand of the test body\n";
    for (size_t i = 0; i < hand.size(); ++i) out << hand[i] << (i % 10 == 9 ? "\n" : ", ");
  }
  const std::string part = (dir_ / "hand.npz").string();
  const CliRun run = Footscan({"model", "separate", (dir_ / "body.npz").string(), "--part",
                               "hand-left", "--vertices", list.string(), "--components", "4",
                               "-o", part});
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_NE(run.out.find(std::to_string(hand.size()) + " vertices"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("left_wrist"), std::string::npos) << run.out;
  const SuprModel loaded = LoadSuprModel(part);
  EXPECT_EQ(loaded.num_vertices(), static_cast<int>(hand.size()));
  EXPECT_EQ(loaded.num_shape_coeffs(), 4);
  EXPECT_EQ(loaded.name, "footscan-hand-left");
  // A bad index in the list: a clear error naming the file, nothing written.
  {
    std::ofstream out(list);
    out << "1, 2, x3\n";
  }
  const std::string bad = (dir_ / "bad.npz").string();
  const CliRun failed = Footscan({"model", "separate", (dir_ / "body.npz").string(), "--part",
                                  "hand-left", "--vertices", list.string(), "-o", bad});
  EXPECT_EQ(failed.code, 1);
  EXPECT_NE(failed.err.find("hand.txt"), std::string::npos) << failed.err;
  EXPECT_FALSE(fs::exists(bad));
}

}  // namespace
}  // namespace footscan
