#include "pipeline/batch_task_run.h"

#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <sstream>

#include "calib/rig_io.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "core/mesh_io.h"
#include "pipeline/batch_fit.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

std::string HostName() {
  char name[256] = {};
  if (::gethostname(name, sizeof(name) - 1) != 0) return "?";
  return name;
}

std::string EnvOr(const char* name, const std::string& fallback) {
  const char* value = std::getenv(name);
  return value != nullptr ? value : fallback;
}

// FOOTSCAN_BATCH_FAIL_ONCE: throws the first time a listed task runs.
void MaybeInjectFailure(const BatchPlan& plan, const std::string& id) {
  std::stringstream list(EnvOr("FOOTSCAN_BATCH_FAIL_ONCE", ""));
  for (std::string item; std::getline(list, item, ',');) {
    if (item != id) continue;
    fs::path marker = TaskRecordFile(plan, id);
    marker.replace_extension(".failed-once");
    if (fs::exists(marker)) return;
    fs::create_directories(marker.parent_path());
    WriteFileAtomic(marker, "FOOTSCAN_BATCH_FAIL_ONCE\n");
    throw Error("injected failure (FOOTSCAN_BATCH_FAIL_ONCE=" + id + "), once");
  }
}

void LabelFrames(const BatchPlan& plan, const BatchTask& task, const fs::path& recon_dir) {
  const fs::path label_dir = LabelDir(plan, task.session);
  fs::create_directories(label_dir);
  for (const ReconFrameRecord& record : ReadReconFrameRecords(recon_dir)) {
    if (record.status != ReconFrameStatus::kOk) continue;
    const fs::path file = label_dir / (FrameFileStem(record.frameset) + ".json");
    if (fs::exists(file)) continue;
    const TriMesh mesh = ReadMesh(recon_dir / "frames" / record.mesh_file);
    const ScanContact contact = LabelScanContact(MeshVertices(mesh), MeshFaces(mesh), plan.label);
    std::vector<size_t> vertices;
    for (size_t v = 0; v < contact.labels.size(); ++v) {
      if (contact.labels[v]) vertices.push_back(v);
    }
    WriteJsonFileAtomic(file, {{"format", kBatchContactFormat}, {"version", kBatchContactVersion},
                               {"frameset", record.frameset}, {"mesh", record.mesh_file},
                               {"num_vertices", contact.labels.size()},
                               {"num_contact", contact.num_contact},
                               {"num_islands", contact.num_islands},
                               {"num_removed", contact.num_removed},
                               {"contact_vertices", vertices}});
  }
}

void RunRecon(const BatchPlan& plan, const BatchTask& task, TaskRecord& out) {
  const PlanSession& session = plan.sessions[task.session];
  SessionReconOptions options;
  options.frames = task.frames;
  options.frames_in_flight = plan.reconstruct.frames_in_flight;
  options.recon.refraction = plan.reconstruct.refraction;
  options.skip_uncalibrated_cameras = plan.reconstruct.skip_uncalibrated_cameras;
  options.progress = ProgressReporter::Mode::kNever;
  const fs::path dir = ReconChunkDir(plan, task.session, task.chunk);
  const SessionReconSummary summary = ReconstructSession(
      session.path, ReadRigFile(session.calibration), dir, options, session.calibration.string());
  out.frames_computed = static_cast<int>(summary.num_computed);
  out.frames_skipped = static_cast<int>(summary.num_skipped);
  out.frames_ok = static_cast<int>(summary.num_ok);
  out.frames_failed = static_cast<int>(summary.num_failed);
  for (const ReconFrameRecord& record : summary.records) {
    if (record.status == ReconFrameStatus::kFailed) {
      out.frame_errors.push_back(
          fmt::format("frameset {}: reconstruct: {}", record.frameset, record.error));
    }
  }
  if (plan.Has(BatchStep::kLabel)) LabelFrames(plan, task, dir);
}

}  // namespace

