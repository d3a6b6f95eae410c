#include "pipeline/batch_plan.h"

#include <fmt/format.h>

#include <algorithm>
#include <set>

#include "core/error.h"
#include "core/json_io.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

fs::path Resolve(const fs::path& base, const std::string& text) {
  const fs::path path(text);
  return (path.is_absolute() ? path : base / path).lexically_normal();
}

bool ValidName(const std::string& name) {
  return !name.empty() && name.size() <= 64 && name != "." && name != ".." &&
         std::all_of(name.begin(), name.end(), [](char c) {
           return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
         });
}

template <typename T>
T Ranged(const JsonReader& reader, const std::string& key, T fallback, T low, T high) {
  const T value = reader.GetOr<T>(key, fallback);
  if (value < low || value > high) {
    reader.Fail(key, fmt::format("expected a value in [{}, {}], got {}", low, high, value));
  }
  return value;
}

std::vector<BatchStep> ParseSteps(const JsonReader& root) {
  std::vector<BatchStep> steps;
  const std::vector<JsonReader> items = root.Array("steps");
  for (size_t i = 0; i < items.size(); ++i) {
    const std::string name = items[i].As<std::string>();
    BatchStep step;
    if (name == "reconstruct") {
      step = BatchStep::kReconstruct;
    } else if (name == "label") {
      step = BatchStep::kLabel;
    } else if (name == "fit") {
      step = BatchStep::kFit;
    } else if (name == "train") {
      step = BatchStep::kTrain;
    } else {
      items[i].Fail("", "expected \"reconstruct\", \"label\", \"fit\" or \"train\", got \"" +
                            name + "\"");
    }
    if (std::find(steps.begin(), steps.end(), step) != steps.end()) {
      items[i].Fail("", "step \"" + name + "\" listed twice");
    }
    if (!steps.empty() && step < steps.back()) {
      items[i].Fail("", "steps must be in the order reconstruct, label, fit, train");
    }
    if (step == BatchStep::kTrain &&
        std::find(steps.begin(), steps.end(), BatchStep::kFit) == steps.end()) {
      items[i].Fail("", "the train step needs the fit step (it trains on the fits)");
    }
    steps.push_back(step);
  }
  if (steps.empty() || steps[0] != BatchStep::kReconstruct) {
    root.Fail("steps", "expected a list starting with \"reconstruct\" (the other steps read "
                       "its meshes)");
  }
  return steps;
}

PlanSession ParseSession(const JsonReader& item, const fs::path& base) {
  item.ExpectOnlyKeys({"name", "path", "calibration", "frames", "side", "model"});
  PlanSession session;
  session.name = item.Get<std::string>("name");
  if (!ValidName(session.name)) {
    item.Fail("name", "expected 1 to 64 characters of [A-Za-z0-9_.-], got \"" + session.name +
                          "\"");
  }
  session.path = Resolve(base, item.Get<std::string>("path"));
  session.calibration = Resolve(base, item.Get<std::string>("calibration"));
  session.frames_text = item.GetOr<std::string>("frames", ":");
  try {
    session.frames = ParseFrameRange(session.frames_text);
  } catch (const InvalidArgument&) {
    item.Fail("frames", "expected a frame range A:B, A:, :B, : or A (indices, end exclusive), "
                        "got \"" + session.frames_text + "\"");
  }
  session.side = item.GetOr<std::string>("side", "auto");
  if (session.side != "auto" && session.side != "right" && session.side != "left") {
    item.Fail("side", "expected \"auto\", \"right\" or \"left\", got \"" + session.side + "\"");
  }
  const std::string model = item.GetOr<std::string>("model", "");
  if (!model.empty()) session.model = Resolve(base, model);
  return session;
}

void ParseOptions(const JsonReader& root, BatchPlan& plan) {
  if (!root.Has("options")) return;
  const JsonReader options = root.Object("options");
  options.ExpectOnlyKeys({"reconstruct", "label", "fit"});
  if (options.Has("reconstruct")) {
    const JsonReader recon = options.Object("reconstruct");
    recon.ExpectOnlyKeys({"frames_in_flight", "refraction", "skip_uncalibrated_cameras"});
    plan.reconstruct.frames_in_flight = Ranged(recon, "frames_in_flight", 2, 1, 64);
    plan.reconstruct.refraction = recon.GetOr<bool>("refraction", true);
    plan.reconstruct.skip_uncalibrated_cameras =
        recon.GetOr<bool>("skip_uncalibrated_cameras", false);
  }
  if (options.Has("label")) {
    const JsonReader label = options.Object("label");
    label.ExpectOnlyKeys({"max_distance_m", "max_normal_angle_rad", "min_island_vertices",
                          "transfer_radius_m", "transfer_max_height_m"});
    ContactLabelOptions& out = plan.label;
    out.max_distance_m = label.GetOr<double>("max_distance_m", out.max_distance_m);
    out.max_normal_angle_rad = label.GetOr<double>("max_normal_angle_rad", out.max_normal_angle_rad);
    out.min_island_vertices = label.GetOr<int>("min_island_vertices", out.min_island_vertices);
    out.transfer_radius_m = label.GetOr<double>("transfer_radius_m", out.transfer_radius_m);
    out.transfer_max_height_m =
        label.GetOr<double>("transfer_max_height_m", out.transfer_max_height_m);
    out.Check();
  }
  if (options.Has("fit")) {
    const JsonReader fit = options.Object("fit");
    fit.ExpectOnlyKeys({"num_betas", "shape_frames"});
    plan.fit.num_betas = Ranged(fit, "num_betas", -1, -1, 300);
    plan.fit.shape_frames = Ranged(fit, "shape_frames", 4, 1, 1000);
  }
}

