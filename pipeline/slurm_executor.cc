#include "pipeline/slurm_executor.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <map>
#include <thread>

#include "core/error.h"
#include "core/file_util.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "pipeline/batch_task_run.h"
#include "pipeline/local_executor.h"
#include "pipeline/slurm_commands.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// One session's stage (or the plan's train stage): one array job, one element per task
// (index = chunk, 0 for single).
struct Stage {
  size_t session = 0;
  TaskKind kind = TaskKind::kRecon;
  std::vector<const BatchTask*> tasks;  // by element index
  fs::path script;
  std::string job;                       // the array job of the first submission
  std::vector<int> upstreams;            // the stages it depends on (indices)
};

bool DependsOn(const Stage& stage, size_t upstream) {
  return std::find(stage.upstreams.begin(), stage.upstreams.end(), static_cast<int>(upstream)) !=
         stage.upstreams.end();
}

// "s01" for a session's stages, "plan" for the train stage (it has no session).
std::string StageOwner(const BatchPlan& plan, const Stage& stage) {
  return stage.session < plan.sessions.size() ? plan.sessions[stage.session].name : "plan";
}

// What the executor tracks per task.
struct TaskState {
  std::string ref;        // current element "<job>_<index>"; empty: not submitted
  std::string state;      // last seen Slurm state, or "DONE" (resumed), "BLOCKED"
  int attempts = 0;
  bool final = false;
  std::string error;
};

int ElementIndex(const BatchTask& task) { return task.chunk < 0 ? 0 : task.chunk; }

std::string SelfExecutable() {
  std::error_code error;
  const fs::path self = fs::read_symlink("/proc/self/exe", error);
  return error ? std::string("footscan") : self.string();
}

void WriteScript(const BatchPlan& plan, const Stage& stage, const std::string& footscan) {
  const SlurmSettings& slurm = plan.executor.slurm;
  const std::string name = StageOwner(plan, stage);
  const std::string kind = TaskKindName(stage.kind);
  const fs::path logs = plan.output / "slurm" / "logs";
  fs::create_directories(logs);
  const bool chunked = stage.kind == TaskKind::kRecon || stage.kind == TaskKind::kFit;
  std::string text = "#!/bin/bash\n";
  text += fmt::format("# footscan batch: {} of session {} (docs/batch.md); written by the "
                      "Slurm executor\n", kind, name);
  text += fmt::format("#SBATCH --job-name=footscan-{}-{}\n", name, kind);
  text += fmt::format("#SBATCH --output={}/{}.{}-%A_%a.log\n", logs.string(), name, kind);
  text += fmt::format("#SBATCH --cpus-per-task={}\n", slurm.cpus_per_task);
  text += fmt::format("#SBATCH --mem={}\n", slurm.mem_per_task_mb);
  text += fmt::format("#SBATCH --time={}\n", slurm.time_limit);
  if (!slurm.partition.empty()) text += fmt::format("#SBATCH --partition={}\n", slurm.partition);
  text += "set -eu\n";
  const std::string task = chunked ? fmt::format("{}/{}/${{SLURM_ARRAY_TASK_ID}}", name, kind)
                                   : stage.tasks.at(0)->id;
  text += fmt::format(
      "exec {} batch run-task {} --task \"{}\" --attempt \"${{FOOTSCAN_BATCH_ATTEMPT:-1}}\" "
      "--threads {} --quiet\n",
      ShellQuote(footscan), ShellQuote(plan.file.string()), task, slurm.cpus_per_task);
  WriteFileAtomic(stage.script, text);
  fs::permissions(stage.script, fs::perms::owner_exec, fs::perm_options::add);
}

std::vector<std::string> SubmitArgs(const BatchPlan& plan, const std::string& spec, int attempt,
                                    const std::string& dependency) {
  std::vector<std::string> args = {"--array=" + spec,
                                   fmt::format("--export=ALL,FOOTSCAN_BATCH_ATTEMPT={}", attempt)};
  if (!dependency.empty()) args.push_back("--dependency=afterok:" + dependency);
  for (const std::string& extra : plan.executor.slurm.extra_args) args.push_back(extra);
  return args;
}

class SlurmRun {
 public:
  SlurmRun(const BatchPlan& plan, const SlurmExecutorOptions& options)
      : plan_(plan), options_(options), graph_(BuildTaskGraph(plan)) {}

  BatchSummary Run();

 private:
  void Event(const std::string& text) const {
    FOOTSCAN_LOG_INFO("pipeline", "slurm: {}", text);
  }
  void BuildStages();
  void CancelPrevious();
  void SubmitStages();
  // afterok list of a stage's upstream elements that have not completed.
  std::string PendingUpstream(const Stage& stage) const;
  void Poll();
  void Resubmit(const BatchTask& task, TaskState& state);
  void Block(size_t stage_index, const std::string& reason);
  void SaveJobs() const;
  bool Finished() const;

