// The parsers of Slurm's command output (pipeline/slurm_commands.h), on text as Slurm 22.05
// prints it, and the script quoting.
#include "pipeline/slurm_commands.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "pipeline/slurm_executor.h"

namespace footscan {
namespace {

TEST(SlurmCommandsTest, ArraySpecsExpandAndCompact) {
  EXPECT_EQ(ExpandArraySpec("0-3,5,7-8%2"), (std::vector<int>{0, 1, 2, 3, 5, 7, 8}));
  EXPECT_EQ(ArraySpec({0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
  EXPECT_EQ(ArraySpec({4}), "4");
  EXPECT_THROW(ExpandArraySpec("a-b"), ParseError);
}

TEST(SlurmCommandsTest, SacctLinesGiveElementStates) {
  const auto states = ParseSacctStates(
      "12_0|COMPLETED\n12_1|FAILED\n12_[2-3]|PENDING\n12_4|CANCELLED by 0\n13|RUNNING\n");
  ASSERT_EQ(states.size(), 5u);
  EXPECT_EQ(states.at("12_1"), "FAILED");
  EXPECT_EQ(states.at("12_3"), "PENDING");
  EXPECT_EQ(states.at("12_4"), "CANCELLED");
}

TEST(SlurmCommandsTest, ScontrolLinesGiveElementStates) {
  const auto states = ParseScontrolStates(
      "JobId=5 ArrayJobId=5 ArrayTaskId=2-3 JobName=x JobState=PENDING Reason=Dependency\n"
      "JobId=7 ArrayJobId=5 ArrayTaskId=1 JobName=x JobState=FAILED Reason=NonZeroExitCode\n"
      "JobId=6 ArrayJobId=5 ArrayTaskId=0 JobName=x JobState=COMPLETED Reason=None\n"
      "JobId=9 JobName=single JobState=RUNNING Reason=None\n");
  ASSERT_EQ(states.size(), 5u);
  EXPECT_EQ(states.at("5_0"), "COMPLETED");
  EXPECT_EQ(states.at("5_1"), "FAILED");
  EXPECT_EQ(states.at("5_3"), "PENDING");
  EXPECT_EQ(states.at("9_0"), "RUNNING");
}

TEST(SlurmCommandsTest, StatesAndQuoting) {
  EXPECT_TRUE(IsFailedState("OUT_OF_MEMORY"));
  EXPECT_TRUE(IsFinalState("COMPLETED"));
  EXPECT_FALSE(IsFinalState("PENDING"));
  EXPECT_EQ(ShellQuote("a b'c"), "'a b'\\''c'");
  EXPECT_EQ(RunShellCommand("echo hi; exit 3").output, "hi\n");
  EXPECT_EQ(RunShellCommand("exit 3").status, 3);
}

}  // namespace
}  // namespace footscan
