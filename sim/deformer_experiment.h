// The deformation network's accuracy experiment on the simulated lab rig (issue 10):
//   1. training set: subjects (seeded foot-model shapes, right and left) x motions (rocking,
//      heel raise, toe curl, quiet standing, ankle flexion) at the rig's 60 Hz (every
//      `frame_stride`-th frame); the scan of a frame is the simulator's true deformed fine
//      surface with 0.3 mm normal noise, 3 holes and the 9 cm top cut (sim/fit_eval_scan.h, as
//      the fit tests use; no rendering); some frames lift the unloaded foot off the glass;
//   2. each sequence fitted linearly as FitSequence tracks it (first frame with the shape,
//      then pose tracking with the shape fixed), every frame registered and its residual moved
//      to rest pose (fitting/deformer_targets.h), a group per sequence;
//   3. the network trained (fitting/deformer_training.h);
//   4. test sequences of other subjects and other motions (other seeds, periods, amplitudes and
//      loads) fitted with the deformer stage; linear and deformer surfaces measured against
//      the true surface (sim/fit_eval.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/progress.h"
#include "fitting/deformer_targets.h"
#include "fitting/deformer_training.h"
#include "fitting/fit_frame.h"
#include "sim/deformation_heatmap.h"
#include "sim/fit_eval.h"
#include "sim/fit_eval_scan.h"
#include "sim/motions.h"
#include "sim/subjects.h"

namespace footscan {

struct ExperimentSequence {
  SubjectOptions subject;
  MotionOptions motion;
  int num_frames = 30;     // frames taken, >= 1
  int frame_stride = 4;    // rig frames between them (60 Hz motion), >= 1
  int lifted_every = 0;    // every n-th frame (n >= 2) the unloaded foot is lifted; 0: never
  double lift_m = 0.004;   // height of a lifted foot above the glass, metres
  std::string name() const;  // e.g. "right-seed3/rocking-seed7"
};

struct DeformerExperimentOptions {
  std::vector<ExperimentSequence> train, test;
  SimulatedScanOptions scan;
  FitOptions first_frame;  // the shape frame (all betas)
  FitOptions tracking;     // the tracked frames (shape fixed)
  DeformerTargetOptions targets;
  DeformerArchitecture architecture;
  DeformerTrainOptions training;
  uint64_t network_seed = 1;
  std::string heatmap_sequence;  // test sequence whose frames give heat-map panels ("" none)

  DeformerExperimentOptions();  // fit options as FitSequence's, no sequences
  // The default simulated training set: 8 subjects (4 right, 4 left) x 5 motions, 30 frames
  // each; test: 3 other subjects x 3 other motions.
  static DeformerExperimentOptions Default();
  // A small set for the unit test (3 x 3 sequences of 8 frames, 2 x 2 test sequences).
  static DeformerExperimentOptions Small();
};

// A simulated frame fitted linearly, in the dataset's terms.
DeformerDataset BuildSimulatedDeformerDataset(const std::vector<ExperimentSequence>& sequences,
                                              const DeformerExperimentOptions& options,
                                              DeformerDatasetSummary* summary = nullptr,
                                              ProgressReporter* progress = nullptr);

struct DeformerFrameResult {
  std::string sequence;
  double time_s = 0;
  bool truth_contact = false;  // the true foot touches the glass
  SurfaceError linear, deformer;
  double linear_iou = 0, deformer_iou = 0;
  double max_offset_m = 0;     // largest |rest offset| applied (0 when the refit was rejected)
  bool accepted = false;       // the deformer stage kept the network's refit (fit_frame.h)
};

struct DeformerEvaluation {
  std::vector<DeformerFrameResult> frames;
  FitAccuracy linear, deformer;  // means over the frames (contact: frames with true contact)
  double contact_error_reduction = 0;    // 1 - deformer / linear contact-region mean error
  int num_no_contact_frames = 0;
  double no_contact_max_increase_m = 0;  // max (deformer - linear) mean error, frames w/o contact
  int num_rejected = 0;                  // frames whose network refit was rejected (linear kept)
  int num_rejected_contact = 0;          // of them, frames with true contact
  std::vector<HeatmapPanel> panels;      // of options.heatmap_sequence
  double seconds = 0;
  nlohmann::json ToJson() const;
  std::string Table() const;
};

// Fits the test sequences with and without the network and measures both against the truth.
DeformerEvaluation EvaluateDeformer(std::shared_ptr<const DeformerNetwork> network,
                                    const std::vector<ExperimentSequence>& sequences,
                                    const DeformerExperimentOptions& options,
                                    ProgressReporter* progress = nullptr);

struct DeformerExperimentResult {
  DeformerDatasetSummary dataset;
  DeformerTrainSummary training;
  DeformerEvaluation evaluation;
  std::shared_ptr<const DeformerNetwork> network;
  nlohmann::json ToJson() const;
};

DeformerExperimentResult RunDeformerExperiment(const DeformerExperimentOptions& options,
                                               bool progress = false);

}  // namespace footscan