  const BatchPlan& plan_;
  SlurmExecutorOptions options_;
  TaskGraph graph_;
  std::vector<Stage> stages_;
  std::map<std::string, TaskState> states_;
  std::map<std::string, size_t> stage_of_;  // task id -> stage index
};

void SlurmRun::BuildStages() {
  // Adds a stage of `session`'s `kind` tasks after `upstreams`; its index, -1 when it is empty.
  auto add = [&](size_t session, TaskKind kind, std::vector<int> upstreams) {
    Stage stage;
    stage.session = session;
    stage.kind = kind;
    stage.tasks = graph_.Group(session, kind);
    if (stage.tasks.empty()) return -1;
    stage.script = plan_.output / "slurm" /
                   fmt::format("{}.{}.sbatch", StageOwner(plan_, stage), TaskKindName(kind));
    stage.upstreams = std::move(upstreams);
    for (const BatchTask* task : stage.tasks) stage_of_[task->id] = stages_.size();
    stages_.push_back(std::move(stage));
    return static_cast<int>(stages_.size() - 1);
  };
  std::vector<int> shape(plan_.sessions.size(), -1), finish(plan_.sessions.size(), -1);
  for (size_t s = 0; s < plan_.sessions.size(); ++s) {
    int previous = -1;
    for (TaskKind kind : {TaskKind::kRecon, TaskKind::kShape, TaskKind::kFit, TaskKind::kFinish}) {
      const int index = add(s, kind, previous < 0 ? std::vector<int>{} : std::vector<int>{previous});
      if (index < 0) continue;
      previous = index;
      if (kind == TaskKind::kShape) shape[s] = index;
      if (kind == TaskKind::kFinish) finish[s] = index;
    }
  }
  // The train stage after the fit summaries of its sessions; each apply stage after it and
  // after its session's shape.
  std::vector<int> train_upstreams;
  for (size_t s : graph_.train_sessions) train_upstreams.push_back(finish.at(s));
  const int train = add(plan_.sessions.size(), TaskKind::kTrain, train_upstreams);
  if (train < 0) return;
  for (size_t s = 0; s < plan_.sessions.size(); ++s) add(s, TaskKind::kApply, {train, shape[s]});
}

// Jobs of an interrupted earlier executor would run beside the new ones: cancel them (their
// finished frames are kept and resumed).
void SlurmRun::CancelPrevious() {
  const fs::path file = plan_.output / "slurm" / "jobs.json";
  if (!fs::exists(file)) return;
  const nlohmann::json jobs = ReadJsonFile(file);
  std::string list;
  for (const auto& job : jobs.value("array_jobs", nlohmann::json::array())) {
    list += " " + ShellQuote(job.get<std::string>());
  }
  if (!list.empty()) {
    RunShellCommand("scancel" + list);
    Event("cancelled the jobs of an earlier run:" + list);
  }
}

void SlurmRun::SaveJobs() const {
  nlohmann::json jobs = nlohmann::json::array();
  for (const auto& [id, state] : states_) {
    if (!state.ref.empty()) jobs.push_back(state.ref.substr(0, state.ref.find('_')));
  }
  WriteJsonFileAtomic(plan_.output / "slurm" / "jobs.json", {{"array_jobs", jobs}});
}

std::string SlurmRun::PendingUpstream(const Stage& stage) const {
  std::string refs;
  for (int upstream : stage.upstreams) {
    for (const BatchTask* task : stages_[static_cast<size_t>(upstream)].tasks) {
      const TaskState& state = states_.at(task->id);
      if (state.ref.empty() || state.state == "COMPLETED" || state.state == "DONE") continue;
      refs += (refs.empty() ? "" : ":") + state.ref;
    }
  }
  return refs;
}

void SlurmRun::SubmitStages() {
  for (Stage& stage : stages_) {
    std::vector<int> indices;
    for (const BatchTask* task : stage.tasks) {
      TaskState& state = states_[task->id];
      const std::optional<TaskRecord> record = ReadTaskRecord(plan_, task->id);
      if (record && record->ok) {
        state.state = "DONE";
        state.final = true;
      } else {
        indices.push_back(ElementIndex(*task));
      }
    }
    if (indices.empty()) continue;
    WriteScript(plan_, stage, options_.footscan_binary);
    const std::string dependency = PendingUpstream(stage);
    stage.job = SubmitBatchJob(SubmitArgs(plan_, ArraySpec(indices), 1, dependency),
                               stage.script.string());
    for (const BatchTask* task : stage.tasks) {
      TaskState& state = states_[task->id];
      if (state.final) continue;
      state.ref = fmt::format("{}_{}", stage.job, ElementIndex(*task));
      state.attempts = 1;
      state.state = "PENDING";
    }
    Event(fmt::format("submitted {} as array job {} (elements {}{})", stage.script.filename().string(),
                      stage.job, ArraySpec(indices),
                      dependency.empty() ? "" : ", after " + dependency));
  }
  SaveJobs();
}

