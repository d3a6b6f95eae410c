// `footscan batch PLAN [--executor local|slurm]`: reconstruct, label and fit many sessions
// (and optionally train the deformation network on their fits and refit sessions with it)
// from a plan file (docs/batch.md), on this machine (threads, resumable) or on a Slurm
// cluster (job arrays with dependencies, failed tasks resubmitted). Prints the summary (JSON
// with --json) and exits 1 when a task or a frame failed.
//
// `footscan batch run-task PLAN --task ID [--attempt N]`: runs one task of the plan (what a
// Slurm array element runs); exits 1 when the task failed.
//
// `footscan batch tasks PLAN`: lists the plan's tasks and their state.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/parallel.h"
#include "pipeline/batch_plan.h"
#include "pipeline/batch_task_run.h"
#include "pipeline/local_executor.h"
#include "pipeline/slurm_executor.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct BatchArgs {
  std::string plan;
  std::string executor = "local";
  std::string task;
  int attempt = 1;
};

void Report(const BatchSummary& summary, const GlobalOptions& global) {
  if (global.json) {
    std::cout << summary.ToJson().dump(2) << "\n";
  } else {
    std::cout << summary.BriefReport();
  }
  if (!summary.ok()) {
    throw Error(fmt::format("batch: {} task(s) failed, {} not run, {} frame(s) failed (see {}/"
                            "batch-summary.json); rerun the same command to resume",
                            summary.num_failed, summary.num_not_run, summary.num_frame_failures,
                            summary.output));
  }
}

void RunBatch(const BatchArgs& args, const GlobalOptions& global) {
  if (args.plan.empty()) throw InvalidArgument("footscan batch: a PLAN file is required");
  if (global.threads > 0) SetNumThreads(global.threads);
  const BatchPlan plan = ReadBatchPlan(args.plan);
  if (args.executor == "slurm") {
    SlurmExecutorOptions options;
    Report(RunSlurmBatch(plan, options), global);
    return;
  }
  LocalExecutorOptions options;
  options.progress = global.quiet || global.json ? ProgressReporter::Mode::kNever
                                                 : ProgressReporter::Mode::kAuto;
  Report(RunLocalBatch(plan, options), global);
}

void RunTask(const BatchArgs& args, const GlobalOptions& global) {
  if (global.threads > 0) SetNumThreads(global.threads);
  const BatchPlan plan = ReadBatchPlan(args.plan);
  const TaskGraph graph = BuildTaskGraph(plan);
  TaskRunOptions options;
  options.attempt = args.attempt;
  options.executor = std::getenv("SLURM_JOB_ID") != nullptr ? "slurm" : "local";
  const TaskRecord record = RunBatchTask(plan, graph, graph.Find(args.task), options);
  if (global.json) {
    std::cout << record.ToJson().dump(2) << "\n";
  } else {
    std::cout << fmt::format("task {}: {} in {:.1f} s ({} frames ok, {} failed)\n", record.id,
                             record.ok ? "ok" : "failed", record.seconds, record.frames_ok,
                             record.frames_failed);
  }
  if (!record.ok) throw Error("task " + record.id + " failed: " + record.error);
}

void ListTasks(const BatchArgs& args, const GlobalOptions& global) {
  const BatchPlan plan = ReadBatchPlan(args.plan);
  const TaskGraph graph = BuildTaskGraph(plan);
  nlohmann::json list = nlohmann::json::array();
  for (const BatchTask& task : graph.tasks) {
    const std::optional<TaskRecord> record = ReadTaskRecord(plan, task.id);
    const std::string state = !record ? "pending" : record->ok ? "ok" : "failed";
    std::string depends;
    for (const BatchTask* d : graph.Dependencies(task)) depends += (depends.empty() ? "" : ",") + d->id;
    list.push_back({{"id", task.id}, {"kind", TaskKindName(task.kind)},
                    {"frames", {task.frames.first, task.frames.end}}, {"state", state},
                    {"depends_on", depends}});
    if (!global.json) {
      const std::string frames =
          task.kind == TaskKind::kTrain
              ? std::string("(all fits)")
              : fmt::format("frames {}:{}", task.frames.first, task.frames.end);
      std::cout << fmt::format("{:<32} {:<8} {:<14} {}\n", task.id, state, frames,
                               depends.empty() ? "" : "after " + depends);
    }
  }
  if (global.json) std::cout << list.dump(2) << "\n";
}

void SetupBatch(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<BatchArgs>();
  CLI::App* batch = app.add_subcommand(
      "batch",
      "Reconstruct, label, fit (and train) many sessions from a plan file (docs/batch.md)");
  batch->add_option("plan", args->plan, "Batch plan file (footscan-batch-plan JSON)");
  batch->add_option("--executor", args->executor, "local (this machine) or slurm")
      ->check(CLI::IsMember({"local", "slurm"}));
  batch->require_subcommand(0, 1);
  CLI::App* task = batch->add_subcommand("run-task", "Run one task of a plan (Slurm array "
                                                     "elements run this)");
  task->add_option("plan", args->plan, "Batch plan file")->required();
  task->add_option("--task", args->task, "Task id, e.g. s01/recon/3, train, s02/apply")->required();
  task->add_option("--attempt", args->attempt, "Attempt number (recorded)")
      ->check(CLI::Range(1, 1000));
  task->callback([args, &global] { RunTask(*args, global); });
  CLI::App* tasks = batch->add_subcommand("tasks", "List the tasks of a plan and their state");
  tasks->add_option("plan", args->plan, "Batch plan file")->required();
  tasks->callback([args, &global] { ListTasks(*args, global); });
  batch->callback([batch, args, &global] {
    if (batch->get_subcommands().empty()) RunBatch(*args, global);
  });
}

const bool kRegistered = RegisterCommand("batch", &SetupBatch);

}  // namespace
}  // namespace footscan
