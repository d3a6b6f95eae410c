// `footscan calibrate` and `footscan eval calib`:
//   footscan calibrate SESSION [--board FILE] [--rig PRIOR] [--world-frame N] -o rig.json
//       calibrates the cameras of a recorded session (every frameset one board pose; camera
//       ids and names from the session; roles, plate and nominal intrinsics from PRIOR or the
//       session's rig.json; the board from FILE or the session's boards.json). Writes the
//       report folder (--report, default <output stem>_report). Detections are cached per
//       frameset in <report>/detections as they are made: a run killed part way and started
//       again resumes there and writes the same rig.
//   footscan calibrate --images SRC... --board FILE [--board-id ID] -o rig.json
//       calibrates cameras from plain image folders (each SRC is one camera: a directory or a
//       pattern like DIR/left*.jpg; images of one frame share the part matched by '*'); the
//       first camera is the world. Prints the summary (JSON with --json).
//       With --truth DIR (a simulated session's truth folder), also reports the detector's
//       error against the true projections per camera and the rig's errors against the truth.
//   footscan eval calib RIG --truth TRUTH     errors of RIG against a known rig.
// The rig file is written atomically only after the calibration succeeded.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calib/calib_eval.h"
#include "calib/calib_export.h"
#include "calib/calib_report.h"
#include "calib/calib_report_folder.h"
#include "calib/calibrate_images.h"
#include "calib/calibrate_session.h"
#include "calib/detection_truth.h"
#include "calib/rig_io.h"
#include "capture/session_reader.h"
#include "core/error.h"
#include "core/progress.h"
#include "sim/ground_truth.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct CalibrateArguments {
  std::string session;  // recorded session folder, or empty with --images
  std::string rig_prior;  // rig prior for a session (default: the session's rig.json)
  std::vector<std::string> images;
  std::string board_file;
  std::string board_id;
  std::string output;
  std::string name = "calibrated";
  std::string report;  // report folder; empty: <output stem>_report beside the output
  int world_frame = 0;  // frameset of the board lying on the glass on the marks
  std::string truth;    // simulated session's truth folder (detector and rig errors), or empty
};

// The session's own board file (written by `footscan sim record`, or put there by the
// operator): SESSION/boards.json.
constexpr const char* kSessionBoardFile = "boards.json";

std::filesystem::path ReportFolder(const CalibrateArguments& args) {
  if (!args.report.empty()) return args.report;
  const std::filesystem::path output(args.output);
  return output.parent_path() / (output.stem().string() + "_report");
}

// The rig in the world frame of ARCHITECTURE.md exactly: the estimated glass top becomes the
// plane z = 0 with normal +z (the board on the glass fixes the frame only up to the plate's
// estimated tilt, a few hundredths of a degree), the origin the old one's foot on that plane.
// Reconstruction requires it. Cameras: cam_from_new = cam_from_old * old_from_new, with
// old_from_new(x) = R^T x + offset n, R the rotation taking n to +z.
Rig InGlassFrame(Rig rig) {
  if (!rig.plate) return rig;
  const Eigen::Vector3d n = rig.plate->normal.normalized();
  const Eigen::Quaterniond new_from_old = Eigen::Quaterniond::FromTwoVectors(n, Eigen::Vector3d::UnitZ());
  const Eigen::Quaterniond old_from_new = new_from_old.conjugate();
  const Eigen::Vector3d shift = rig.plate->offset_m * n;
  for (RigCamera& camera : rig.cameras) {
    const Rigid3d& old = camera.cam_from_world;
    camera.cam_from_world = Rigid3d(old.rotation * old_from_new, old.rotation * shift + old.translation);
  }
  rig.plate->normal = Eigen::Vector3d::UnitZ();
  rig.plate->offset_m = 0.0;
  return rig;
}

// Writes the report folder (pictures, report.md, report.html, OpenCV YAML and COLMAP exports), then the
// rig file last: a failure anywhere leaves no rig file behind, and every file is atomic.
std::filesystem::path WriteOutputs(const CalibrateArguments& args, const CalibrationResult& result) {
  const std::filesystem::path report = ReportFolder(args);
  WriteCalibrationReport(result, report);
  const Rig rig = InGlassFrame(result.rig);
  ExportOpenCvYaml(rig, report / "opencv");
  ExportColmapText(rig, report / "colmap");
  WriteRigFile(args.output, rig);
  return report;
}

