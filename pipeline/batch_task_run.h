// Running one task of a batch (pipeline/batch_tasks.h), the same code for every executor: the
// local executor calls it in-process, a Slurm array element through
// `footscan batch run-task PLAN --task ID`. Each run writes the task's record,
// OUT/tasks/<session>.<kind>[.<k>].json (docs/batch.md), last; a task whose record says "ok"
// is done. Frame-level work inside a task resumes too (reconstruction and fit records).
//
// A task fails (record "failed", run-task exits 1, Slurm resubmits it) when it cannot do its
// job at all: a missing rig, an unreadable session, no frame to fit, a crash. Frames that fail
// (no foreground, not a foot) are data, not task failures: they are listed in the record and in
// the batch summary, and the batch exits non-zero for them, but they do not hold up later
// steps of the other frames.
//
// Fault injection for tests: FOOTSCAN_BATCH_FAIL_ONCE=<task id>[,<task id>...] makes those
// tasks fail once (a marker file OUT/tasks/<name>.failed-once remembers it).
#pragma once

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "pipeline/batch_plan.h"
#include "pipeline/batch_tasks.h"

namespace footscan {

inline constexpr std::string_view kBatchTaskFormat = "footscan-batch-task";
inline constexpr int kBatchTaskVersion = 1;
inline constexpr std::string_view kBatchContactFormat = "footscan-batch-contact";
inline constexpr int kBatchContactVersion = 1;

struct TaskRecord {
  std::string id;
  bool ok = false;
  std::string error;                // why the task failed
  int attempt = 1;                  // 1 for the first run
  std::string executor;             // "local" / "slurm"
  std::string host;
  std::string slurm_job;            // SLURM_JOB_ID (array: <array job>_<index>) or empty
  double seconds = 0.0;
  int frames_computed = 0;          // frames done in this run
  int frames_skipped = 0;           // frames done by an earlier run (resume)
  int frames_ok = 0, frames_failed = 0;  // over the task's frames
  std::vector<std::string> frame_errors;  // "frameset N: reconstruct: message"

  nlohmann::json ToJson() const;
  static TaskRecord FromJson(const nlohmann::json& json, const std::string& file);
};

// The task's record, nullopt when it has none (ParseError for a damaged one).
std::optional<TaskRecord> ReadTaskRecord(const BatchPlan& plan, const std::string& task_id);

struct TaskRunOptions {
  int attempt = 1;                  // >= 1
  std::string executor = "local";   // recorded
};

// Runs the task and writes its record; per-task failures are returned in the record, never
// thrown.
TaskRecord RunBatchTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                        const TaskRunOptions& options);

}  // namespace footscan
