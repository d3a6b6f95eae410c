// `footscan capture CONFIG`: records a session as the capture configuration says
// (capture/recorder.h), with a live status line on a terminal, stopping on duration, frame
// count, Ctrl-C (SIGINT) or SIGTERM, and always leaving a valid session.
#include <unistd.h>

#include <csignal>
#include <fmt/format.h>

#include <atomic>
#include <iostream>

#include "capture/recorder.h"
#include "core/error.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

std::atomic<bool> g_stop{false};

extern "C" void OnStopSignal(int) { g_stop.store(true); }

// Sim cameras named in the configuration ("sim:<name>") are served by the sim backend with
// the configured ROI as sensor size (1280 x 1024 by default), so a capture runs without
// hardware (CI, demos).
DefaultBackendOptions BackendsFor(const CaptureConfig& config) {
  DefaultBackendOptions options;
  for (const CaptureCamera& camera : config.cameras) {
    if (camera.uri.rfind("sim:", 0) != 0) continue;
    SimCameraSpec spec;
    spec.name = camera.uri.substr(4);
    if (camera.config.roi.width > 0) spec.sensor_width = camera.config.roi.x + camera.config.roi.width;
    if (camera.config.roi.height > 0) spec.sensor_height = camera.config.roi.y + camera.config.roi.height;
    options.sim_cameras.push_back(spec);
  }
  return options;
}

struct CaptureArgs {
  std::string config_file;
  std::string output;
  double duration_s = -1.0;
  int64_t frames = -1;
};

void RunCapture(const CaptureArgs& args, const GlobalOptions& global) {
  Expected<CaptureConfig> config = ReadCaptureConfig(args.config_file);
  if (!config) {
    if (config.status().code() == StatusCode::kNotFound) throw NotFound(config.status().message());
    throw InvalidArgument(config.status().message());
  }
  if (!args.output.empty()) config->output = args.output;
  if (args.duration_s >= 0) config->duration_s = args.duration_s;
  if (args.frames >= 0) {
    config->frame_count = static_cast<uint64_t>(args.frames);
    config->trigger.pulse_count = config->frame_count;
  }
  CameraManager manager = CameraManager::CreateDefault(BackendsFor(*config));
  Recorder recorder(manager, *config);
  g_stop.store(false);
  recorder.SetStopFlag(&g_stop);
  const bool live = !global.quiet && !global.json && ::isatty(STDERR_FILENO);
  if (live) {
    recorder.SetStatusCallback([](const RecorderStatus& s) { std::cerr << "\r" << s.Line() << std::flush; },
                               1.0);
  }
  auto previous_int = std::signal(SIGINT, OnStopSignal);
  auto previous_term = std::signal(SIGTERM, OnStopSignal);
  Expected<RecorderSummary> summary = recorder.Run();
  std::signal(SIGINT, previous_int);
  std::signal(SIGTERM, previous_term);
  if (live) std::cerr << "\n";
  if (!summary) {
    throw FailedPrecondition(summary.status().ToString() +
                             " (check the camera URIs with `footscan devices` and the capture "
                             "configuration)");
  }
  if (global.json) {
    std::cout << summary->ToJson().dump(2) << "\n";
  } else {
    std::cout << summary->BriefReport();
  }
  if (summary->stop_reason == "disk_full") {
    throw IoError("the disk filled up; the session " + summary->folder +
                  " holds everything recorded until then");
  }
}

void SetupCapture(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<CaptureArgs>();
  CLI::App* capture = app.add_subcommand(
      "capture", "Record a session from the cameras of a capture configuration");
  capture->add_option("CONFIG", args->config_file, "Capture configuration (JSON)")->required();
  capture->add_option("-o,--output", args->output, "Session folder (overrides the configuration)");
  capture->add_option("--duration", args->duration_s, "Stop after this many seconds");
  capture->add_option("--frames", args->frames, "Stop after this many frames per camera");
  capture->callback([args, &global] { RunCapture(*args, global); });
}

const bool kRegistered = RegisterCommand("capture", &SetupCapture);

}  // namespace
}  // namespace footscan