BoardDefinition LoadChosenBoard(const CalibrateArguments& args) {
  std::filesystem::path file = args.board_file;
  if (file.empty() && !args.session.empty()) file = std::filesystem::path(args.session) / kSessionBoardFile;
  if (file.empty() || !std::filesystem::exists(file)) {
    throw InvalidArgument(fmt::format(
        "footscan calibrate: no board file{}; pass --board FILE (docs/formats.md, board files)",
        args.session.empty() ? "" : fmt::format(" (the session has no {})", file.string())));
  }
  const std::vector<BoardDefinition> boards = LoadBoardFile(file);
  return args.board_id.empty() ? boards.front() : LoadBoard(file, args.board_id);
}

// Removes the detection cache (and the report folder if nothing else is in it): used when
// no frame shows the board, so that a failed run leaves nothing behind.
void RemoveDetectionCache(const std::filesystem::path& report, const std::filesystem::path& cache) {
  std::error_code error;
  std::filesystem::remove_all(cache, error);
  if (std::filesystem::is_empty(report, error)) std::filesystem::remove(report, error);
}

void RunCalibrateImages(const CalibrateArguments& args, const GlobalOptions& global) {
  const BoardDefinition board = LoadChosenBoard(args);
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

// The detector's errors against the truth of a simulated session and the rig's errors against
// the true rig, as JSON ("detector_truth", "rig_errors") or text.
struct TruthComparison {
  DetectionTruthReport detector;
  RigCalibrationError rig;
};

// Read before anything is detected or written: a wrong folder fails early.
GroundTruth ReadCalibrationTruth(const std::filesystem::path& dir) {
  GroundTruth truth = ReadGroundTruth(dir);
  if (!truth.calibration) {
    throw InvalidArgument(fmt::format("footscan calibrate --truth {}: not the truth of a "
                                      "calibration session (kind \"{}\")", dir.string(), truth.kind));
  }
  return truth;
}

TruthComparison CompareWithTruth(const GroundTruth& truth, const CalibrationData& data,
                                 const Rig& calibrated) {
  std::vector<std::optional<Rigid3d>> poses(static_cast<size_t>(data.num_frames));
  for (const CalibBoardPose& pose : truth.calibration->poses) {
    if (pose.frameset >= 0 && pose.frameset < data.num_frames) {
      poses[static_cast<size_t>(pose.frameset)] = pose.world_from_board;
    }
  }
  return {CompareDetectionsWithTruth(data, truth.rig, poses), CompareRigs(calibrated, truth.rig)};
}

void RunCalibrateSession(const CalibrateArguments& args, const GlobalOptions& global) {
  const BoardDefinition board = LoadChosenBoard(args);
  const auto mode = global.quiet || global.json ? ProgressReporter::Mode::kNever
                                                : ProgressReporter::Mode::kAuto;
  std::optional<std::filesystem::path> prior;
  if (!args.rig_prior.empty()) prior = args.rig_prior;
  std::optional<GroundTruth> known_truth;
  if (!args.truth.empty()) known_truth = ReadCalibrationTruth(args.truth);
  const size_t num_framesets = [&] {
    Expected<SessionReader> reader = SessionReader::Open(args.session);
    if (!reader) throw NotFound(fmt::format("{}: {}", args.session, reader.status().ToString()));
    return reader->num_framesets();
  }();
  const std::filesystem::path report_folder = ReportFolder(args);
  const std::filesystem::path cache = report_folder / "detections";
  SessionDetections detections = [&] {
    ProgressReporter progress("detect", num_framesets, mode);
    try {
      return DetectInSession(args.session, board, prior, DetectOptions{}, &progress, cache);
    } catch (const NotFound&) {
      RemoveDetectionCache(report_folder, cache);
      throw;
    }
  }();
  CalibrateOptions options;
  options.world = SessionWorldFrame(detections.data);
  options.world_frame_index = args.world_frame;
  options.bundle.num_threads = global.threads;
  CalibrationResult result = [&] {
    ProgressReporter progress("calibrate", detections.data.cameras.size() + 1, mode);
    return CalibrateRig(detections.data, options, &progress);
  }();
  result.rig.name = args.name;
  if (detections.prior) result.rig.trigger = detections.prior->trigger;
  const std::filesystem::path report = WriteOutputs(args, result);
  std::optional<TruthComparison> truth;
  if (known_truth) truth = CompareWithTruth(*known_truth, detections.data, ReadRigFile(args.output));
  if (global.json) {
    nlohmann::json json = CalibrationSummaryJson(result);
    if (truth) {
      json["detector_truth"] = DetectionTruthJson(truth->detector);
      json["rig_errors"] = RigCalibrationErrorJson(truth->rig);
    }
    json["session"] = args.session;
    json["rig_prior"] = detections.prior_source;
    json["output"] = args.output;
    json["report"] = report.string();
    json["num_images"] = detections.num_images;
    json["num_dropped"] = detections.num_dropped;
    json["board"] = board.id;
    json["detection_cache"] = cache.string();
    json["num_cached_framesets"] = detections.num_cached_framesets;
    json["rejected"] = detections.rejected;
    std::cout << json.dump(2) << "\n";
  } else {
    std::cout << CalibrationSummaryText(result);
    std::cout << "session " << args.session << ": " << detections.num_images << " frames ("
              << detections.num_dropped << " dropped; " << detections.num_cached_framesets
              << " framesets from the detection cache), wrote " << args.output << ", report in "
              << report.string() << "\n";
    if (truth) std::cout << DetectionTruthText(truth->detector) << RigCalibrationErrorText(truth->rig);
  }
}

void SetupCalibrate(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<CalibrateArguments>();
  CLI::App* calibrate = app.add_subcommand(
      "calibrate", "Calibrate cameras from board images (intrinsics, extrinsics)");
  CLI::Option* session = calibrate->add_option(
      "session", args->session, "Recorded session folder (frames of every camera per frameset)");
  CLI::Option* images = calibrate->add_option(
      "--images", args->images, "One image source per camera: a directory or DIR/prefix*.ext");
  session->excludes(images);
  images->excludes(session);
  calibrate->add_option("--rig", args->rig_prior,
                        "Rig prior for a session (roles, plate, nominal intrinsics); "
                        "default: the session's rig.json if it has one")
      ->excludes(images);
  calibrate->add_option("--board", args->board_file,
                        "Board file (docs/formats.md); default for a session: SESSION/boards.json");
  calibrate->add_option("--board-id", args->board_id, "Board id in the file (default: first)");
  calibrate->add_option("-o,--output", args->output, "Rig file to write (JSON)")->required();
  calibrate->add_option("--name", args->name, "Rig name");
  calibrate->add_option("--world-frame", args->world_frame,
                        "Session frameset showing the board lying on the glass on the marks "
                        "(centred, yaw 0): it defines the world frame")
      ->check(CLI::NonNegativeNumber)
      ->excludes(images);
  calibrate->add_option("--report", args->report,
                        "Report folder (pictures, report.md, report.html, OpenCV/COLMAP exports); "
                        "default: <output stem>_report beside the output");
  calibrate->add_option("--truth", args->truth,
                        "Truth folder of a simulated session (SESSION/truth): also report the "
                        "detector's error against the true projections and the rig's errors")
      ->excludes(images);
  calibrate->callback([args, &global] {
    if (args->session.empty() && args->images.empty()) {
      throw InvalidArgument("footscan calibrate: give a SESSION folder or --images SRC...");
    }
    if (args->session.empty()) {
      RunCalibrateImages(*args, global);
    } else {
      RunCalibrateSession(*args, global);
    }
  });
}

void SetupEval(CLI::App& app, const GlobalOptions& global) {
  // `footscan eval` is shared with the other modules' evaluations.
  CLI::App* eval = GetOrAddCommandGroup(app, "eval", "Evaluate results against ground truth");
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