void ParseExecutor(const JsonReader& root, ExecutorSettings& out) {
  if (!root.Has("executor")) return;
  const JsonReader executor = root.Object("executor");
  executor.ExpectOnlyKeys({"frames_per_task", "retries", "threads", "slurm"});
  out.frames_per_task = Ranged(executor, "frames_per_task", 64, 1, 10000);
  out.retries = Ranged(executor, "retries", 2, 0, 100);
  out.threads = Ranged(executor, "threads", 0, 0, 1024);
  if (!executor.Has("slurm")) return;
  const JsonReader slurm = executor.Object("slurm");
  slurm.ExpectOnlyKeys({"partition", "time_limit", "cpus_per_task", "mem_per_task_mb",
                        "poll_seconds", "extra_args"});
  SlurmSettings& s = out.slurm;
  s.partition = slurm.GetOr<std::string>("partition", "");
  s.time_limit = slurm.GetOr<std::string>("time_limit", s.time_limit);
  s.cpus_per_task = Ranged(slurm, "cpus_per_task", 2, 1, 256);
  s.mem_per_task_mb = Ranged(slurm, "mem_per_task_mb", 4096, 64, 10000000);
  s.poll_seconds = Ranged(slurm, "poll_seconds", 5.0, 0.1, 600.0);
  if (slurm.Has("extra_args")) {
    for (const JsonReader& arg : slurm.Array("extra_args")) {
      s.extra_args.push_back(arg.As<std::string>());
    }
  }
}

std::vector<std::string> SessionNames(const JsonReader& train, const std::string& key,
                                      const BatchPlan& plan) {
  std::vector<std::string> names;
  const std::vector<JsonReader> items = train.Array(key);
  for (const JsonReader& item : items) {
    const std::string name = item.As<std::string>();
    const bool known = std::any_of(plan.sessions.begin(), plan.sessions.end(),
                                   [&](const PlanSession& s) { return s.name == name; });
    if (!known) item.Fail("", "expected the name of a session of the plan, got \"" + name + "\"");
    if (std::find(names.begin(), names.end(), name) != names.end()) {
      item.Fail("", "session \"" + name + "\" listed twice");
    }
    names.push_back(name);
  }
  return names;
}

void ParseTrain(const JsonReader& root, int version, BatchPlan& plan) {
  const bool step = plan.Has(BatchStep::kTrain);
  if (!root.Has("train")) {
    if (step) root.Fail("train", "expected the train step's settings (an object with \"output\")");
    return;
  }
  if (version < 2) root.Fail("train", "the train step needs plan version 2");
  if (!step) root.Fail("train", "expected no train settings: the plan's steps do not include \"train\"");
  const JsonReader train = root.Object("train");
  train.ExpectOnlyKeys({"output", "sessions", "apply_to", "epochs", "patience", "seed",
                        "validation_fraction", "allow_no_validation", "batch_size"});
  PlanTrainOptions& out = plan.train;
  const std::string output = train.Get<std::string>("output");
  if (output.empty()) train.Fail("output", "expected a file name (the network .npz)");
  out.output = Resolve(plan.output, output);
  if (train.Has("sessions")) {
    out.sessions = SessionNames(train, "sessions", plan);
    if (out.sessions.empty()) train.Fail("sessions", "expected at least one session to train on");
  } else {
    for (const PlanSession& s : plan.sessions) out.sessions.push_back(s.name);
  }
  if (train.Has("apply_to")) out.apply_to = SessionNames(train, "apply_to", plan);
  out.epochs = Ranged(train, "epochs", 300, 1, 100000);
  out.patience = Ranged(train, "patience", 30, 1, 100000);
  out.seed = train.GetOr<uint64_t>("seed", 1);
  out.validation_fraction = Ranged(train, "validation_fraction", 0.2, 0.0, 0.9);
  out.batch_size = Ranged(train, "batch_size", 64, 1, 100000);
  out.allow_no_validation = train.GetOr<bool>("allow_no_validation", false);
  // One network for one model: every session it touches uses the same model file.
  const fs::path& model = plan.sessions[plan.SessionIndex(out.sessions[0])].model;
  for (const std::string key : {"sessions", "apply_to"}) {
    const std::vector<std::string>& names = key == "sessions" ? out.sessions : out.apply_to;
    for (size_t i = 0; i < names.size(); ++i) {
      if (plan.sessions[plan.SessionIndex(names[i])].model != model) {
        train.Fail(fmt::format("{}/{}", key, i),
                   fmt::format("expected a session with the same model as \"{}\" (one network "
                               "is trained for one model)", out.sessions[0]));
      }
    }
  }
}

}  // namespace

