// The task graph of a batch plan (docs/batch.md, "Tasks"): per session
//   <session>/recon/<k>   chunk k of the session's frame range: reconstruct (and label) its
//                         framesets; chunk k covers frames_per_task framesets (the last fewer)
//   <session>/shape       the per-sequence shape estimate from frames spread over every chunk
//                         (after all recon chunks)
//   <session>/fit/<k>     fit chunk k: tracks its frames from its own first-frame
//                         initialisation with the fixed shape (after the shape)
//   <session>/finish      the fit summary fit.json (after all fit chunks)
//   train                 the deformation network from the fits of the train sessions (after
//                         their finish tasks); one task for the whole plan
//   <session>/apply       a session of train.apply_to refitted with the network, chunk by
//                         chunk as its fit tasks, into OUT/<session>/fit-deformer (after train
//                         and the session's shape)
// shape, fit and finish exist only when the plan has the fit step, train and apply only with
// the train step. The chunks are a function of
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

enum class TaskKind { kRecon, kShape, kFit, kFinish, kTrain, kApply };
std::string TaskKindName(TaskKind kind);  // "recon", "shape", "fit", "finish", "train", "apply"
// The kinds in dependency order (the local executor's stages).
inline constexpr TaskKind kTaskKindOrder[] = {TaskKind::kRecon, TaskKind::kShape,
                                              TaskKind::kFit,   TaskKind::kFinish,
                                              TaskKind::kTrain, TaskKind::kApply};
inline constexpr std::string_view kTrainTaskId = "train";

struct BatchTask {
  std::string id;        // "<session>/recon/3", "<session>/shape", ...
  TaskKind kind = TaskKind::kRecon;
  size_t session = 0;    // index into plan.sessions (train: plan.sessions.size(), none)
  int chunk = -1;        // recon and fit: the chunk index; -1 otherwise
  FrameRange frames;     // recon and fit: framesets [first, end) by position in the session
};

struct TaskGraph {
  std::vector<BatchTask> tasks;             // in an order that respects the dependencies
  std::vector<size_t> session_framesets;    // framesets in each session (whole session)
  size_t session_count = 0;                 // plan.sessions.size() (the train task's session)
  std::vector<size_t> train_sessions;       // the sessions the train task trains on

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
// OUT/<s>/fit-deformer: the apply task's refit with the trained network.
std::filesystem::path DeformerFitDir(const BatchPlan& plan, size_t session);
// OUT/train/<s>: the train task's input from session s (links to its recon meshes and fit).
std::filesystem::path TrainInputDir(const BatchPlan& plan, size_t session);
std::filesystem::path TaskRecordFile(const BatchPlan& plan, const std::string& task_id);

}  // namespace footscan
