#include "pipeline/local_executor.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <mutex>

#include "core/error.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "core/parallel.h"
#include "pipeline/batch_task_run.h"

namespace footscan {

BatchOutputLock::BatchOutputLock(const BatchPlan& plan) {
  std::filesystem::create_directories(plan.output);
  const std::filesystem::path path = plan.output / ".batch.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw IoError("cannot open " + path.string());
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    throw FailedPrecondition("another batch is writing " + plan.output.string() +
                             " (it holds .batch.lock); wait for it or choose another output");
  }
  WriteJsonFileAtomic(plan.output / "plan.json", plan.ToJson());
}

BatchOutputLock::~BatchOutputLock() { ::close(fd_); }

BatchSummary RunLocalBatch(const BatchPlan& plan, const LocalExecutorOptions& options) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  const BatchOutputLock lock(plan);
  if (plan.executor.threads > 0) SetNumThreads(plan.executor.threads);
  const TaskGraph graph = BuildTaskGraph(plan);
  std::map<std::string, TaskRunInfo> runs;
  std::map<std::string, bool> done;  // task id -> succeeded
  std::mutex mutex;
  ProgressReporter progress("batch", graph.tasks.size(), options.progress);
  for (TaskKind kind : kTaskKindOrder) {
    std::vector<const BatchTask*> stage;
    for (const BatchTask& task : graph.tasks) {
      if (task.kind == kind) stage.push_back(&task);
    }
    auto run_task = [&](size_t i) {
      const BatchTask& task = *stage[i];
      TaskRunInfo info;
      bool ok = false;
      std::string blocked;
      {
        std::lock_guard guard(mutex);
        for (const BatchTask* dependency : graph.Dependencies(task)) {
          if (!done[dependency->id]) blocked = dependency->id;
        }
      }
      const std::optional<TaskRecord> previous = ReadTaskRecord(plan, task.id);
      if (!blocked.empty()) {
        info.error = "not run: " + blocked + " failed";
      } else if (previous && previous->ok) {
        info.resumed = ok = true;
      } else {
        for (int attempt = 1; attempt <= 1 + plan.executor.retries && !ok; ++attempt) {
          TaskRunOptions run;
          run.attempt = attempt;
          run.executor = "local";
          ok = RunBatchTask(plan, graph, task, run).ok;
          info.attempts = attempt;
        }
      }
      std::lock_guard guard(mutex);
      done[task.id] = ok;
      runs[task.id] = info;
      progress.SetStatus(task.id);
      progress.Advance();
    };
    // Reconstruction tasks one at a time (each runs frames_in_flight framesets and parallel
    // loops inside; two ReconstructSession calls in one process at once are not supported),
    // the fit stages' tasks in parallel (each chunk tracks serially inside).
    if (kind == TaskKind::kRecon) {
      for (size_t i = 0; i < stage.size(); ++i) run_task(i);
    } else {
      ParallelFor(0, stage.size(), run_task);
    }
  }
  progress.Finish();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return SummarizeBatch(plan, graph, "local", runs, seconds);
}

}  // namespace footscan
