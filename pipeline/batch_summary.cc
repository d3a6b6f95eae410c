#include "pipeline/batch_summary.h"

#include <fmt/format.h>

#include "core/json_io.h"
#include "pipeline/batch_task_run.h"

namespace footscan {

BatchSummary SummarizeBatch(const BatchPlan& plan, const TaskGraph& graph,
                            const std::string& executor,
                            const std::map<std::string, TaskRunInfo>& runs, double seconds) {
  BatchSummary summary;
  summary.executor = executor;
  summary.output = plan.output.string();
  summary.seconds = seconds;
  for (const BatchTask& task : graph.tasks) {
    BatchTaskStatus status;
    status.id = task.id;
    const auto run = runs.find(task.id);
    if (run != runs.end()) {
      status.attempts = run->second.attempts;
      status.resumed = run->second.resumed;
      status.error = run->second.error;
    }
    const std::optional<TaskRecord> record = ReadTaskRecord(plan, task.id);
    if (!record) {
      status.state = status.attempts > 0 ? "failed" : "not_run";
      if (status.error.empty()) status.error = "not run";
    } else {
      status.state = record->ok ? "ok" : "failed";
      if (!record->ok) status.error = record->error;
      if (record->ok) status.error.clear();
      status.seconds = record->seconds;
      status.frames_ok = record->frames_ok;
      status.frames_failed = record->frames_failed;
      status.frame_errors = record->frame_errors;
    }
    summary.num_ok += status.state == "ok";
    summary.num_failed += status.state == "failed";
    summary.num_not_run += status.state == "not_run";
    summary.num_resumed += status.resumed;
    summary.num_attempts += status.attempts;
    // Fit frame failures are counted by the fit chunks; finish repeats them.
    if (task.kind != TaskKind::kFinish && task.kind != TaskKind::kShape) {
      summary.num_frame_failures += static_cast<int>(status.frame_errors.size());
    }
    summary.tasks.push_back(std::move(status));
  }
  summary.num_tasks = static_cast<int>(summary.tasks.size());
  WriteJsonFileAtomic(plan.output / "batch-summary.json", summary.ToJson());
  return summary;
}

nlohmann::json BatchSummary::ToJson() const {
  nlohmann::json list = nlohmann::json::array();
  for (const BatchTaskStatus& t : tasks) {
    list.push_back({{"id", t.id},
                    {"state", t.state},
                    {"attempts", t.attempts},
                    {"resumed", t.resumed},
                    {"error", t.error},
                    {"seconds", t.seconds},
                    {"frames_ok", t.frames_ok},
                    {"frames_failed", t.frames_failed},
                    {"frame_errors", t.frame_errors}});
  }
  return {{"format", kBatchSummaryFormat},
          {"version", kBatchSummaryVersion},
          {"executor", executor},
          {"output", output},
          {"ok", ok()},
          {"num_tasks", num_tasks},
          {"num_ok", num_ok},
          {"num_failed", num_failed},
          {"num_not_run", num_not_run},
          {"num_resumed", num_resumed},
          {"num_attempts", num_attempts},
          {"num_frame_failures", num_frame_failures},
          {"seconds", seconds},
          {"tasks", list}};
}

std::string BatchSummary::BriefReport() const {
  std::string out = fmt::format(
      "batch ({} executor): {} tasks, {} ok ({} done earlier), {} failed, {} not run; {} runs "
      "with retries; {} frame failures; {:.1f} s\n",
      executor, num_tasks, num_ok, num_resumed, num_failed, num_not_run, num_attempts,
      num_frame_failures, seconds);
  for (const BatchTaskStatus& t : tasks) {
    if (t.state != "ok") out += fmt::format("  {} {}: {}\n", t.id, t.state, t.error);
    for (const std::string& e : t.frame_errors) out += fmt::format("  {}: {}\n", t.id, e);
  }
  out += "outputs: " + output + " (summary: " + output + "/batch-summary.json)\n";
  return out;
}

}  // namespace footscan