nlohmann::json TaskRecord::ToJson() const {
  return {{"format", kBatchTaskFormat}, {"version", kBatchTaskVersion},
          {"id", id},                   {"status", ok ? "ok" : "failed"},
          {"error", error},             {"attempt", attempt},
          {"executor", executor},       {"host", host},
          {"slurm_job", slurm_job},     {"seconds", seconds},
          {"frames", {{"computed", frames_computed}, {"skipped", frames_skipped},
                      {"ok", frames_ok}, {"failed", frames_failed}}},
          {"frame_errors", frame_errors}};
}

TaskRecord TaskRecord::FromJson(const nlohmann::json& json, const std::string& file) {
  const JsonReader root(json, file);
  if (root.Get<std::string>("format") != kBatchTaskFormat) {
    root.Fail("format", fmt::format("expected \"{}\"", kBatchTaskFormat));
  }
  if (root.Get<int>("version") != kBatchTaskVersion) {
    root.Fail("version", fmt::format("expected {}", kBatchTaskVersion));
  }
  TaskRecord record;
  record.id = root.Get<std::string>("id");
  const std::string status = root.Get<std::string>("status");
  if (status != "ok" && status != "failed") root.Fail("status", "expected \"ok\" or \"failed\"");
  record.ok = status == "ok";
  record.error = root.Get<std::string>("error");
  record.attempt = root.Get<int>("attempt");
  record.executor = root.Get<std::string>("executor");
  record.host = root.Get<std::string>("host");
  record.slurm_job = root.Get<std::string>("slurm_job");
  record.seconds = root.Get<double>("seconds");
  const JsonReader frames = root.Object("frames");
  record.frames_computed = frames.Get<int>("computed");
  record.frames_skipped = frames.Get<int>("skipped");
  record.frames_ok = frames.Get<int>("ok");
  record.frames_failed = frames.Get<int>("failed");
  for (const JsonReader& e : root.Array("frame_errors")) {
    record.frame_errors.push_back(e.As<std::string>());
  }
  return record;
}

std::optional<TaskRecord> ReadTaskRecord(const BatchPlan& plan, const std::string& task_id) {
  const fs::path file = TaskRecordFile(plan, task_id);
  if (!fs::exists(file)) return std::nullopt;
  TaskRecord record = TaskRecord::FromJson(ReadJsonFile(file), file.string());
  if (record.id != task_id) {
    throw ParseError(file.string(), "/id", "expected \"" + task_id + "\", got \"" + record.id + "\"");
  }
  return record;
}

TaskRecord RunBatchTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                        const TaskRunOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  TaskRecord record;
  record.id = task.id;
  record.attempt = options.attempt;
  record.executor = options.executor;
  record.host = HostName();
  const std::string array_job = EnvOr("SLURM_ARRAY_JOB_ID", "");
  record.slurm_job = array_job.empty() ? EnvOr("SLURM_JOB_ID", "")
                                       : array_job + "_" + EnvOr("SLURM_ARRAY_TASK_ID", "");
  FOOTSCAN_LOG_INFO("pipeline", "task {} (attempt {}) on {}", task.id, options.attempt, record.host);
  try {
    MaybeInjectFailure(plan, task.id);
    switch (task.kind) {
      case TaskKind::kRecon: RunRecon(plan, task, record); break;
      case TaskKind::kShape: RunShapeTask(plan, graph, task, record); break;
      case TaskKind::kFit: RunFitTask(plan, graph, task, record); break;
      case TaskKind::kFinish: RunFinishTask(plan, graph, task, record); break;
      case TaskKind::kTrain: RunTrainTask(plan, graph, task, record); break;
      case TaskKind::kApply: RunApplyTask(plan, graph, task, record); break;
    }
    record.ok = true;
  } catch (const std::exception& e) {
    record.ok = false;
    record.error = e.what();
    FOOTSCAN_LOG_WARN("pipeline", "task {} failed: {}", task.id, e.what());
  }
  record.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const fs::path file = TaskRecordFile(plan, task.id);
  fs::create_directories(file.parent_path());
  WriteJsonFileAtomic(file, record.ToJson());
  return record;
}

}  // namespace footscan
