// SessionWriter: creates a session folder and writes it until it is finalized
// (docs/formats.md). Create() writes session.json (and the capture configuration and
// rig beside it) and opens one SegmentWriter per camera; the caller writes frames through
// stream(slot) from one thread per camera; Finalize() closes the streams, assembles the
// framesets, writes index.fsidx and, last, manifest.json atomically.
//
// A small reserve file (.reserve) is allocated at Create() and deleted at Finalize(), so the
// index and manifest still fit when the recording stopped because the disk was full. A session
// whose writer died before Finalize() has no manifest; RecoverSession() rebuilds it.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "capture/session_layout.h"
#include "capture/segment_writer.h"
#include "core/status.h"

namespace footscan {

struct SessionWriterOptions {
  SegmentWriterOptions segment;  // per-camera segment files
  FramesetGrouping grouping;     // how Finalize() groups frames
  uint64_t reserve_bytes = 1ull << 20;  // kept free for index + manifest, bytes (>= 0)
};

// What the recorder adds to the manifest at the end.
struct FinalizeInput {
  std::string state = "complete";    // "complete" or "recovered"
  std::string stop_reason;           // "duration", "frame_count", "signal", "disk_full", ...
  std::vector<uint64_t> queue_drops;   // per slot (empty = zeros)
  std::vector<std::string> camera_errors;  // per slot (empty = none)
  nlohmann::json recorder;           // recorder summary (free-form)
};

class SessionWriter {
 public:
  // `folder` must not exist or be empty (kAlreadyExists otherwise). Camera names and ids must
  // be unique. `capture_config` (if not null) is written as capture.json; `rig_json` (if not
  // empty) is copied verbatim to rig.json.
  static Expected<std::unique_ptr<SessionWriter>> Create(
      const std::filesystem::path& folder, std::vector<SessionCamera> cameras,
      const SessionWriterOptions& options, const nlohmann::json& capture_config = nullptr,
      const std::string& rig_json = "");
  ~SessionWriter();

  const std::filesystem::path& folder() const { return folder_; }
  const SessionDescription& description() const { return description_; }
  size_t num_cameras() const { return streams_.size(); }
  SegmentWriter& stream(size_t slot) { return *streams_.at(slot); }
  const SegmentWriter& stream(size_t slot) const { return *streams_.at(slot); }

  // Closes every stream and writes index and manifest. Call once, after the writer threads
  // have stopped. Fails only if the manifest cannot be written (the session then needs
  // `footscan session recover`).
  Expected<SessionManifest> Finalize(const FinalizeInput& input);

 private:
  SessionWriter() = default;

  std::filesystem::path folder_;
  SessionDescription description_;
  std::vector<std::unique_ptr<SegmentWriter>> streams_;
  bool finalized_ = false;
};

// Writes index.fsidx and manifest.json for a session whose frames are known (the writer's,
// or recovery's scan). Deletes .reserve first. Shared by SessionWriter and RecoverSession.
Expected<SessionManifest> FinalizeSessionFolder(
    const std::filesystem::path& folder, const SessionDescription& description,
    const std::vector<std::vector<FrameLocation>>& frames,
    const std::vector<std::vector<SegmentInfo>>& segments, const FinalizeInput& input);

inline constexpr const char* kReserveFile = ".reserve";

}  // namespace footscan