std::string BatchStepName(BatchStep step) {
  switch (step) {
    case BatchStep::kReconstruct: return "reconstruct";
    case BatchStep::kLabel: return "label";
    case BatchStep::kFit: return "fit";
    case BatchStep::kTrain: return "train";
  }
  return "?";
}

bool BatchPlan::Has(BatchStep step) const {
  return std::find(steps.begin(), steps.end(), step) != steps.end();
}

size_t BatchPlan::SessionIndex(const std::string& name) const {
  for (size_t i = 0; i < sessions.size(); ++i) {
    if (sessions[i].name == name) return i;
  }
  throw NotFound("the batch plan " + file.string() + " has no session '" + name + "'");
}

BatchPlan ParseBatchPlan(const nlohmann::json& document, const fs::path& file) {
  const std::string name = file.string();
  const JsonReader root(document, name);
  if (!document.is_object()) root.Fail("", "expected a JSON object (a footscan batch plan)");
  root.ExpectOnlyKeys(
      {"format", "version", "output", "steps", "sessions", "options", "train", "executor"});
  if (root.Get<std::string>("format") != kBatchPlanFormat) {
    root.Fail("format", fmt::format("expected \"{}\"", kBatchPlanFormat));
  }
  const int version = root.Get<int>("version");
  if (version < kBatchPlanMinVersion || version > kBatchPlanVersion) {
    root.Fail("version", fmt::format("expected {} to {} (this footscan reads versions {} to {})",
                                     kBatchPlanMinVersion, kBatchPlanVersion,
                                     kBatchPlanMinVersion, kBatchPlanVersion));
  }
  BatchPlan plan;
  plan.file = fs::absolute(file).lexically_normal();
  const fs::path base = plan.file.parent_path();
  plan.output = Resolve(base, root.Get<std::string>("output"));
  plan.steps = ParseSteps(root);
  const std::vector<JsonReader> sessions = root.Array("sessions");
  if (sessions.empty()) root.Fail("sessions", "expected at least one session");
  std::set<std::string> names;
  for (const JsonReader& item : sessions) {
    plan.sessions.push_back(ParseSession(item, base));
    if (!names.insert(plan.sessions.back().name).second) {
      item.Fail("name", "expected a unique name; \"" + plan.sessions.back().name +
                            "\" is used twice");
    }
  }
  ParseOptions(root, plan);
  ParseTrain(root, version, plan);
  ParseExecutor(root, plan.executor);
  return plan;
}

BatchPlan ReadBatchPlan(const fs::path& file) { return ParseBatchPlan(ReadJsonFile(file), file); }

nlohmann::json BatchPlan::ToJson() const {
  nlohmann::json json = {{"format", kBatchPlanFormat}, {"version", kBatchPlanVersion},
                         {"output", output.string()}};
  json["steps"] = nlohmann::json::array();
  for (BatchStep step : steps) json["steps"].push_back(BatchStepName(step));
  json["sessions"] = nlohmann::json::array();
  for (const PlanSession& s : sessions) {
    nlohmann::json item = {{"name", s.name}, {"path", s.path.string()},
                           {"calibration", s.calibration.string()}, {"frames", s.frames_text},
                           {"side", s.side}};
    if (!s.model.empty()) item["model"] = s.model.string();
    json["sessions"].push_back(item);
  }
  json["options"] = {
      {"reconstruct", {{"frames_in_flight", reconstruct.frames_in_flight},
                       {"refraction", reconstruct.refraction},
                       {"skip_uncalibrated_cameras", reconstruct.skip_uncalibrated_cameras}}},
      {"label", {{"max_distance_m", label.max_distance_m},
                 {"max_normal_angle_rad", label.max_normal_angle_rad},
                 {"min_island_vertices", label.min_island_vertices},
                 {"transfer_radius_m", label.transfer_radius_m},
                 {"transfer_max_height_m", label.transfer_max_height_m}}},
      {"fit", {{"num_betas", fit.num_betas}, {"shape_frames", fit.shape_frames}}}};
  if (Has(BatchStep::kTrain)) {
    json["train"] = {{"output", train.output.string()},
                     {"sessions", train.sessions},
                     {"apply_to", train.apply_to},
                     {"epochs", train.epochs},
                     {"patience", train.patience},
                     {"seed", train.seed},
                     {"validation_fraction", train.validation_fraction},
                     {"allow_no_validation", train.allow_no_validation},
                     {"batch_size", train.batch_size}};
  }
  json["executor"] = {{"frames_per_task", executor.frames_per_task},
                      {"retries", executor.retries},
                      {"threads", executor.threads},
                      {"slurm", {{"partition", executor.slurm.partition},
                                 {"time_limit", executor.slurm.time_limit},
                                 {"cpus_per_task", executor.slurm.cpus_per_task},
                                 {"mem_per_task_mb", executor.slurm.mem_per_task_mb},
                                 {"poll_seconds", executor.slurm.poll_seconds},
                                 {"extra_args", executor.slurm.extra_args}}}};
  return json;
}

}  // namespace footscan
