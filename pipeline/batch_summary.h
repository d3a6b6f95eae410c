// The final summary of a batch run (docs/batch.md, "Summary"), the same for every executor:
// built from the task records on disk plus what the executor knows (attempts, the scheduler's
// reason for a task that left no record), written to OUT/batch-summary.json and printed.
#pragma once

#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <vector>

#include "pipeline/batch_plan.h"
#include "pipeline/batch_tasks.h"

namespace footscan {

inline constexpr std::string_view kBatchSummaryFormat = "footscan-batch-summary";
inline constexpr int kBatchSummaryVersion = 1;

// What the executor saw of one task in this run.
struct TaskRunInfo {
  int attempts = 0;          // runs started in this run (0: done earlier, or not run)
  bool resumed = false;      // its "ok" record was there before this run
  std::string error;         // the executor's reason when the task left no record
};

struct BatchTaskStatus {
  std::string id;
  std::string state;         // "ok", "failed" or "not_run"
  int attempts = 0;
  bool resumed = false;
  std::string error;
  double seconds = 0.0;      // the last run's wall time
  int frames_ok = 0, frames_failed = 0;
  std::vector<std::string> frame_errors;
};

struct BatchSummary {
  std::string executor;
  std::string output;
  int num_tasks = 0, num_ok = 0, num_failed = 0, num_not_run = 0, num_resumed = 0;
  int num_attempts = 0;      // task runs in this run, retries included
  int num_frame_failures = 0;
  double seconds = 0.0;      // wall time of this run
  std::vector<BatchTaskStatus> tasks;

  // True when every task succeeded and no frame failed.
  bool ok() const { return num_failed == 0 && num_not_run == 0 && num_frame_failures == 0; }
  nlohmann::json ToJson() const;
  std::string BriefReport() const;
};

// Reads the task records and writes OUT/batch-summary.json.
BatchSummary SummarizeBatch(const BatchPlan& plan, const TaskGraph& graph,
                            const std::string& executor,
                            const std::map<std::string, TaskRunInfo>& runs, double seconds);

}  // namespace footscan