void SlurmRun::Resubmit(const BatchTask& task, TaskState& state) {
  const Stage& stage = stages_[stage_of_.at(task.id)];
  const std::string job = SubmitBatchJob(
      SubmitArgs(plan_, std::to_string(ElementIndex(task)), state.attempts + 1, ""),
      stage.script.string());
  const std::string old = state.ref;
  state.ref = fmt::format("{}_{}", job, ElementIndex(task));
  ++state.attempts;
  state.state = "PENDING";
  Event(fmt::format("{} ({}) {}: resubmitted as {} (attempt {} of {})", task.id, old, state.error,
                    state.ref, state.attempts, 1 + plan_.executor.retries));
  // The next stage waits for the new element instead of the failed one.
  const size_t stage_index = stage_of_.at(task.id);
  for (const Stage& next : stages_) {
    if (!DependsOn(next, stage_index) || next.job.empty()) continue;
    const std::string dependency = PendingUpstream(next);
    const CommandResult update = RunShellCommand(
        fmt::format("scontrol update JobId={} Dependency=afterok:{}", next.job, dependency));
    if (update.status != 0) Event("scontrol update of job " + next.job + ": " + update.output);
  }
  SaveJobs();
}

void SlurmRun::Block(size_t stage_index, const std::string& reason) {
  for (size_t i = 0; i < stages_.size(); ++i) {
    if (!DependsOn(stages_[i], stage_index)) continue;
    for (const BatchTask* task : stages_[i].tasks) {
      TaskState& state = states_[task->id];
      if (state.final) continue;
      if (!state.ref.empty()) RunShellCommand("scancel " + ShellQuote(state.ref));
      state.final = true;
      state.state = "BLOCKED";
      state.error = reason;
    }
    Block(i, reason);
  }
}

void SlurmRun::Poll() {
  std::vector<std::string> jobs;
  for (const auto& [id, state] : states_) {
    if (state.final || state.ref.empty()) continue;
    const std::string job = state.ref.substr(0, state.ref.find('_'));
    if (std::find(jobs.begin(), jobs.end(), job) == jobs.end()) jobs.push_back(job);
  }
  const std::map<std::string, std::string> seen = QueryArrayStates(jobs);
  for (const BatchTask& task : graph_.tasks) {
    TaskState& state = states_[task.id];
    if (state.final || state.ref.empty()) continue;
    auto it = seen.find(state.ref);
    std::string now = it != seen.end() ? it->second : "";
    if (now.empty()) {
      // Slurm forgot the job (purged): the task's record tells what happened.
      const std::optional<TaskRecord> record = ReadTaskRecord(plan_, task.id);
      if (record && record->slurm_job == state.ref) now = record->ok ? "COMPLETED" : "FAILED";
      if (now.empty()) continue;
    }
    if (now == "COMPLETED") {
      const std::optional<TaskRecord> record = ReadTaskRecord(plan_, task.id);
      if (!record || !record->ok) now = "FAILED";
    }
    if (now != state.state) Event(fmt::format("{} ({}): {}", task.id, state.ref, now));
    state.state = now;
    if (now == "COMPLETED") {
      state.final = true;
    } else if (IsFailedState(now)) {
      const std::optional<TaskRecord> record = ReadTaskRecord(plan_, task.id);
      state.error = record && !record->ok ? record->error : "Slurm state " + now;
      if (state.attempts < 1 + plan_.executor.retries) {
        Resubmit(task, state);
      } else {
        state.final = true;
        Block(stage_of_.at(task.id), "not run: " + task.id + " failed");
      }
    }
  }
}

bool SlurmRun::Finished() const {
  for (const auto& [id, state] : states_) {
    if (!state.final) return false;
  }
  return true;
}

BatchSummary SlurmRun::Run() {
  const auto start = Clock::now();
  const BatchOutputLock lock(plan_);
  if (options_.footscan_binary.empty()) options_.footscan_binary = SelfExecutable();
  fs::create_directories(plan_.output / "slurm");
  CancelPrevious();
  BuildStages();
  SubmitStages();
  const auto poll = std::chrono::duration<double>(plan_.executor.slurm.poll_seconds);
  while (!Finished()) {
    std::this_thread::sleep_for(poll);
    Poll();
  }
  std::map<std::string, TaskRunInfo> runs;
  for (const auto& [id, state] : states_) {
    TaskRunInfo info;
    info.attempts = state.attempts;
    info.resumed = state.state == "DONE";
    info.error = state.error;
    runs[id] = info;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return SummarizeBatch(plan_, graph_, "slurm", runs, seconds);
}

}  // namespace

std::string ShellQuote(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

BatchSummary RunSlurmBatch(const BatchPlan& plan, const SlurmExecutorOptions& options) {
  const CommandResult sinfo = RunShellCommand("sinfo -h -o %T");
  if (sinfo.status != 0) {
    throw FailedPrecondition(
        "Slurm does not answer (sinfo: " + sinfo.output +
        "); on a cluster check the login node's Slurm setup, on this machine start the "
        "single-node Slurm with tools/ci/slurm/start.sh (or tools/setup-test-env.sh) as root");
  }
  SlurmRun run(plan, options);
  return run.Run();
}

}  // namespace footscan
