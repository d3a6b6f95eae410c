#include "pipeline/batch_fit.h"

#include <fmt/format.h>

#include <map>
#include <memory>
#include <mutex>

#include "core/error.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "core/mesh_io.h"
#include "core/parallel.h"
#include "fitting/deformer_targets.h"
#include "fitting/deformer_training.h"
#include "recon/reconstruct_session.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

// The right-foot model of a session, loaded once per process per file.
std::shared_ptr<const SuprModel> RightModel(const fs::path& file) {
  static std::mutex mutex;
  static std::map<fs::path, std::shared_ptr<const SuprModel>> cache;
  std::lock_guard lock(mutex);
  auto& model = cache[file];
  if (!model) model = LoadRightFootModel(file.string());
  return model;
}

// The reconstructed frames ("ok" records with their mesh) of some recon chunks, in order.
SequenceInput ReconInput(const BatchPlan& plan, size_t session,
                         const std::vector<const BatchTask*>& chunks) {
  auto files = std::make_shared<std::vector<fs::path>>();
  SequenceInput input;
  for (const BatchTask* chunk : chunks) {
    const fs::path dir = ReconChunkDir(plan, session, chunk->chunk);
    for (const ReconFrameRecord& record : ReadReconFrameRecords(dir)) {
      if (record.status != ReconFrameStatus::kOk) continue;
      input.framesets.push_back(record.frameset);
      files->push_back(dir / "frames" / record.mesh_file);
    }
  }
  input.load = [files](size_t i) { return ReadMesh(files->at(i)); };
  return input;
}

SequenceShape ReadShape(const BatchPlan& plan, size_t session) {
  return ReadSequenceShape(ShapeFilePath(FitDir(plan, session)));
}

// A link or the link replaced.
void Link(const fs::path& target, const fs::path& link) {
  std::error_code error;
  if (fs::is_symlink(fs::symlink_status(link)) && fs::read_symlink(link, error) == target) return;
  fs::remove(link);
  fs::create_symlink(target, link);
}

// The training input of a session, OUT/train/<s>: the session's reconstruction as one folder
// (recon/NNNNNN.ply, links to the chunks' meshes), its fit records (frames, a link to the fit's
// folder) and fit.json naming that reconstruction. BuildDeformerDataset reads one folder of
// scans per fit; the batch keeps them in chunks.
fs::path StageTrainInput(const BatchPlan& plan, const TaskGraph& graph, size_t session) {
  const fs::path stage = TrainInputDir(plan, session);
  const fs::path dir = stage / "recon";
  fs::create_directories(dir);
  for (const BatchTask* chunk : graph.Group(session, TaskKind::kRecon)) {
    const fs::path chunk_dir = ReconChunkDir(plan, session, chunk->chunk);
    for (const ReconFrameRecord& record : ReadReconFrameRecords(chunk_dir)) {
      if (record.status != ReconFrameStatus::kOk) continue;
      Link(chunk_dir / "frames" / record.mesh_file,
           dir / (FrameFileStem(record.frameset) + ".ply"));
    }
  }
  Link(FitDir(plan, session) / "frames", stage / "frames");
  nlohmann::json fit = ReadJsonFile(FitDir(plan, session) / "fit.json");
  fit["info"]["recon"] = dir.string();
  WriteJsonFileAtomic(stage / "fit.json", fit);
  return stage;
}

nlohmann::json FitInfo(const BatchPlan& plan, size_t session, const std::string& deformer) {
  const PlanSession& s = plan.sessions[session];
  return {{"session", s.path.string()},
          {"recon", (SessionOutputDir(plan, session) / "recon").string()},
          {"model_file", s.model.empty() ? "built-in" : s.model.string()},
          {"deformer_file", deformer},
          {"batch_plan", plan.file.string()}};
}

