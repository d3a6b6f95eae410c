// The JSON files of a session folder (docs/formats.md):
//   session.json   written atomically when recording starts: cameras, grouping, start time.
//   manifest.json  written atomically last, when a recording is finalized or recovered; its
//                  presence marks the session as complete. Everything else is in segments/
//                  and index.fsidx.
// Readers reject unknown versions and name the file and field of a bad value.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "capture/frameset_assembly.h"
#include "capture/segment_writer.h"
#include "core/status.h"
#include "core/types.h"

namespace footscan {

inline constexpr int kSessionFormatVersion = 1;
inline constexpr const char* kSessionFile = "session.json";
inline constexpr const char* kManifestFile = "manifest.json";
inline constexpr const char* kIndexFile = "index.fsidx";
inline constexpr const char* kCaptureConfigFile = "capture.json";
inline constexpr const char* kRigFile = "rig.json";

// A camera of the session; its slot is its position in SessionDescription::cameras.
struct SessionCamera {
  camera_id_t id = 0;
  std::string name;  // unique in the session, used for file names on export
  std::string uri;   // where it came from ("sim://0", "aravis://Fake_1")
  std::string role;  // free text from the capture configuration ("top", "under_glass")
};

struct SessionDescription {
  int64_t start_ns = 0;            // CLOCK_REALTIME when recording started
  int64_t start_monotonic_ns = 0;  // CLOCK_MONOTONIC at the same instant (frame host times)
  std::vector<SessionCamera> cameras;
  FramesetGrouping grouping;
};

struct ManifestCamera {
  camera_id_t id = 0;
  std::string name;
  uint64_t frames = 0;          // frames in the index
  uint64_t sequence_gaps = 0;   // frames the camera numbered but that never arrived
  uint64_t queue_drops = 0;     // frames dropped by the recorder (queue or buffers full)
  std::string error;            // why the stream stopped early, empty if it did not
  std::vector<SegmentInfo> segments;
};

struct SessionManifest {
  std::string state;        // "complete" (finalized by the recorder) or "recovered"
  std::string stop_reason;  // "duration", "frame_count", "signal", "disk_full", "recover", ...
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  std::vector<ManifestCamera> cameras;
  std::string grouping_used;  // "pulse_id" or "timestamp"
  uint64_t framesets = 0;
  uint64_t complete_framesets = 0;
  uint64_t missing_pulses = 0;
  bool has_index = false;      // false when index.fsidx could not be written (disk full)
  uint32_t index_crc32c = 0;
  nlohmann::json recorder;     // the recorder's summary, free-form (null if none)
};

Status WriteSessionDescription(const std::filesystem::path& session,
                               const SessionDescription& description);
Expected<SessionDescription> ReadSessionDescription(const std::filesystem::path& session);

Status WriteManifest(const std::filesystem::path& session, const SessionManifest& manifest);
Expected<SessionManifest> ReadManifest(const std::filesystem::path& session);

nlohmann::json ManifestToJson(const SessionManifest& manifest);

}  // namespace footscan
