// `footscan sim record`: a scene file rendered into a normal recorded session, through the
// same path a real recording takes. Every rig camera becomes a sim camera (drivers/sim) in
// hardware-trigger mode on a private sim wire; the capture Recorder (capture/recorder.h)
// opens them through a CameraManager, writes their frames into the session and finalizes it,
// exactly as for `footscan capture`. The trigger is a render-paced source ("sim-render:<wire>"):
// it renders frameset k with all threads (sim/sim_record_scene.h), then fires pulse k, whose
// frames the sim cameras copy out of the render; at most two rendered framesets are held, so
// the rendering speed, not a clock, sets the pace and nothing is dropped. Pulses are stamped
// with the scene time t_k (TimestampClock::kSimulated), so frame timestamps are the motion's.
//
// Beside the session, SESSION/truth/ holds the ground truth (sim/ground_truth.h, all
// framesets; for calibration scenes the true board poses), the foreground masks of every
// camera and frameset, and scene.json (the scene, every field written out). A calibration
// session also gets SESSION/boards.json (the boards it shows, calib/board.h), which
// `footscan calibrate SESSION` reads by default.
#pragma once

#include <nlohmann/json.hpp>

#include <atomic>
#include <filesystem>
#include <string>

#include "capture/recorder.h"
#include "core/progress.h"
#include "sim/sim_scene_file.h"

namespace footscan {

struct SimRecordOptions {
  bool write_masks = true;          // truth/masks/NNNNNN/<camera>.png per frameset
  size_t queue_frames = 4;          // recorder write queue per camera, frames, [2, 4096]
  const std::atomic<bool>* stop_flag = nullptr;  // set (e.g. from SIGINT) to stop early
  // A progress bar "sim record" advanced once per rendered frameset (kNever: none).
  ProgressReporter::Mode progress = ProgressReporter::Mode::kNever;
};

struct SimRecordSummary {
  std::string scene;                 // scene name
  std::string kind;                  // "foot" / "calibration"
  std::filesystem::path session;
  int framesets_rendered = 0;
  double render_seconds = 0.0;       // sum over framesets (wall clock of RenderFrameset)
  RecorderSummary recorder;          // what the recorder wrote

  std::string BriefReport() const;
  nlohmann::json ToJson() const;
};

// Records `scene` into the new session folder `session` (must not exist or be empty) and its
// ground truth into session/truth. Throws InvalidArgument for a bad scene, IoError if the
// session cannot be written or the recorder fails, and rethrows a rendering error.
SimRecordSummary RecordSimSession(const SimScene& scene, const std::filesystem::path& session,
                                  const SimRecordOptions& options = {});

}  // namespace footscan
