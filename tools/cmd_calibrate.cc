// `footscan calibrate` and `footscan eval calib`:
//   footscan calibrate --images SRC... --board FILE [--board-id ID] -o rig.json
//       calibrates cameras from plain image folders (each SRC is one camera: a directory or a
//       pattern like DIR/left*.jpg; images of one frame share the part matched by '*'); the
//       first camera is the world. Prints the summary (JSON with --json).
//   footscan eval calib RIG --truth TRUTH     errors of RIG against a known rig.
// The rig file is written atomically only after the calibration succeeded.
#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "calib/calib_eval.h"
#include "calib/calib_export.h"
#include "calib/calib_report.h"
#include "calib/calib_report_folder.h"
#include "calib/calibrate_images.h"
#include "calib/rig_io.h"
#include "core/progress.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct CalibrateArguments {
  std::vector<std::string> images;
  std::string board_file;
  std::string board_id;
  std::string output;
  std::string name = "calibrated";
  std::string report;  // report folder; empty: <output stem>_report beside the output
};

std::filesystem::path ReportFolder(const CalibrateArguments& args) {
  if (!args.report.empty()) return args.report;
  const std::filesystem::path output(args.output);
  return output.parent_path() / (output.stem().string() + "_report");
}

// Writes the report folder (pictures, report.md, OpenCV YAML and COLMAP exports), then the
// rig file last: a failure anywhere leaves no rig file behind, and every file is atomic.
std::filesystem::path WriteOutputs(const CalibrateArguments& args, const CalibrationResult& result) {
  const std::filesystem::path report = ReportFolder(args);
  WriteCalibrationReport(result, report);
  ExportOpenCvYaml(result.rig, report / "opencv");
  ExportColmapText(result.rig, report / "colmap");
  WriteRigFile(args.output, result.rig);
  return report;
}

void RunCalibrateImages(const CalibrateArguments& args, const GlobalOptions& global) {
  const std::vector<BoardDefinition> boards = LoadBoardFile(args.board_file);
  const BoardDefinition board =
      args.board_id.empty() ? boards.front() : LoadBoard(args.board_file, args.board_id);
  size_t num_files = 0;
  for (const std::string& source : args.images) num_files += ListImageSource(source).size();
  const auto mode = global.quiet || global.json ? ProgressReporter::Mode::kNever
                                                : ProgressReporter::Mode::kAuto;
  ImageSetDetections detections = [&] {
    ProgressReporter progress("detect", num_files, mode);
    return DetectInImageSources(args.images, board, DetectOptions{}, &progress);
  }();
  CalibrateOptions options;
  options.world = WorldFrame::kFirstCamera;
  options.bundle.num_threads = global.threads;
  CalibrationResult result = [&] {
    ProgressReporter progress("calibrate", detections.data.cameras.size() + 1, mode);
    return CalibrateRig(detections.data, options, &progress);
  }();
  result.rig.name = args.name;
  const std::filesystem::path report = WriteOutputs(args, result);
  if (global.json) {
    nlohmann::json json = CalibrationSummaryJson(result);
    json["output"] = args.output;
    json["report"] = report.string();
    json["num_images"] = detections.num_images;
    json["rejected"] = detections.rejected;
    std::cout << json.dump(2) << "\n";
  } else {
    std::cout << CalibrationSummaryText(result);
    std::cout << "images: " << detections.num_images << ", wrote " << args.output
              << ", report in " << report.string() << "\n";
  }
}

void SetupCalibrate(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<CalibrateArguments>();
  CLI::App* calibrate = app.add_subcommand(
      "calibrate", "Calibrate cameras from board images (intrinsics, extrinsics)");
  calibrate->add_option("--images", args->images,
                        "One image source per camera: a directory or DIR/prefix*.ext")
      ->required();
  calibrate->add_option("--board", args->board_file, "Board file (docs/formats-board.md)")
      ->required();
  calibrate->add_option("--board-id", args->board_id, "Board id in the file (default: first)");
  calibrate->add_option("-o,--output", args->output, "Rig file to write (JSON)")->required();
  calibrate->add_option("--name", args->name, "Rig name");
  calibrate->add_option("--report", args->report,
                        "Report folder (pictures, report.md, OpenCV/COLMAP exports); "
                        "default: <output stem>_report beside the output");
  calibrate->callback([args, &global] { RunCalibrateImages(*args, global); });
}

void SetupEval(CLI::App& app, const GlobalOptions& global) {
  // `footscan eval` may be shared with other modules' evaluations.
  CLI::App* eval = nullptr;
  try {
    eval = app.get_subcommand("eval");
  } catch (const CLI::OptionNotFound&) {
    eval = nullptr;
  }
  if (eval == nullptr) {
    eval = app.add_subcommand("eval", "Evaluate results against ground truth");
    eval->require_subcommand(1);
  }
  auto rig_file = std::make_shared<std::string>();
  auto truth_file = std::make_shared<std::string>();
  CLI::App* calib = eval->add_subcommand("calib", "Errors of a calibrated rig against the truth");
  calib->add_option("rig", *rig_file, "Calibrated rig file")->required();
  calib->add_option("--truth", *truth_file, "True rig file")->required();
  calib->callback([rig_file, truth_file, &global] {
    const RigCalibrationError error = CompareRigs(ReadRigFile(*rig_file), ReadRigFile(*truth_file));
    if (global.json) {
      std::cout << RigCalibrationErrorJson(error).dump(2) << "\n";
    } else {
      std::cout << RigCalibrationErrorText(error);
    }
  });
}

const bool kRegistered = RegisterCommand("calibrate", &SetupCalibrate);
const bool kRegisteredEval = RegisterCommand("eval-calib", &SetupEval);

}  // namespace
}  // namespace footscan
