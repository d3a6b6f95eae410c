// `footscan fit SESSION --recon OUT -o FIT`: fits the SUPR-Foot model to every reconstructed
// frame of a session (fitting/fit_sequence.h): side and shape from a few frames, then the pose
// tracked frame to frame in parallel chunks; resumable (frames with a record are kept);
// writes FIT/fit.json and FIT/frames/NNNNNN.{json,ply} (docs/formats.md, "Fit output").
#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/parallel.h"
#include "fitting/fit_sequence.h"
#include "fitting/foot_model_builder.h"
#include "fitting/supr_io.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct FitArgs {
  std::string session, recon, output, model, side = "auto";
  int num_betas = -1;  // all of the model's: the loaded heel's width needs them
  int shape_frames = 4;
  bool restart = false;
};

// The right-foot model: a file (mirrored when it is a left model) or the built-in one.
std::shared_ptr<const SuprModel> RightModel(const std::string& file) {
  if (file.empty()) return std::make_shared<const SuprModel>(BuildFootModel().model);
  SuprModel model = LoadSuprModel(file);
  CheckFootModel(model);
  const bool left = !model.joint_names.empty() && model.joint_names[0].rfind("left", 0) == 0;
  if (left) model = MirrorFootModel(model);
  return std::make_shared<const SuprModel>(std::move(model));
}

void RunFit(const FitArgs& args, const GlobalOptions& global) {
  if (!std::filesystem::is_directory(args.session)) {
    throw NotFound("session folder " + args.session + " does not exist");
  }
  if (global.threads > 0) SetNumThreads(global.threads);
  const SequenceInput input = ReconFrames(args.recon);
  SequenceFitOptions options;
  options.side = args.side;
  options.first_frame.num_betas = args.num_betas;
  options.tracking.num_betas = args.num_betas;
  options.shape_frames = args.shape_frames;
  options.resume = !args.restart;
  options.progress = !global.quiet;
  const nlohmann::json info = {{"session", args.session}, {"recon", args.recon},
                               {"model_file", args.model.empty() ? "built-in" : args.model}};
  const SequenceFitSummary summary =
      FitSequence(input, RightModel(args.model), options, args.output, info);
  if (global.json) {
    std::cout << summary.ToJson().dump(2) << "\n";
  } else {
    std::cout << summary.BriefReport() << "output: " << args.output << "\n";
  }
}

void SetupFit(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<FitArgs>();
  CLI::App* fit = app.add_subcommand("fit", "Fit the SUPR-Foot model to reconstructed frames");
  fit->add_option("session", args->session, "Session folder")->required();
  fit->add_option("--recon", args->recon,
                  "Reconstruction output (OUT/frames/NNNNNN.ply, or a folder of NNNNNN.ply)")
      ->required();
  fit->add_option("-o,--output", args->output, "Fit output folder")->required();
  fit->add_option("--model", args->model, "SUPR-Foot model .npz (default: footscan's own)");
  fit->add_option("--side", args->side, "auto, right or left")
      ->check(CLI::IsMember({"auto", "right", "left"}));
  fit->add_option("--betas", args->num_betas, "Shape coefficients to fit (-1: all)")
      ->check(CLI::Range(-1, 300));
  fit->add_option("--shape-frames", args->shape_frames, "Frames of the shape estimate")
      ->check(CLI::Range(1, 1000));
  fit->add_flag("--restart", args->restart, "Fit every frame again (no resume)");
  fit->callback([args, &global] { RunFit(*args, global); });
}

const bool kRegistered = RegisterCommand("fit", &SetupFit);

}  // namespace
}  // namespace footscan
