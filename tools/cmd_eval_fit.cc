// `footscan eval fit FIT --truth TRUTH`: errors of a fit output folder against the simulator's
// ground truth (sim/fit_eval.h): vertex errors (mean, 95th percentile; overall and in the
// contact region), contact IoU, measurement errors, in millimetres.
#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>
#include <string>

#include "sim/fit_eval.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

void SetupEvalFit(CLI::App& app, const GlobalOptions& global) {
  // `footscan eval` is shared with the other modules' evaluations.
  CLI::App* eval = GetOrAddCommandGroup(app, "eval", "Evaluate results against ground truth");
  auto fit_dir = std::make_shared<std::string>();
  auto truth_dir = std::make_shared<std::string>();
  CLI::App* fit = eval->add_subcommand("fit", "Errors of a model fit against the truth");
  fit->add_option("fit", *fit_dir, "Fit output folder (footscan fit -o)")->required();
  fit->add_option("--truth", *truth_dir, "Ground-truth folder of the simulated session")
      ->required();
  fit->callback([fit_dir, truth_dir, &global] {
    const FitEvaluation evaluation = EvaluateFit(*fit_dir, *truth_dir);
    if (global.json) {
      std::cout << evaluation.ToJson().dump(2) << "\n";
    } else {
      std::cout << evaluation.Table();
    }
  });
}

const bool kRegistered = RegisterCommand("eval-fit", &SetupEvalFit);

}  // namespace
}  // namespace footscan
