// `footscan eval recon OUT --truth TRUTH [--json]`: a reconstruction output folder (footscan
// reconstruct) against the simulator's ground truth (footscan sim render / sim record):
// accuracy (scan to true surface: median, 95th percentile, mm), completeness within 1 mm
// (overall and on the sole) and the scan's height where the true sole touches the glass, per
// frame and pooled, of the foot below a height (the leg cut; --max-height-mm), and all samples
// by height band (sim/recon_eval.h has the definitions).
#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>
#include <string>

#include "sim/recon_eval.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct EvalReconArguments {
  std::string output;
  std::string truth;
  double threshold_mm = 1.0;
  double max_height_mm = 0.0;  // 0: per frame (the foot's leg cut, or below the scan's cap)
};

void SetupEvalRecon(CLI::App& app, const GlobalOptions& global) {
  // `footscan eval` is shared with the other modules' evaluations.
  CLI::App* eval = GetOrAddCommandGroup(app, "eval", "Evaluate results against ground truth");
  auto args = std::make_shared<EvalReconArguments>();
  CLI::App* recon = eval->add_subcommand(
      "recon", "Accuracy and completeness of reconstructed meshes against the simulator truth");
  recon->add_option("output", args->output, "Output folder of footscan reconstruct")->required();
  recon->add_option("--truth", args->truth, "Ground-truth folder (truth.json)")->required();
  recon->add_option("--threshold-mm", args->threshold_mm, "Completeness threshold, mm")
      ->check(CLI::PositiveNumber);
  recon->add_option("--max-height-mm", args->max_height_mm,
                    "Measure only below this height, mm (default: per frame, the true foot's leg "
                    "cut, or 2 mm below the scan's cap if lower)")
      ->check(CLI::PositiveNumber);
  recon->callback([args, &global] {
    ReconEvalOptions options;
    options.completeness_threshold_m = 1e-3 * args->threshold_mm;
    if (args->max_height_mm > 0.0) options.max_height_m = 1e-3 * args->max_height_mm;
    const ReconEval result = EvaluateReconOutput(args->output, args->truth, options);
    if (global.json) {
      std::cout << result.ToJson().dump(2) << "\n";
    } else {
      std::cout << result.Report();
    }
  });
}

const bool kRegistered = RegisterCommand("eval-recon", &SetupEvalRecon);

}  // namespace
}  // namespace footscan
