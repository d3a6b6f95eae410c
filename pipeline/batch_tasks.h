// The task graph of a batch plan (docs/batch.md, "Tasks"): per session
//   <session>/recon/<k>   chunk k of the session's frame range: reconstruct (and label) its
//                         framesets; chunk k covers frames_per_task framesets (the last fewer)
//   <session>/shape       the per-sequence shape estimate from frames spread over every chunk
//                         (after all recon chunks)
//   <session>/fit/<k>     fit chunk k: tracks its frames from its own first-frame
//                         initialisation with the fixed shape (after the shape)
//   <session>/finish      the fit summary fit.json (after all fit chunks)
// shape, fit and finish exist only when the plan has the fit step. The chunks are a function of
// the plan and the session lengths only, so every executor runs the same tasks and a frame's
// fit (which depends on where its tracking chunk starts) is the same whoever runs it.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "core/types.h"
#include "pipeline/batch_plan.h"

namespace footscan {

enum class TaskKind { kRecon, kShape, kFit, kFinish };
std::string TaskKindName(TaskKind kind);  // "recon", "shape", "fit", "finish"

struct BatchTask {
  std::string id;        // "<session>/recon/3", "<session>/shape", ...
  TaskKind kind = TaskKind::kRecon;
  size_t session = 0;    // index into plan.sessions
  int chunk = -1;        // recon and fit: the chunk index; -1 otherwise
  FrameRange frames;     // recon and fit: framesets [first, end) by position in the session
};

struct TaskGraph {
  std::vector<BatchTask> tasks;             // in an order that respects the dependencies
  std::vector<size_t> session_framesets;    // framesets in each session (whole session)

  const BatchTask& Find(const std::string& id) const;  // NotFound naming the id
  // The tasks that must have succeeded before `task` runs.
  std::vector<const BatchTask*> Dependencies(const BatchTask& task) const;
  // The tasks of one session and kind, by chunk.
  std::vector<const BatchTask*> Group(size_t session, TaskKind kind) const;
};

// Opens every session to count its framesets (NotFound / FailedPrecondition / IoError naming
// the session; InvalidArgument when a frame range selects nothing).
TaskGraph BuildTaskGraph(const BatchPlan& plan);

// Output layout under plan.output (docs/batch.md, "Outputs").
std::filesystem::path SessionOutputDir(const BatchPlan& plan, size_t session);
std::filesystem::path ReconChunkDir(const BatchPlan& plan, size_t session, int chunk);
std::filesystem::path LabelDir(const BatchPlan& plan, size_t session);
std::filesystem::path FitDir(const BatchPlan& plan, size_t session);
std::filesystem::path TaskRecordFile(const BatchPlan& plan, const std::string& task_id);

}  // namespace footscan
