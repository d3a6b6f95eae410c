// The batch plan format (docs/batch.md, "Plan file"): a plan is read back with its defaults,
// relative paths anchored at the plan's folder, and bad plans give errors naming the file, the
// JSON path and the expectation.
#include "pipeline/batch_plan.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/json_io.h"

namespace footscan {
namespace {

using ::testing::HasSubstr;

nlohmann::json MinimalPlan() {
  return {{"format", "footscan-batch-plan"},
          {"version", 1},
          {"output", "out"},
          {"steps", {"reconstruct", "fit"}},
          {"sessions", {{{"name", "s01"}, {"path", "sessions/s01"}, {"calibration", "rig.json"}}}}};
}

std::string ErrorOf(const nlohmann::json& plan) {
  try {
    ParseBatchPlan(plan, "/data/plan.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(BatchPlanTest, DefaultsAndRelativePaths) {
  const BatchPlan plan = ParseBatchPlan(MinimalPlan(), "/data/plans/plan.json");
  EXPECT_EQ(plan.output, "/data/plans/out");
  ASSERT_EQ(plan.sessions.size(), 1u);
  EXPECT_EQ(plan.sessions[0].path, "/data/plans/sessions/s01");
  EXPECT_EQ(plan.sessions[0].calibration, "/data/plans/rig.json");
  EXPECT_EQ(plan.sessions[0].side, "auto");
  EXPECT_EQ(plan.sessions[0].frames.first, 0u);
  EXPECT_TRUE(plan.Has(BatchStep::kFit));
  EXPECT_FALSE(plan.Has(BatchStep::kLabel));
  EXPECT_EQ(plan.executor.frames_per_task, 64);
  EXPECT_EQ(plan.executor.retries, 2);
  EXPECT_EQ(plan.fit.num_betas, -1);
}

TEST(BatchPlanTest, WrittenPlanReadsBackTheSame) {
  nlohmann::json json = MinimalPlan();
  json["steps"] = {"reconstruct", "label", "fit"};
  json["sessions"][0]["frames"] = "10:30";
  json["sessions"][0]["side"] = "left";
  json["options"] = {{"reconstruct", {{"frames_in_flight", 3}, {"refraction", false}}},
                     {"label", {{"max_distance_m", 0.002}}},
                     {"fit", {{"shape_frames", 6}, {"num_betas", 10}}}};
  json["executor"] = {{"frames_per_task", 80}, {"retries", 1},
                      {"slurm", {{"partition", "cpu"}, {"extra_args", {"--account=foot"}}}}};
  const BatchPlan plan = ParseBatchPlan(json, "/data/plan.json");
  const std::filesystem::path file =
      std::filesystem::path(FOOTSCAN_BINARY_DIR) / "testdata" / "batch_plan_test" / "plan.json";
  std::filesystem::create_directories(file.parent_path());
  WriteJsonFileAtomic(file, plan.ToJson());
  const BatchPlan back = ReadBatchPlan(file);
  EXPECT_EQ(back.ToJson(), plan.ToJson());
  EXPECT_EQ(back.sessions[0].frames.first, 10u);
  EXPECT_EQ(back.sessions[0].frames.end, 30u);
  EXPECT_EQ(back.reconstruct.frames_in_flight, 3);
  EXPECT_FALSE(back.reconstruct.refraction);
  EXPECT_DOUBLE_EQ(back.label.max_distance_m, 0.002);
  EXPECT_EQ(back.fit.shape_frames, 6);
  EXPECT_EQ(back.executor.frames_per_task, 80);
  EXPECT_EQ(back.executor.slurm.partition, "cpu");
  EXPECT_EQ(back.executor.slurm.extra_args, std::vector<std::string>{"--account=foot"});
}

TEST(BatchPlanTest, BadPlansNameFileFieldAndExpectation) {
  nlohmann::json plan = MinimalPlan();
  plan["format"] = "other";
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/data/plan.json: /format: expected \"footscan-batch-plan\""));
  plan = MinimalPlan();
  plan["steps"] = {"fit"};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/steps: expected a list starting with \"reconstruct\""));
  plan = MinimalPlan();
  plan["steps"] = {"reconstruct", "fit", "label"};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/steps/2: steps must be in the order"));
  plan = MinimalPlan();
  plan["steps"] = {"reconstruct", "train"};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/steps/1: expected \"reconstruct\", \"label\" or \"fit\""));
  plan = MinimalPlan();
  plan["sessions"][0]["name"] = "a/b";
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/sessions/0/name: expected 1 to 64 characters"));
  plan = MinimalPlan();
  plan["sessions"].push_back(plan["sessions"][0]);
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/sessions/1/name: expected a unique name"));
  plan = MinimalPlan();
  plan["sessions"][0]["frames"] = "9:3";
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/sessions/0/frames: expected a frame range"));
  plan = MinimalPlan();
  plan["sessions"][0]["calibraton"] = "typo.json";
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/sessions/0/calibraton"));
  plan = MinimalPlan();
  plan["executor"] = {{"frames_per_task", 0}};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/executor/frames_per_task: expected a value in [1, 10000], got 0"));
  plan = MinimalPlan();
  plan["executor"] = {{"slurm", {{"poll_seconds", "fast"}}}};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/executor/slurm/poll_seconds: expected a number"));
  plan = MinimalPlan();
  plan["options"] = {{"label", {{"max_distance_m", -1.0}}}};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("max_distance_m"));
  plan = MinimalPlan();
  plan["sessions"] = nlohmann::json::array();
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/sessions: expected at least one session"));
  EXPECT_THROW(ReadBatchPlan("/nonexistent/plan.json"), IoError);
}

}  // namespace
}  // namespace footscan
