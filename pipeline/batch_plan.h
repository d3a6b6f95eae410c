// A batch plan (docs/batch.md, "Plan file"): which sessions to process with which rig, which
// steps (reconstruct, label, fit, train), the options of each step, where the outputs go, and
// how the work is cut into tasks (frames per task, retries). Versioned JSON, read and validated
// here: every error names the file, the JSON path and what was expected. Version 2 added the
// train step (the deformation network from the plan's fits, optionally applied to sessions);
// version 1 plans still read.
//
//   {"format": "footscan-batch-plan", "version": 2, "output": "batch-out",
//    "steps": ["reconstruct", "label", "fit", "train"],
//    "sessions": [{"name": "s01", "path": "sessions/s01", "calibration": "rig.json",
//                  "frames": "0:200", "side": "auto"}],
//    "options": {"reconstruct": {...}, "label": {...}, "fit": {...}},
//    "train": {"output": "deformer.npz", "sessions": ["s01"], "apply_to": ["s02"]},
//    "executor": {"frames_per_task": 64, "retries": 2, "slurm": {...}}}
//
// Relative paths are relative to the plan file's folder.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "fitting/contact_labels.h"
#include "recon/reconstruct_session.h"

namespace footscan {

inline constexpr std::string_view kBatchPlanFormat = "footscan-batch-plan";
inline constexpr int kBatchPlanVersion = 2;     // written
inline constexpr int kBatchPlanMinVersion = 1;  // still read (no train step)

enum class BatchStep { kReconstruct, kLabel, kFit, kTrain };
std::string BatchStepName(BatchStep step);

// One session (or one frame range of it) to process.
struct PlanSession {
  std::string name;                  // unique, [A-Za-z0-9_.-]+: names OUT/<name>/ and tasks
  std::filesystem::path path;        // the recorded session folder
  std::filesystem::path calibration; // its rig file (footscan calibrate)
  std::string frames_text = ":";     // framesets A:B by position (recon/reconstruct_session.h)
  FrameRange frames;                 // parsed frames_text
  std::string side = "auto";         // foot side for the fit: auto, right or left
  std::filesystem::path model;       // SUPR-Foot .npz for the fit (empty: the built-in model)
};

struct PlanReconOptions {
  int frames_in_flight = 2;          // framesets reconstructed at once per task, [1, 64]
  bool refraction = true;            // refraction-exact cameras under the glass
  bool skip_uncalibrated_cameras = false;  // leave out cameras the rig lacks
};

struct PlanFitOptions {
  int num_betas = -1;                // shape coefficients fitted (-1: all of the model's)
  int shape_frames = 4;              // frames of the per-sequence shape estimate, [1, 1000]
};

// The train step: the deformation network (fitting/deformer_training.h) trained on the linear
// fits of `sessions`, then the sessions of `apply_to` refitted with it (OUT/<s>/fit-deformer).
struct PlanTrainOptions {
  std::filesystem::path output;          // the network .npz (relative: to the plan's output)
  std::vector<std::string> sessions;     // plan session names trained on (default: all)
  std::vector<std::string> apply_to;     // plan session names refitted with the network
  int epochs = 300;                      // maximum epochs, [1, 100000]
  int patience = 30;                     // early-stopping patience (epochs), [1, 100000]
  uint64_t seed = 1;                     // initialisation, shuffling and split seed
  double validation_fraction = 0.2;      // samples held out as whole sessions, [0, 0.9]
  bool allow_no_validation = false;      // accept validation_fraction 0 (no held-out samples)
  int batch_size = 64;                   // samples per Adam step, [1, 100000]
};

struct SlurmSettings {
  std::string partition;             // sbatch --partition (empty: the cluster's default)
  std::string time_limit = "02:00:00";  // sbatch --time per task
  int cpus_per_task = 2;             // sbatch --cpus-per-task, [1, 256]
  int mem_per_task_mb = 4096;        // sbatch --mem (MB), [64, 10^7]
  double poll_seconds = 5.0;         // sacct/squeue polling interval, [0.1, 600]
  std::vector<std::string> extra_args;  // more sbatch arguments (e.g. "--account=foot")
};

struct ExecutorSettings {
  int frames_per_task = 64;          // framesets per task (Slurm array element), [1, 10000];
                                     // 50..100 on a cluster
  int retries = 2;                   // resubmissions of a failed task, [0, 100]
  int threads = 0;                   // local executor: worker threads (0: all cores)
  SlurmSettings slurm;
};

struct BatchPlan {
  std::filesystem::path file;        // where it was read from (absolute)
  std::filesystem::path output;      // output root (absolute)
  std::vector<BatchStep> steps;      // in order; reconstruct first
  std::vector<PlanSession> sessions;
  PlanReconOptions reconstruct;
  ContactLabelOptions label;
  PlanFitOptions fit;
  PlanTrainOptions train;            // with the train step
  ExecutorSettings executor;

  bool Has(BatchStep step) const;
  // Index into sessions of a name (NotFound when it has none).
  size_t SessionIndex(const std::string& name) const;
  nlohmann::json ToJson() const;     // the plan as read, paths absolute (written to OUT/plan.json)
};

// Reads and validates a plan (IoError, ParseError naming the file, the field and the
// expectation; InvalidArgument for option values out of range).
BatchPlan ReadBatchPlan(const std::filesystem::path& file);
// The same from a parsed document; `file` names it in errors and anchors relative paths.
BatchPlan ParseBatchPlan(const nlohmann::json& document, const std::filesystem::path& file);

}  // namespace footscan