void AddChunk(const ChunkFitSummary& summary, TaskRecord& out) {
  out.frames_computed += summary.num_fitted + summary.num_failed;
  out.frames_skipped += summary.num_resumed;
  out.frames_ok += summary.num_fitted + summary.num_resumed;
  out.frames_failed += summary.num_failed;
  for (const std::string& e : summary.errors) out.frame_errors.push_back(e);
}

// Appends `part` (the samples of one session) to `all`, its groups named after the session.
void AppendDataset(DeformerDataset& all, const DeformerDataset& part, const std::string& name) {
  if (part.num_samples() == 0) return;
  if (all.num_samples() == 0) {
    all.layout = part.layout;
    all.inputs.resize(part.inputs.rows(), 0);
    all.targets.resize(part.targets.rows(), 0);
  } else if (part.inputs.rows() != all.inputs.rows() ||
             part.targets.rows() != all.targets.rows()) {
    throw FailedPrecondition("train: session '" + name + "' gives samples of another layout");
  }
  const int base = static_cast<int>(all.group_names.size());
  for (size_t g = 0; g < part.group_names.size(); ++g) {
    all.group_names.push_back(part.group_names.size() == 1 ? name
                                                           : name + "/" + part.group_names[g]);
  }
  for (int g : part.groups) all.groups.push_back(base + g);
  const Eigen::Index n = all.inputs.cols(), m = part.inputs.cols();
  all.inputs.conservativeResize(Eigen::NoChange, n + m);
  all.inputs.rightCols(m) = part.inputs;
  all.targets.conservativeResize(Eigen::NoChange, n + m);
  all.targets.rightCols(m) = part.targets;
}

}  // namespace

SequenceFitOptions BatchFitOptions(const BatchPlan& plan, const PlanSession& session) {
  SequenceFitOptions options;
  options.side = session.side;
  options.first_frame.num_betas = plan.fit.num_betas;
  options.tracking.num_betas = plan.fit.num_betas;
  options.shape_frames = plan.fit.shape_frames;
  options.progress = false;
  options.first_frame.contact = plan.label;
  options.tracking.contact = plan.label;
  return options;
}

std::filesystem::path TrainSummaryFile(const BatchPlan& plan) {
  fs::path file = plan.train.output;
  return file.replace_extension(".json");
}

void RunShapeTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                  TaskRecord& out) {
  const PlanSession& session = plan.sessions[task.session];
  const SequenceInput input =
      ReconInput(plan, task.session, graph.Group(task.session, TaskKind::kRecon));
  const SequenceShape shape = EstimateSequenceShape(input, RightModel(session.model),
                                                    BatchFitOptions(plan, session));
  fs::create_directories(FitDir(plan, task.session));
  WriteSequenceShape(ShapeFilePath(FitDir(plan, task.session)), shape);
  out.frames_computed = out.frames_ok = static_cast<int>(shape.framesets.size());
  out.frame_errors = shape.errors;
}

void RunFitTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                TaskRecord& out) {
  const PlanSession& session = plan.sessions[task.session];
  const std::vector<const BatchTask*> recon = graph.Group(task.session, TaskKind::kRecon);
  const SequenceInput input =
      ReconInput(plan, task.session, {recon.at(static_cast<size_t>(task.chunk))});
  const ChunkFitter fitter(RightModel(session.model), ReadShape(plan, task.session),
                           BatchFitOptions(plan, session));
  AddChunk(fitter.Fit(input, 0, input.framesets.size(), FitDir(plan, task.session)), out);
}

void RunFinishTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                   TaskRecord& out) {
  const PlanSession& session = plan.sessions[task.session];
  const SequenceInput input =
      ReconInput(plan, task.session, graph.Group(task.session, TaskKind::kRecon));
  const SequenceShape shape = ReadShape(plan, task.session);
  const SequenceFitSummary summary = WriteFitSummary(
      input.framesets, shape, SideFootModel(RightModel(session.model), shape.side)->name,
      BatchFitOptions(plan, session), FitDir(plan, task.session),
      FitInfo(plan, task.session, ""));
  out.frames_ok = summary.num_fitted;
  out.frames_failed = summary.num_failed;
}

void RunTrainTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask&,
                  TaskRecord& out) {
  const PlanTrainOptions& train = plan.train;
  const auto model = RightModel(plan.sessions.at(graph.train_sessions.at(0)).model);
  DeformerDataset dataset;
  nlohmann::json sessions = nlohmann::json::array();
  for (size_t s : graph.train_sessions) {
    DeformerDatasetSummary summary;
    const fs::path input = StageTrainInput(plan, graph, s);
    const DeformerDataset part = BuildDeformerDataset({input}, model, {}, &summary);
    AppendDataset(dataset, part, plan.sessions[s].name);
    out.frames_computed += summary.num_samples;
    out.frames_ok += summary.num_samples;
    for (const std::string& note : summary.notes) out.frame_errors.push_back("train: " + note);
    sessions.push_back({{"name", plan.sessions[s].name}, {"dataset", summary.ToJson()}});
  }
  if (dataset.num_samples() == 0) {
    throw FailedPrecondition("train: the fits of the train sessions have no usable frame");
  }
  DeformerTrainOptions options;
  options.max_epochs = train.epochs;
  options.patience = train.patience;
  options.seed = train.seed;
  options.batch_size = train.batch_size;
  // Held out: whole sessions (fitting/deformer_training.h decides what a single one gives).
  options.validation_fraction = train.validation_fraction;
  options.allow_no_validation = train.allow_no_validation;
  DeformerNetwork network(dataset.layout, DeformerArchitecture{}, train.seed);
  const DeformerTrainSummary summary = TrainDeformer(dataset, options, network);
  fs::create_directories(train.output.parent_path());
  network.Save(train.output.string());
  FOOTSCAN_LOG_INFO("pipeline", "train: {} samples of {} sessions, {}", dataset.num_samples(),
                    graph.train_sessions.size(), summary.BriefReport());
  WriteJsonFileAtomic(TrainSummaryFile(plan),
                      {{"format", kBatchTrainFormat}, {"version", kBatchTrainVersion},
                       {"output", train.output.string()}, {"num_samples", dataset.num_samples()},
                       {"sessions", sessions}, {"training", summary.ToJson()}});
}

void RunApplyTask(const BatchPlan& plan, const TaskGraph& graph, const BatchTask& task,
                  TaskRecord& out) {
  const PlanSession& session = plan.sessions[task.session];
  const auto model = RightModel(session.model);
  const std::string file = plan.train.output.string();
  auto network = std::make_shared<const DeformerNetwork>(DeformerNetwork::Load(file));
  network->CheckMatches(*model, file);
  SequenceFitOptions options = BatchFitOptions(plan, session);
  options.deformer = network;
  const SequenceShape shape = ReadShape(plan, task.session);
  const fs::path dir = DeformerFitDir(plan, task.session);
  fs::create_directories(dir);
  WriteSequenceShape(ShapeFilePath(dir), shape);
  // The chunks of the session's fit tasks (the same frame starts), in parallel.
  const ChunkFitter fitter(model, shape, options);
  const std::vector<const BatchTask*> recon = graph.Group(task.session, TaskKind::kRecon);
  std::vector<ChunkFitSummary> parts(recon.size());
  ParallelFor(0, recon.size(), [&](size_t k) {
    const SequenceInput input = ReconInput(plan, task.session, {recon[k]});
    parts[k] = fitter.Fit(input, 0, input.framesets.size(), dir);
  });
  for (const ChunkFitSummary& part : parts) AddChunk(part, out);
  const SequenceInput all = ReconInput(plan, task.session, recon);
  WriteFitSummary(all.framesets, shape, fitter.model().name, options, dir,
                  FitInfo(plan, task.session, file));
}

}  // namespace footscan
