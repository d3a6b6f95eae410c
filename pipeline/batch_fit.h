// The fit-side tasks of a batch (docs/batch.md, "Tasks"), thin callers of the sequence-fit API
// (fitting/fit_sequence.h) and of the deformer training (fitting/deformer_training.h):
//   <s>/shape   EstimateSequenceShape over the session's reconstructed frames -> FIT/shape.json
//   <s>/fit/k   ChunkFitter::Fit of recon chunk k's frames with that fixed shape
//   <s>/finish  WriteFitSummary (FIT/fit.json) and OUT/<s>/recon/frames, one folder of links to
//               the chunks' meshes, which fit.json's info names as the reconstruction (so
//               `footscan train-deformer OUT/<s>/fit` and the train task read the session)
//   train       BuildDeformerDataset per training session (one validation group per session),
//               TrainDeformer, DeformerNetwork::Save to plan.train.output, a summary beside it
//   <s>/apply   the session refitted with the network, chunk by chunk as its fit tasks, into
//               OUT/<s>/fit-deformer (shape.json copied from the linear fit)
// Each fills the task's record (frames computed/skipped/ok/failed and the frame errors) and
// throws when the task cannot do its job.
#pragma once

#include "fitting/fit_sequence.h"
#include "pipeline/batch_plan.h"
#include "pipeline/batch_task_run.h"
#include "pipeline/batch_tasks.h"

namespace footscan {

inline constexpr std::string_view kBatchTrainFormat = "footscan-batch-train";
inline constexpr int kBatchTrainVersion = 1;

// The sequence-fit options of a session of the plan.
SequenceFitOptions BatchFitOptions(const BatchPlan& plan, const PlanSession& session);

// The train task's summary file: the network's path with ".json" instead of ".npz".
std::filesystem::path TrainSummaryFile(const BatchPlan& plan);

void RunShapeTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                  TaskRecord& out);
void RunFitTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                TaskRecord& out);
void RunFinishTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                   TaskRecord& out);
void RunTrainTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                  TaskRecord& out);
void RunApplyTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                  TaskRecord& out);

}  // namespace footscan
