// The capture configuration: which cameras (URIs, roles, settings), the trigger, the frame
// rate, when to stop and where to write. A versioned JSON file (docs/formats.md,
// "Capture configuration"), validated with errors that name the file and the field:
//   capture.json: /cameras/1/exposure_s: expected a number > 0, got -1
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "capture/frameset_assembly.h"
#include "capture/segment_writer.h"
#include "core/status.h"
#include "drivers/camera.h"
#include "drivers/trigger_source.h"

namespace footscan {

inline constexpr int kCaptureConfigVersion = 1;

struct CaptureCamera {
  std::string name;  // unique, file-name safe ("cam0", "under_heel_left")
  std::string uri;   // "sim:cam0", "aravis:Fake_1", "v4l2:/dev/video0"
  std::string role;  // free text ("top", "under_glass")
  CameraConfiguration config;  // camera_id, pixel format, ROI, exposure, gain, buffers
};

struct CaptureConfig {
  std::filesystem::path output;    // session folder (must not exist or be empty)
  std::filesystem::path rig_file;  // optional rig JSON copied into the session
  std::vector<CaptureCamera> cameras;
  std::string trigger_uri;         // "" free-run, "software:", "sim-trigger:rig", "usb-trigger:.."
  TriggerConfiguration trigger;    // rate_hz = frame_rate_hz; pulse_count = frame_count
  double frame_rate_hz = 30.0;     // Hz, > 0
  double duration_s = 0.0;         // stop after this many seconds, 0 = no limit
  uint64_t frame_count = 0;        // stop after this many frames per camera, 0 = no limit
  FramesetGrouping grouping;
  SegmentWriterOptions writer;
  size_t queue_frames = 16;        // per-camera write queue (frames held in RAM), 2..4096
  uint64_t reserve_bytes = 1ull << 20;  // kept free for index and manifest

  // The configuration as JSON (what capture.json in the session holds).
  nlohmann::json ToJson() const;
};

// Parses and validates; kInvalidArgument naming file and field, kNotFound if unreadable.
// Relative output and rig paths are taken relative to the file's folder.
Expected<CaptureConfig> ReadCaptureConfig(const std::filesystem::path& file);
Expected<CaptureConfig> ParseCaptureConfig(const nlohmann::json& doc, const std::string& file,
                                           const std::filesystem::path& base_dir);

}  // namespace footscan
