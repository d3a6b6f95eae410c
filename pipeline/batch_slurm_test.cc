// The Slurm executor on a real Slurm (issue 11; label `slurm`): the 4-frameset simulated
// session through `footscan batch --executor slurm` (job arrays with afterok dependencies),
// one fit array element made to fail once (FOOTSCAN_BATCH_FAIL_ONCE) so it must be
// resubmitted, and the outputs compared with the local executor's. Needs a running Slurm:
// tools/setup-test-env.sh (or tools/ci/slurm/start.sh) starts the single-node one as root; the
// test fails, saying so, when sinfo does not answer.
#include <gtest/gtest.h>

#include "pipeline/batch_test_util.h"
#include "pipeline/slurm_commands.h"

namespace footscan {
namespace {

using namespace batch_test;

TEST(BatchSlurmTest, ArrayJobsWithResubmissionGiveTheLocalOutputs) {
  const CommandResult sinfo = RunShellCommand("sinfo -h -o %T");
  ASSERT_EQ(sinfo.status, 0) << "Slurm is not running (sinfo: " << sinfo.output
                             << "); start it with tools/setup-test-env.sh or "
                                "tools/ci/slurm/start.sh (as root)";
  const fs::path dir = fs::path(FOOTSCAN_BINARY_DIR) / "testdata" / "batch_slurm_test";
  fs::remove_all(dir / "out-local");
  fs::remove_all(dir / "out-slurm");
  const fs::path session = MakeSession(dir);
  ASSERT_TRUE(fs::exists(session / "manifest.json"));
  const fs::path local = WritePlan(dir, session, "plan-local", dir / "out-local");
  const fs::path slurm = WritePlan(dir, session, "plan-slurm", dir / "out-slurm");

  ASSERT_EQ(RunChild({"batch", local.string(), "--json", "--quiet"}, dir / "local.log"), 0)
      << ReadText(dir / "local.log");
  ASSERT_EQ(RunChild({"batch", slurm.string(), "--executor", "slurm", "--json"}, dir / "slurm.log",
                {"FOOTSCAN_BATCH_FAIL_ONCE=rock/fit/1"}),
            0)
      << ReadText(dir / "slurm.log");
  const nlohmann::json summary = Summary(dir / "out-slurm");
  EXPECT_EQ(summary["executor"], "slurm");
  EXPECT_EQ(summary["num_tasks"], 6);
  EXPECT_EQ(summary["num_ok"], 6);
  EXPECT_EQ(summary["num_attempts"], 7);  // six tasks, one resubmitted
  for (const auto& task : summary["tasks"]) {
    EXPECT_EQ(task["attempts"], task["id"] == "rock/fit/1" ? 2 : 1) << task.dump();
  }
  // Every task ran as a Slurm array element (its record names the element).
  for (const auto& entry : fs::directory_iterator(dir / "out-slurm" / "tasks")) {
    if (entry.path().extension() != ".json") continue;
    const nlohmann::json record = ReadJsonFile(entry.path());
    EXPECT_EQ(record["executor"], "slurm") << entry.path();
    EXPECT_NE(record["slurm_job"].get<std::string>().find('_'), std::string::npos) << entry.path();
  }
  // The log shows the failure and the resubmission.
  const std::string log = ReadText(dir / "slurm.log");
  EXPECT_NE(log.find("rock/fit/1"), std::string::npos);
  EXPECT_NE(log.find("resubmitted"), std::string::npos) << log;
  ExpectSameOutputs(dir / "out-local", dir / "out-slurm");
}

}  // namespace
}  // namespace footscan
