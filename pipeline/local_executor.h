// The local executor (docs/batch.md): every task of a plan on this machine, stage by stage
// (all sessions' recon chunks, then the shape estimates, the fit chunks, the fit summaries,
// the deformer training and its refits: kTaskKindOrder):
// recon tasks one after the other, each parallel inside (frames_in_flight framesets and
// parallel stages), the other stages' tasks in parallel on the thread pool. Resumable:
// a task whose record says "ok" is skipped and a task interrupted by a crash or Ctrl-C resumes
// frame by frame. A failed task is retried up to plan.executor.retries times; the tasks that
// depend on one that still failed are not run. One progress bar over all tasks; the summary is
// OUT/batch-summary.json. A second batch on the same output folder at the same time is refused.
#pragma once

#include "core/progress.h"
#include "pipeline/batch_plan.h"
#include "pipeline/batch_summary.h"

namespace footscan {

struct LocalExecutorOptions {
  ProgressReporter::Mode progress = ProgressReporter::Mode::kAuto;  // the bar on stderr
  void Check() const {}
};

BatchSummary RunLocalBatch(const BatchPlan& plan, const LocalExecutorOptions& options = {});

// Shared by the executors: creates OUT, writes OUT/plan.json, and holds OUT/.batch.lock
// (flock) for the object's lifetime; FailedPrecondition when another batch holds it.
class BatchOutputLock {
 public:
  explicit BatchOutputLock(const BatchPlan& plan);
  ~BatchOutputLock();
  BatchOutputLock(const BatchOutputLock&) = delete;
  BatchOutputLock& operator=(const BatchOutputLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace footscan
