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
  plan["steps"] = {"reconstruct", "refit"};
  EXPECT_THAT(ErrorOf(plan),
              HasSubstr("/steps/1: expected \"reconstruct\", \"label\", \"fit\" or \"train\""));
  plan = MinimalPlan();
  plan["version"] = 3;
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/version: expected 1 to 2"));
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

// Version 2: two sessions of the same recording trained on, a third refitted with the network.
nlohmann::json TrainPlan() {
  nlohmann::json plan = MinimalPlan();
  plan["version"] = 2;
  plan["steps"] = {"reconstruct", "label", "fit", "train"};
  plan["sessions"] = {{{"name", "a"}, {"path", "rec"}, {"calibration", "rig.json"}, {"frames", "0:2"}},
                      {{"name", "b"}, {"path", "rec"}, {"calibration", "rig.json"}, {"frames", "2:4"}},
                      {{"name", "c"}, {"path", "rec2"}, {"calibration", "rig.json"}}};
  plan["train"] = {{"output", "net/deformer.npz"}, {"sessions", {"a", "b"}},
                   {"apply_to", {"c"}}, {"epochs", 5}, {"validation_fraction", 0.5}};
  return plan;
}

TEST(BatchPlanTest, TrainStepReadsBackWithDefaults) {
  const BatchPlan plan = ParseBatchPlan(TrainPlan(), "/data/plan.json");
  EXPECT_TRUE(plan.Has(BatchStep::kTrain));
  EXPECT_EQ(plan.train.output, "/data/out/net/deformer.npz");  // relative to the output
  EXPECT_EQ(plan.train.sessions, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(plan.train.apply_to, std::vector<std::string>{"c"});
  EXPECT_EQ(plan.train.epochs, 5);
  EXPECT_EQ(plan.train.patience, 30);
  EXPECT_EQ(plan.train.seed, 1u);
  EXPECT_DOUBLE_EQ(plan.train.validation_fraction, 0.5);
  EXPECT_FALSE(plan.train.allow_no_validation);
  EXPECT_EQ(plan.SessionIndex("c"), 2u);
  EXPECT_THROW(plan.SessionIndex("d"), NotFound);
  const BatchPlan back = ParseBatchPlan(plan.ToJson(), "/data/plan.json");
  EXPECT_EQ(back.ToJson(), plan.ToJson());
  EXPECT_EQ(plan.ToJson()["version"], 2);
  nlohmann::json json = TrainPlan();
  json["train"]["allow_no_validation"] = true;
  json["train"]["validation_fraction"] = 0.0;
  EXPECT_TRUE(ParseBatchPlan(json, "/data/plan.json").train.allow_no_validation);
  // Without "sessions" the network trains on every session.
  json = TrainPlan();
  json["train"].erase("sessions");
  EXPECT_EQ(ParseBatchPlan(json, "/data/plan.json").train.sessions,
            (std::vector<std::string>{"a", "b", "c"}));
  // Version 1 plans (no train step) still read, and write as version 2.
  const BatchPlan v1 = ParseBatchPlan(MinimalPlan(), "/data/plan.json");
  EXPECT_FALSE(v1.Has(BatchStep::kTrain));
  EXPECT_FALSE(v1.ToJson().contains("train"));
}

TEST(BatchPlanTest, BadTrainStepsNameTheField) {
  nlohmann::json plan = TrainPlan();
  plan["version"] = 1;
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/data/plan.json: /train: the train step needs plan version 2"));
  plan = TrainPlan();
  plan["steps"] = {"reconstruct", "train"};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/steps/1: the train step needs the fit step"));
  plan = TrainPlan();
  plan["steps"] = {"reconstruct", "fit", "train", "label"};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/steps/3: steps must be in the order reconstruct, label, "
                                       "fit, train"));
  plan = TrainPlan();
  plan.erase("train");
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train: expected the train step's settings"));
  plan = TrainPlan();
  plan["steps"] = {"reconstruct", "fit"};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train: expected no train settings"));
  plan = TrainPlan();
  plan["train"]["sessions"] = {"a", "x"};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train/sessions/1: expected the name of a session of the "
                                       "plan, got \"x\""));
  plan = TrainPlan();
  plan["train"]["apply_to"] = {"c", "c"};
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train/apply_to/1: session \"c\" listed twice"));
  plan = TrainPlan();
  plan["train"]["sessions"] = nlohmann::json::array();
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train/sessions: expected at least one session"));
  plan = TrainPlan();
  plan["train"]["epochs"] = 0;
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train/epochs: expected a value in [1, 100000], got 0"));
  plan = TrainPlan();
  plan["train"]["validation_fraction"] = 0.95;
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train/validation_fraction: expected a value in [0, 0.9]"));
  plan = TrainPlan();
  plan["train"]["ouput"] = "typo.npz";
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train/ouput"));
  plan = TrainPlan();
  plan["train"]["output"] = "";
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train/output: expected a file name"));
  plan = TrainPlan();
  plan["sessions"][2]["model"] = "other.npz";
  EXPECT_THAT(ErrorOf(plan), HasSubstr("/train/apply_to/0: expected a session with the same model "
                                       "as \"a\""));
}

}  // namespace
}  // namespace footscan
