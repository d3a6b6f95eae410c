// `footscan export FIT [--recon R] -o DIR [--format ply,obj,gltf,csv]`: a fitted sequence as
// per-frame meshes, one glTF 2.0 file (morph targets + weight animation at the frame times)
// and a CSV of parameters and measurements (report/sequence_export.h; docs/report.md).
#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>
#include <string>

#include "core/error.h"
#include "report/sequence_export.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct ExportArgs {
  std::string fit, recon, session, output, mesh = "surface";
  std::vector<std::string> formats = {"ply", "gltf", "csv"};
  bool ascii_gltf = false;
  double frame_rate_hz = 0.0;
};

void SetupExport(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* command = app.add_subcommand("export", "Export a fitted sequence: PLY/OBJ per frame, glTF 2.0, CSV");
  command->add_option("fit", args->fit, "Fit output folder (footscan fit -o)")->required();
  command->add_option("-o,--output", args->output, "Output folder (created)")->required();
  command->add_option("--recon", args->recon, "Reconstruction folder: scans are exported too, frame times from it");
  command->add_option("--session", args->session, "Session folder: its rig's frame rate times the frames");
  command->add_option("--format", args->formats, "Formats: ply, obj, gltf, csv (default ply gltf csv)")
      ->delimiter(',');
  command->add_option("--mesh", args->mesh, "Mesh in the glTF: surface (smooth, default) or model")
      ->check(CLI::IsMember({"surface", "model"}));
  command->add_flag("--gltf-json", args->ascii_gltf, "Write fit.gltf (JSON, embedded buffer) instead of fit.glb");
  command->add_option("--frame-rate", args->frame_rate_hz,
                      "Frame rate for frame times without a reconstruction (default: the session's rig, else 60)");
  command->callback([args, &global] {
    SequenceExportOptions options;
    options.formats.clear();
    for (const std::string& format : args->formats) options.formats.push_back(ParseExportFormat(format));
    options.gltf.mesh = args->mesh == "model" ? FitMeshKind::kModel : FitMeshKind::kSurface;
    options.binary_gltf = !args->ascii_gltf;
    options.frame_rate_hz = args->frame_rate_hz;
    if (options.frame_rate_hz <= 0.0 && !args->session.empty()) {
      options.frame_rate_hz = FrameRateOfSession(args->session).value_or(0.0);
    }
    if (options.frame_rate_hz <= 0.0) options.frame_rate_hz = 60.0;
    const FitRun fit = ReadFitRun(args->fit);
    std::optional<ReconRun> recon;
    if (!args->recon.empty()) recon = ReadReconRun(args->recon);
    const SequenceExportSummary summary = ExportSequence(fit, recon ? &*recon : nullptr, options, args->output);
    if (global.json) {
      std::cout << summary.ToJson().dump(2) << "\n";
    } else {
      std::cout << summary.BriefReport();
    }
  });
}

const bool kRegistered = RegisterCommand("export", &SetupExport);

}  // namespace
}  // namespace footscan
