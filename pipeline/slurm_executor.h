// The Slurm executor (docs/batch.md, "Slurm"): the plan's tasks as job arrays, one array per
// session and stage (recon chunks, shape, fit chunks, finish; one element per task), each
// element running `footscan batch run-task PLAN --task <session>/<stage>/<k>`, the stages of a
// session chained with --dependency=afterok:<previous array>. The executor polls the states
// (sacct; where accounting is off, as in the CI's single-node Slurm, `scontrol show job`),
// resubmits a failed element (FAILED, CANCELLED, TIMEOUT, NODE_FAIL, OUT_OF_MEMORY, ...) up to
// plan.executor.retries times and points the waiting stage's dependency at the resubmitted job
// (scontrol update). When a task fails for good the stages after it are cancelled. The outputs
// are those of the local executor (same tasks, same code); the summary has the same form.
// Scripts and logs: OUT/slurm/<session>.<stage>.sbatch, OUT/slurm/logs/.
#pragma once

#include <string>

#include "pipeline/batch_plan.h"
#include "pipeline/batch_summary.h"

namespace footscan {

struct SlurmExecutorOptions {
  std::string footscan_binary;  // the command the tasks run (empty: this executable)
};

// Throws FailedPrecondition when sbatch is missing or Slurm does not answer.
BatchSummary RunSlurmBatch(const BatchPlan& plan, const SlurmExecutorOptions& options = {});

// Shell quoting for generated scripts and commands: 'text' with ' escaped.
std::string ShellQuote(const std::string& text);

}  // namespace footscan
