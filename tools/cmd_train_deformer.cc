// `footscan train-deformer FIT_RUNS... -o deformer.npz`: trains the contact-conditioned
// deformation network (fitting/deformer_training.h) on the registrations of fitted sequences
// (fitting/deformer_targets.h): every fitted frame of every run is a sample, each run a group
// of the held-out validation split (one run: its last frames; --no-validation to train
// without, which can memorise). Prints the samples, epochs, train/validation RMS (mm) and
// the time, or JSON with --json. docs/deformer.md.
#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/error.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "fitting/deformer_targets.h"
#include "fitting/deformer_training.h"
#include "fitting/foot_model_builder.h"
#include "fitting/supr_io.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct TrainArgs {
  std::vector<std::string> runs;
  std::string output, model, dataset;
  int epochs = 300;
  int patience = 30;
  uint64_t seed = 1;
  double validation_fraction = 0.2;
  double weight_decay = DeformerTrainOptions{}.weight_decay;
  bool no_validation = false;
};

void RunTrain(const TrainArgs& args, const GlobalOptions& global) {
  if (global.threads > 0) SetNumThreads(global.threads);
  std::vector<std::filesystem::path> runs(args.runs.begin(), args.runs.end());
  const auto model = LoadRightFootModel(args.model);
  DeformerDatasetSummary data_summary;
  const DeformerDataset dataset = BuildDeformerDataset(runs, model, {}, &data_summary);
  if (!args.dataset.empty()) WriteDeformerDataset(args.dataset, dataset);
  DeformerTrainOptions options;
  options.max_epochs = args.epochs;
  options.patience = args.patience;
  options.seed = args.seed;
  options.weight_decay = args.weight_decay;
  // Held-out frames are required: whole runs, or the last frames of a single run.
  options.validation_fraction = args.no_validation ? 0.0 : args.validation_fraction;
  options.allow_no_validation = args.no_validation;
  DeformerNetwork network(dataset.layout, DeformerArchitecture{}, args.seed);
  ProgressReporter progress("train", static_cast<size_t>(options.max_epochs),
                            global.quiet ? ProgressReporter::Mode::kNever
                                         : ProgressReporter::Mode::kAuto);
  const DeformerTrainSummary summary = TrainDeformer(dataset, options, network, &progress);
  progress.Finish();
  network.Save(args.output);
  if (global.json) {
    nlohmann::json json = {{"output", args.output}, {"dataset", data_summary.ToJson()},
                           {"training", summary.ToJson()}};
    std::cout << json.dump(2) << "\n";
    return;
  }
  const double train_rms = summary.train_rms_m.empty() ? 0.0
                           : summary.train_rms_m[static_cast<size_t>(std::max(0, summary.best_epoch))];
  std::cout << fmt::format(
      "samples: {} from {} runs ({} frames skipped); registration scan RMS {:.2f} -> {:.2f} mm, "
      "mean offset {:.2f} mm\n"
      "epochs: {} (best {}), train RMS {:.3f} mm, validation RMS {:.3f} mm ({} samples: {})\n"
      "time: targets {:.1f} s, training {:.1f} s\noutput: {}\n",
      data_summary.num_samples, data_summary.num_runs, data_summary.num_skipped,
      data_summary.mean_scan_rms_before_m * 1e3, data_summary.mean_scan_rms_after_m * 1e3,
      data_summary.mean_offset_m * 1e3, summary.epochs_run, summary.best_epoch + 1, train_rms * 1e3,
      summary.best_validation_rms_m * 1e3, summary.validation_samples,
      summary.validation_groups.empty() ? std::string("none")
                                        : fmt::format("{}", fmt::join(summary.validation_groups, ", ")),
      data_summary.seconds,
      summary.seconds, args.output);
}

void SetupTrain(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand(
      "train-deformer", "Train the contact deformation network on fitted sequences");
  cmd->add_option("runs", args->runs, "Fit output folders (footscan fit -o)")->required();
  cmd->add_option("-o,--output", args->output, "Network weights file (.npz)")->required();
  cmd->add_option("--model", args->model, "SUPR-Foot model .npz (default: footscan's own)");
  cmd->add_option("--epochs", args->epochs, "Maximum epochs")->check(CLI::Range(1, 100000));
  cmd->add_option("--patience", args->patience, "Early-stopping patience (epochs)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--seed", args->seed, "Initialisation, shuffling and split seed");
  cmd->add_option("--validation-fraction", args->validation_fraction,
                  "Share of samples held out for early stopping: whole runs, or the last frames "
                  "of a single run")
      ->check(CLI::Range(0.01, 0.9));
  cmd->add_flag("--no-validation", args->no_validation,
                "Train without held-out samples (the training loss decides; can memorise)");
  cmd->add_option("--weight-decay", args->weight_decay,
                  "Fixed part of the decoupled weight decay (AdamW), added to 230 / training samples")
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_option("--dataset", args->dataset, "Also write the training set (.npz)");
  cmd->callback([args, &global] { RunTrain(*args, global); });
}

const bool kRegistered = RegisterCommand("train-deformer", &SetupTrain);

}  // namespace
}  // namespace footscan
