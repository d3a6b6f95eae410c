// The local executor end to end (issue 11, and issue 13's "batch run killed and restarted"):
// a 4-frameset simulated session through `footscan batch` (reconstruct, label, fit in 6
// tasks); a second run is SIGKILLed as soon as its first frame record appears, restarted, and
// must give the same outputs as the uninterrupted run (meshes byte for byte, records without
// timing fields); a third run over finished outputs does nothing.
#include <gtest/gtest.h>

#include <regex>

#include "core/test_time_scale.h"
#include "pipeline/batch_test_util.h"

namespace footscan {
namespace {

using namespace batch_test;

class BatchLocalTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::path(FOOTSCAN_BINARY_DIR) / "testdata" / "batch_local_test";
    fs::remove_all(dir_ / "out-a");
    fs::remove_all(dir_ / "out-b");
    session_ = MakeSession(dir_);
  }
  static fs::path dir_, session_;
};
fs::path BatchLocalTest::dir_, BatchLocalTest::session_;

bool AnyFrameRecord(const fs::path& out) {
  std::error_code error;
  for (auto it = fs::recursive_directory_iterator(out, error);
       !error && it != fs::recursive_directory_iterator(); it.increment(error)) {
    const fs::path& p = it->path();
    if (p.extension() == ".json" && p.parent_path().filename() == "frames" &&
        p.filename().string().front() != '.') {
      return true;
    }
  }
  return false;
}

TEST_F(BatchLocalTest, KilledAndRestartedRunEqualsUninterruptedRun) {
  ASSERT_TRUE(fs::exists(session_ / "manifest.json"));
  const fs::path plan_a = WritePlan(dir_, session_, "plan-a", dir_ / "out-a");
  const fs::path plan_b = WritePlan(dir_, session_, "plan-b", dir_ / "out-b");

  // Uninterrupted.
  ASSERT_EQ(RunChild({"batch", plan_a.string(), "--json", "--quiet"}, dir_ / "a.log"), 0)
      << ReadText(dir_ / "a.log");
  const nlohmann::json summary_a = Summary(dir_ / "out-a");
  EXPECT_EQ(summary_a["num_tasks"], 6);
  EXPECT_EQ(summary_a["num_ok"], 6);
  EXPECT_EQ(summary_a["num_frame_failures"], 0);
  EXPECT_EQ(summary_a["executor"], "local");

  // Killed after its first frame record, then restarted.
  const pid_t pid = SpawnChild({"batch", plan_b.string(), "--quiet"}, dir_ / "b1.log");
  const auto deadline = std::chrono::steady_clock::now() + ScaledBudget(std::chrono::seconds(120));
  while (!AnyFrameRecord(dir_ / "out-b") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  ASSERT_EQ(WaitChild(pid), 128 + SIGKILL) << "the batch finished before it was killed";
  EXPECT_FALSE(fs::exists(dir_ / "out-b" / "batch-summary.json"));
  ASSERT_EQ(RunChild({"batch", plan_b.string(), "--json", "--quiet"}, dir_ / "b2.log"), 0)
      << ReadText(dir_ / "b2.log");
  const nlohmann::json summary_b = Summary(dir_ / "out-b");
  EXPECT_EQ(summary_b["num_ok"], 6);
  // The killed run's finished frame was kept: some recon chunk skipped at least one frame.
  int skipped = 0;
  for (const auto& entry : fs::directory_iterator(dir_ / "out-b" / "tasks")) {
    const nlohmann::json record = ReadJsonFile(entry.path());
    if (record["id"].get<std::string>().find("/recon/") != std::string::npos) {
      skipped += record["frames"]["skipped"].get<int>();
    }
  }
  EXPECT_GE(skipped, 1);
  ExpectSameOutputs(dir_ / "out-a", dir_ / "out-b");

  // Everything done: a rerun resumes all six tasks and computes nothing.
  ASSERT_EQ(RunChild({"batch", plan_b.string(), "--json", "--quiet"}, dir_ / "b3.log"), 0);
  const nlohmann::json summary_c = Summary(dir_ / "out-b");
  EXPECT_EQ(summary_c["num_resumed"], 6);
  EXPECT_EQ(summary_c["num_attempts"], 0);
  ExpectSameOutputs(dir_ / "out-a", dir_ / "out-b");
}

TEST_F(BatchLocalTest, FailedTaskIsRetriedAndTheListShowsTheTasks) {
  const fs::path plan = WritePlan(dir_, session_, "plan-c", dir_ / "out-c");
  fs::remove_all(dir_ / "out-c");
  // rock/recon/1 fails once, the retry succeeds; the summary counts two attempts.
  ASSERT_EQ(RunChild({"batch", plan.string(), "--json", "--quiet"}, dir_ / "c.log",
                {"FOOTSCAN_BATCH_FAIL_ONCE=rock/recon/1"}), 0)
      << ReadText(dir_ / "c.log");
  const nlohmann::json summary = Summary(dir_ / "out-c");
  for (const auto& task : summary["tasks"]) {
    EXPECT_EQ(task["state"], "ok") << task.dump();
    EXPECT_EQ(task["attempts"], task["id"] == "rock/recon/1" ? 2 : 1) << task.dump();
  }
  ExpectSameOutputs(dir_ / "out-a", dir_ / "out-c");
  ASSERT_EQ(RunChild({"batch", "tasks", plan.string()}, dir_ / "tasks.log"), 0);
  const std::string list = ReadText(dir_ / "tasks.log");
  EXPECT_TRUE(std::regex_search(list, std::regex(R"(rock/fit/1\s+ok\s+frames 2:4\s+after rock/shape)")))
      << list;
}

}  // namespace
}  // namespace footscan
