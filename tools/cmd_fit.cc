// `footscan fit SESSION --recon OUT -o FIT`: fits the SUPR-Foot model to every reconstructed
// frame of a session (fitting/fit_sequence.h): side and shape from a few frames, then the pose
// tracked frame to frame in parallel chunks; resumable (frames with a record are kept);
// writes FIT/fit.json and FIT/frames/NNNNNN.{json,ply} (docs/formats.md, "Fit output").
// `--deformer FILE` adds the deformation network's stage (docs/deformer.md); `--heatmaps DIR`
// then writes the predicted deformation on the sole of a row of frames (DIR/deformer-heatmap.png).
#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/image.h"
#include "core/mesh_io.h"
#include "core/parallel.h"
#include "fitting/deformer_network.h"
#include "fitting/fit_sequence.h"
#include "fitting/foot_model_builder.h"
#include "fitting/supr_io.h"
#include "sim/deformation_heatmap.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct FitArgs {
  std::string session, recon, output, model, side = "auto";
  int num_betas = -1;  // all of the model's: the loaded heel's width needs them
  int shape_frames = 4;
  double scan_top_mm = FitOptions{}.scan_top_m * 1e3;
  bool restart = false;
  std::string deformer, heatmaps;
  int heatmap_frames = 6;
};

// The predicted deformation (surface with minus without the network's offsets, same pose) of
// up to `count` frames spread over the fit, in one row on one colour scale.
std::string WriteHeatmaps(const std::filesystem::path& fit_dir, const SequenceInput& input,
                          std::shared_ptr<const SuprModel> right_model, const std::string& dir,
                          int count) {
  std::vector<FrameFitRecord> records;
  for (frameset_id_t id : input.framesets) {
    const auto path = FrameRecordPath(fit_dir, id);
    if (!std::filesystem::exists(path)) continue;
    FrameFitRecord record = ReadFrameRecord(path);
    if (record.ok && record.linear) records.push_back(std::move(record));
  }
  if (records.empty()) {
    throw FailedPrecondition("--heatmaps: no frame of " + fit_dir.string() +
                             " was fitted with the deformer stage");
  }
  const bool left = records[0].side == "left";
  const auto model = left ? std::make_shared<const SuprModel>(MirrorFootModel(*right_model))
                          : right_model;
  const FootFitter fitter(model);
  std::vector<HeatmapPanel> panels;
  const size_t n = records.size(), k = std::min<size_t>(n, static_cast<size_t>(count));
  for (size_t j = 0; j < k; ++j) {
    const FrameFitRecord& record = records[k == 1 ? 0 : j * (n - 1) / (k - 1)];
    HeatmapPanel panel;
    panel.rigid = fitter.surface().Apply(FootWorldVertices(fitter.evaluator(), record.params));
    panel.deformed = MeshVertices(ReadMesh(FrameSurfacePath(fit_dir, record.frameset)));
    Eigen::VectorXd c(static_cast<Eigen::Index>(record.contact.size()));
    for (size_t v = 0; v < record.contact.size(); ++v) c[static_cast<Eigen::Index>(v)] = record.contact[v];
    const Eigen::VectorXd fine = fitter.surface().fine_from_coarse * c;
    for (Eigen::Index v = 0; v < fine.size(); ++v) panel.contact.push_back(fine[v] >= 0.5);
    panel.caption = "frameset " + std::to_string(record.frameset);
    panels.push_back(std::move(panel));
  }
  DeformationHeatmapOptions options;
  options.pixels_per_mm = 1.5;
  const Image image = MakeDeformationHeatmapRow(panels, fitter.surface().fine_faces, options);
  std::filesystem::create_directories(dir);
  const std::string file = (std::filesystem::path(dir) / "deformer-heatmap.png").string();
  WriteImage(file, image);
  return file;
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
  options.first_frame.scan_top_m = args.scan_top_mm * 1e-3;
  options.tracking.scan_top_m = args.scan_top_mm * 1e-3;
  options.resume = !args.restart;
  options.progress = !global.quiet;
  const auto model = LoadRightFootModel(args.model);
  if (!args.deformer.empty()) {
    auto network = std::make_shared<const DeformerNetwork>(DeformerNetwork::Load(args.deformer));
    network->CheckMatches(*model, args.deformer);
    options.deformer = network;
  } else if (!args.heatmaps.empty()) {
    throw InvalidArgument("--heatmaps shows the deformation network's offsets: it needs --deformer");
  }
  const nlohmann::json info = {{"session", args.session}, {"recon", args.recon},
                               {"model_file", args.model.empty() ? "built-in" : args.model},
                               {"deformer_file", args.deformer}};
  const SequenceFitSummary summary = FitSequence(input, model, options, args.output, info);
  std::string heatmap;
  if (!args.heatmaps.empty()) {
    heatmap = WriteHeatmaps(args.output, input, model, args.heatmaps, args.heatmap_frames);
  }
  if (global.json) {
    nlohmann::json json = summary.ToJson();
    if (!heatmap.empty()) json["heatmap"] = heatmap;
    std::cout << json.dump(2) << "\n";
  } else {
    std::cout << summary.BriefReport() << "output: " << args.output << "\n";
    if (!heatmap.empty()) std::cout << "heat map: " << heatmap << "\n";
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
  fit->add_option("--scan-top-mm", args->scan_top_mm,
                  "Scan vertices above this height are the leg and are not fitted (mm)")
      ->capture_default_str();
  fit->add_flag("--restart", args->restart, "Fit every frame again (no resume)");
  fit->add_option("--deformer", args->deformer,
                  "Deformation network .npz (footscan train-deformer): adds the deformer stage");
  fit->add_option("--heatmaps", args->heatmaps,
                  "Folder for the predicted-deformation heat map (needs --deformer)");
  fit->add_option("--heatmap-frames", args->heatmap_frames, "Frames in the heat-map row")
      ->check(CLI::Range(1, 24));
  fit->callback([args, &global] { RunFit(*args, global); });
}

const bool kRegistered = RegisterCommand("fit", &SetupFit);

}  // namespace
}  // namespace footscan
