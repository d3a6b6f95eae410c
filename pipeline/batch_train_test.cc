// The batch's train step end to end, in-process (issue 11): a 4-frameset simulated rocking
// session cut into two plan sessions (frames 0:2 and 2:4, so the network has two sequences and
// a held-out one), reconstructed, labelled and fitted, the deformation network trained on both
// fits (a few epochs), and the first session refitted with it; the task graph's dependencies,
// the outputs (network, training summary, refit records) and a rerun that resumes everything.
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>

#include "core/file_util.h"
#include "core/json_io.h"
#include "fitting/deformer_network.h"
#include "fitting/fit_sequence.h"
#include "pipeline/batch_fit.h"
#include "pipeline/local_executor.h"
#include "sim/sim_record.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

// The scene of pipeline/batch_test_util.h (480 x 384 px, 12 cameras), recorded in-process.
fs::path MakeSession(const fs::path& dir) {
  const fs::path session = dir / "session";
  if (fs::exists(session / "manifest.json")) return session;
  fs::remove_all(session);
  const SimScene scene = ParseSimScene(nlohmann::json::parse(R"({
    "format": "footscan-sim-scene", "version": 1, "kind": "foot", "name": "batch-train-test",
    "rig": {"width": 480, "height": 384},
    "render": {"samples_per_axis": 1, "noise": true, "seed": 3},
    "subject": {"side": "right", "seed": 2, "num_betas": 8},
    "motion": {"type": "rocking", "seed": 2, "start_s": 0.25, "frames": 4}})"),
                                       "scene.json");
  RecordSimSession(scene, session);
  return session;
}

BatchPlan TrainPlan(const fs::path& dir, const fs::path& session) {
  const std::string rig = (session / "truth" / "rig.json").string();
  const nlohmann::json plan = {
      {"format", "footscan-batch-plan"},
      {"version", 2},
      {"output", (dir / "out").string()},
      {"steps", {"reconstruct", "label", "fit", "train"}},
      {"sessions", {{{"name", "early"}, {"path", session.string()}, {"calibration", rig},
                     {"frames", "0:2"}, {"side", "right"}},
                    {{"name", "late"}, {"path", session.string()}, {"calibration", rig},
                     {"frames", "2:4"}, {"side", "right"}}}},
      {"options", {{"reconstruct", {{"frames_in_flight", 1}}}, {"fit", {{"shape_frames", 1}}}}},
      {"train", {{"output", "deformer.npz"}, {"apply_to", {"early"}}, {"epochs", 4},
                 {"patience", 4}, {"validation_fraction", 0.5}}},
      {"executor", {{"frames_per_task", 1}, {"retries", 0}}}};
  const fs::path file = dir / "plan.json";
  WriteJsonFileAtomic(file, plan);
  return ReadBatchPlan(file);
}

std::vector<std::string> Ids(const std::vector<const BatchTask*>& tasks) {
  std::vector<std::string> ids;
  for (const BatchTask* task : tasks) ids.push_back(task->id);
  return ids;
}

TEST(BatchTrainTest, LocalBatchTrainsTheNetworkAndRefitsASession) {
  const fs::path dir = fs::path(FOOTSCAN_BINARY_DIR) / "testdata" / "batch_train_test";
  fs::remove_all(dir / "out");
  const fs::path session = MakeSession(dir);
  ASSERT_TRUE(fs::exists(session / "manifest.json"));
  const BatchPlan plan = TrainPlan(dir, session);

  // Tasks: per session 2 recon chunks, shape, 2 fit chunks, finish; then train, early/apply.
  const TaskGraph graph = BuildTaskGraph(plan);
  ASSERT_EQ(graph.tasks.size(), 14u);
  const BatchTask& train = graph.Find("train");
  EXPECT_EQ(Ids(graph.Dependencies(train)), (std::vector<std::string>{"early/finish", "late/finish"}));
  EXPECT_EQ(Ids(graph.Dependencies(graph.Find("early/apply"))),
            (std::vector<std::string>{"train", "early/shape"}));
  EXPECT_THROW(graph.Find("late/apply"), NotFound);

  LocalExecutorOptions options;
  options.progress = ProgressReporter::Mode::kNever;
  const BatchSummary summary = RunLocalBatch(plan, options);
  std::cout << summary.BriefReport();
  EXPECT_TRUE(summary.ok());
  EXPECT_EQ(summary.num_ok, 14);

  // The network and its training summary: both sessions' fitted frames are samples, one session
  // held out.
  const DeformerNetwork network = DeformerNetwork::Load(plan.train.output.string());
  EXPECT_NO_THROW(network.CheckMatches(*LoadRightFootModel(""), "deformer.npz"));
  const nlohmann::json training = ReadJsonFile(TrainSummaryFile(plan));
  EXPECT_EQ(training["format"], "footscan-batch-train");
  int fitted = 0;
  for (const char* name : {"early", "late"}) {
    fitted += ReadJsonFile(plan.output / name / "fit" / "fit.json")["num_fitted"].get<int>();
  }
  EXPECT_EQ(fitted, 4);
  EXPECT_EQ(training["num_samples"], fitted);
  EXPECT_EQ(training["training"]["validation_samples"].get<int>() +
                training["training"]["train_samples"].get<int>(),
            fitted);
  EXPECT_GE(training["training"]["validation_samples"].get<int>(), 1);
  EXPECT_LE(training["training"]["epochs_run"].get<int>(), 4);

  // The refit: every frame of "early" with the deformer stage, its linear fit kept, the shape
  // of the linear fit's shape.json.
  const fs::path refit = DeformerFitDir(plan, 0);
  const nlohmann::json fit = ReadJsonFile(refit / "fit.json");
  EXPECT_EQ(fit["num_fitted"], 2);
  EXPECT_EQ(fit["info"]["deformer_file"], plan.train.output.string());
  const SequenceShape shape = ReadSequenceShape(ShapeFilePath(FitDir(plan, 0)));
  EXPECT_EQ(ReadSequenceShape(ShapeFilePath(refit)).betas, shape.betas);
  for (frameset_id_t id : {0u, 1u}) {
    const FrameFitRecord record = ReadFrameRecord(FrameRecordPath(refit, id));
    ASSERT_TRUE(record.ok) << record.error;
    EXPECT_TRUE(record.linear.has_value());
    EXPECT_EQ(record.params.betas, shape.betas);
    EXPECT_TRUE(fs::exists(FrameSurfacePath(refit, id, true)));
  }

  // A rerun resumes every task and leaves the network as it was.
  const std::string weights = ReadFileToString(plan.train.output);
  const BatchSummary again = RunLocalBatch(plan, options);
  EXPECT_EQ(again.num_resumed, 14);
  EXPECT_EQ(ReadFileToString(plan.train.output), weights);
}

}  // namespace
}  // namespace footscan
