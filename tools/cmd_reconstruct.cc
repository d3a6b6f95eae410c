// `footscan reconstruct SESSION --calib RIG [--frames A:B] [--backend ours] -o OUT [--json]
//      [--cap-height-mm H | --no-cap]`
// One mesh per frameset of a recorded session (recon/reconstruct_session.h): framesets in
// parallel and each frameset's stages in parallel, resumable (finished frames are skipped), a
// progress bar with ETA, per-frame failures recorded beside the meshes. Writes
//   OUT/frames/NNNNNN.ply, OUT/frames/NNNNNN.json, OUT/summary.json  (docs/formats.md)
// and prints the summary (JSON with --json). Exits 1 when any frame of the range failed, after
// every other frame was done and the summary was written.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <string>

#include "calib/rig_io.h"
#include "core/error.h"
#include "recon/reconstruct_session.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct ReconstructArguments {
  std::string session;
  std::string calib;
  std::string frames = ":";
  std::string backend = "ours";
  std::string output;
  int frames_in_flight = 2;
  bool no_refraction = false;
  bool skip_uncalibrated = false;
  double cap_height_mm = 1e3 * ReconOptions().cap_height_m;
  bool no_cap = false;
};

void RunReconstruct(const ReconstructArguments& args, const GlobalOptions& global) {
  SessionReconOptions options;
  options.frames = ParseFrameRange(args.frames);
  const std::optional<ReconBackend> backend = ParseReconBackend(args.backend);
  if (!backend) throw InvalidArgument(fmt::format("--backend '{}': expected ours", args.backend));
  options.recon.backend = *backend;
  options.recon.refraction = !args.no_refraction;
  options.recon.cap_height_m =
      args.no_cap ? std::numeric_limits<double>::quiet_NaN() : args.cap_height_mm / 1e3;
  options.frames_in_flight = args.frames_in_flight;
  options.skip_uncalibrated_cameras = args.skip_uncalibrated;
  options.progress = global.quiet || global.json ? ProgressReporter::Mode::kNever
                                                 : ProgressReporter::Mode::kAuto;
  const Rig rig = ReadRigFile(args.calib);
  const SessionReconSummary summary =
      ReconstructSession(args.session, rig, args.output, options, args.calib);
  if (global.json) {
    std::cout << summary.ToJson().dump(2) << "\n";
  } else {
    std::cout << summary.BriefReport() << "wrote " << args.output << "/frames and "
              << args.output << "/summary.json\n";
  }
  if (summary.num_failed > 0) {
    throw Error(fmt::format("{} of {} framesets failed (reasons in {}/summary.json); the others "
                            "were reconstructed",
                            summary.num_failed, summary.num_ok + summary.num_failed, args.output));
  }
}

void SetupReconstruct(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<ReconstructArguments>();
  CLI::App* command = app.add_subcommand(
      "reconstruct", "Reconstruct one mesh per frameset of a recorded session");
  command->add_option("session", args->session, "Recorded session folder")->required();
  command->add_option("--calib", args->calib, "Rig calibration file (footscan calibrate)")
      ->required();
  command->add_option("--frames", args->frames,
                      "Framesets A:B (indices, end exclusive; A: or :B open), default all");
  command->add_option("--backend", args->backend, "Fusion and meshing: ours")
      ->check(CLI::IsMember({"ours"}));
  command->add_option("-o,--output", args->output, "Output folder (resumed if it exists)")
      ->required();
  command->add_option("--frames-in-flight", args->frames_in_flight,
                      "Framesets reconstructed at once (memory grows with it)")
      ->check(CLI::Range(1, 64));
  command->add_flag("--no-refraction", args->no_refraction,
                    "Treat cameras under the glass as plain pinholes (for comparisons only)");
  command->add_option("--cap-height-mm", args->cap_height_mm,
                      "Cut the mesh this high above the glass and close it with a flat cap")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  command->add_flag("--no-cap", args->no_cap,
                    "Leave the mesh open where the views end (not watertight)");
  command->add_flag("--skip-uncalibrated", args->skip_uncalibrated,
                    "Leave out session cameras the rig has no calibration for");
  command->callback([args, &global] { RunReconstruct(*args, global); });
}

const bool kRegistered = RegisterCommand("reconstruct", &SetupReconstruct);

}  // namespace
}  // namespace footscan
