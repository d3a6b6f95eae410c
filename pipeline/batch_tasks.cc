#include "pipeline/batch_tasks.h"

#include <fmt/format.h>

#include <algorithm>

#include "capture/session_reader.h"
#include "core/error.h"

namespace footscan {

std::string TaskKindName(TaskKind kind) {
  switch (kind) {
    case TaskKind::kRecon: return "recon";
    case TaskKind::kShape: return "shape";
    case TaskKind::kFit: return "fit";
    case TaskKind::kFinish: return "finish";
    case TaskKind::kTrain: return "train";
    case TaskKind::kApply: return "apply";
  }
  return "?";
}

const BatchTask& TaskGraph::Find(const std::string& id) const {
  for (const BatchTask& task : tasks) {
    if (task.id == id) return task;
  }
  throw NotFound("the batch plan has no task '" + id +
                 "' (tasks are <session>/recon/<k>, <session>/shape, <session>/fit/<k>, "
                 "<session>/finish, train, <session>/apply)");
}

std::vector<const BatchTask*> TaskGraph::Group(size_t session, TaskKind kind) const {
  std::vector<const BatchTask*> group;
  for (const BatchTask& task : tasks) {
    if (task.session == session && task.kind == kind) group.push_back(&task);
  }
  return group;
}

std::vector<const BatchTask*> TaskGraph::Dependencies(const BatchTask& task) const {
  switch (task.kind) {
    case TaskKind::kRecon: return {};
    case TaskKind::kShape: return Group(task.session, TaskKind::kRecon);
    case TaskKind::kFit: return Group(task.session, TaskKind::kShape);
    case TaskKind::kFinish: return Group(task.session, TaskKind::kFit);
    case TaskKind::kTrain: {
      std::vector<const BatchTask*> finishes;
      for (size_t s : train_sessions) {
        for (const BatchTask* t : Group(s, TaskKind::kFinish)) finishes.push_back(t);
      }
      return finishes;
    }
    case TaskKind::kApply: {
      std::vector<const BatchTask*> before = Group(session_count, TaskKind::kTrain);
      for (const BatchTask* t : Group(task.session, TaskKind::kShape)) before.push_back(t);
      return before;
    }
  }
  return {};
}

TaskGraph BuildTaskGraph(const BatchPlan& plan) {
  TaskGraph graph;
  const size_t per_task = static_cast<size_t>(plan.executor.frames_per_task);
  for (size_t s = 0; s < plan.sessions.size(); ++s) {
    const PlanSession& session = plan.sessions[s];
    Expected<SessionReader> reader = SessionReader::Open(session.path);
    if (!reader) {
      throw NotFound(fmt::format("batch plan {}: session '{}' ({}): {}", plan.file.string(),
                                 session.name, session.path.string(), reader.status().message()));
    }
    const size_t n = reader->num_framesets();
    graph.session_framesets.push_back(n);
    const size_t first = session.frames.first, end = std::min(session.frames.end, n);
    if (first >= end) {
      throw InvalidArgument(fmt::format(
          "batch plan {}: session '{}': frames \"{}\" selects no frameset (the session has {})",
          plan.file.string(), session.name, session.frames_text, n));
    }
    std::vector<FrameRange> chunks;
    for (size_t begin = first; begin < end; begin += per_task) {
      chunks.push_back({begin, std::min(end, begin + per_task)});
    }
    auto add = [&](TaskKind kind, int chunk, FrameRange frames) {
      BatchTask task;
      task.kind = kind;
      task.session = s;
      task.chunk = chunk;
      task.frames = frames;
      task.id = chunk < 0 ? fmt::format("{}/{}", session.name, TaskKindName(kind))
                          : fmt::format("{}/{}/{}", session.name, TaskKindName(kind), chunk);
      graph.tasks.push_back(task);
    };
    for (size_t k = 0; k < chunks.size(); ++k) add(TaskKind::kRecon, static_cast<int>(k), chunks[k]);
    if (!plan.Has(BatchStep::kFit)) continue;
    add(TaskKind::kShape, -1, {first, end});
    for (size_t k = 0; k < chunks.size(); ++k) add(TaskKind::kFit, static_cast<int>(k), chunks[k]);
    add(TaskKind::kFinish, -1, {first, end});
  }
  graph.session_count = plan.sessions.size();
  if (!plan.Has(BatchStep::kTrain)) return graph;
  BatchTask train;
  train.id = std::string(kTrainTaskId);
  train.kind = TaskKind::kTrain;
  train.session = plan.sessions.size();
  graph.tasks.push_back(train);
  for (const std::string& name : plan.train.sessions) {
    graph.train_sessions.push_back(plan.SessionIndex(name));
  }
  for (const std::string& name : plan.train.apply_to) {
    const size_t s = plan.SessionIndex(name);
    BatchTask apply;
    apply.id = name + "/" + TaskKindName(TaskKind::kApply);
    apply.kind = TaskKind::kApply;
    apply.session = s;
    apply.frames = graph.Group(s, TaskKind::kFinish).at(0)->frames;
    graph.tasks.push_back(apply);
  }
  return graph;
}

std::filesystem::path SessionOutputDir(const BatchPlan& plan, size_t session) {
  return plan.output / plan.sessions.at(session).name;
}

std::filesystem::path ReconChunkDir(const BatchPlan& plan, size_t session, int chunk) {
  return SessionOutputDir(plan, session) / "recon" / fmt::format("chunk-{:04d}", chunk);
}

std::filesystem::path LabelDir(const BatchPlan& plan, size_t session) {
  return SessionOutputDir(plan, session) / "labels";
}

std::filesystem::path FitDir(const BatchPlan& plan, size_t session) {
  return SessionOutputDir(plan, session) / "fit";
}

std::filesystem::path DeformerFitDir(const BatchPlan& plan, size_t session) {
  return SessionOutputDir(plan, session) / "fit-deformer";
}

std::filesystem::path TrainInputDir(const BatchPlan& plan, size_t session) {
  return plan.output / "train" / plan.sessions.at(session).name;
}

std::filesystem::path TaskRecordFile(const BatchPlan& plan, const std::string& task_id) {
  std::string name = task_id;
  std::replace(name.begin(), name.end(), '/', '.');
  return plan.output / "tasks" / (name + ".json");
}

}  // namespace footscan
