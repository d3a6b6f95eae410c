#include "capture/session_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>

#include <set>

#include "capture/session_index.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/json_io.h"
#include "core/logging.h"

namespace footscan {

namespace {

Status CheckCameras(const std::vector<SessionCamera>& cameras) {
  if (cameras.empty()) return Status(StatusCode::kInvalidArgument, "a session needs a camera");
  std::set<camera_id_t> ids;
  std::set<std::string> names;
  for (const SessionCamera& c : cameras) {
    if (c.name.empty() || c.name.find('/') != std::string::npos) {
      return Status(StatusCode::kInvalidArgument,
                    fmt::format("camera {}: name \"{}\" must be non-empty without '/'", c.id, c.name));
    }
    if (!ids.insert(c.id).second || !names.insert(c.name).second) {
      return Status(StatusCode::kInvalidArgument,
                    fmt::format("camera {} \"{}\": ids and names must be unique", c.id, c.name));
    }
  }
  return Status::Ok();
}

// Allocates the reserve file; on a file system without fallocate it writes zeros instead.
void CreateReserve(const std::filesystem::path& path, uint64_t bytes) {
  if (bytes == 0) return;
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return;
  if (::fallocate(fd, 0, 0, static_cast<off_t>(bytes)) != 0) {
    FOOTSCAN_LOG_WARN("capture", "cannot reserve {} bytes in {}", bytes, path.string());
  }
  ::close(fd);
}

uint64_t SequenceGaps(const std::vector<FrameLocation>& frames) {
  uint64_t gaps = 0;
  for (size_t i = 1; i < frames.size(); ++i) {
    const frame_id_t a = frames[i - 1].meta.frame.sequence;
    const frame_id_t b = frames[i].meta.frame.sequence;
    if (b > a + 1) gaps += b - a - 1;
  }
  return gaps;
}

}  // namespace

Expected<std::unique_ptr<SessionWriter>> SessionWriter::Create(
    const std::filesystem::path& folder, std::vector<SessionCamera> cameras,
    const SessionWriterOptions& options, const nlohmann::json& capture_config,
    const std::string& rig_json) {
  if (Status s = CheckCameras(cameras); !s.ok()) return s;
  if (Status s = options.segment.Check(); !s.ok()) return s;
  std::error_code ec;
  if (std::filesystem::exists(folder, ec) && !std::filesystem::is_empty(folder, ec)) {
    return Status(StatusCode::kAlreadyExists,
                  fmt::format("session folder {} exists and is not empty; choose a new folder",
                              folder.string()));
  }
  std::filesystem::create_directories(folder, ec);
  if (ec) {
    return Status(StatusCode::kIoError,
                  fmt::format("cannot create session folder {}: {}", folder.string(), ec.message()));
  }
  std::unique_ptr<SessionWriter> writer(new SessionWriter());
  writer->folder_ = folder;
  writer->description_.start_ns = RealtimeNs();
  writer->description_.start_monotonic_ns = MonotonicNs();
  writer->description_.cameras = std::move(cameras);
  writer->description_.grouping = options.grouping;
  CreateReserve(folder / kReserveFile, options.reserve_bytes);
  try {
    if (!capture_config.is_null()) WriteJsonFileAtomic(folder / kCaptureConfigFile, capture_config);
    if (!rig_json.empty()) WriteFileAtomic(folder / kRigFile, rig_json);
  } catch (const Error& e) {
    return Status(StatusCode::kIoError, e.what());
  }
  if (Status s = WriteSessionDescription(folder, writer->description_); !s.ok()) return s;
  for (const SessionCamera& camera : writer->description_.cameras) {
    Expected<std::unique_ptr<SegmentWriter>> stream =
        SegmentWriter::Open(folder, camera.id, camera.name, options.segment);
    if (!stream) return stream.status();
    writer->streams_.push_back(std::move(*stream));
  }
  return writer;
}

SessionWriter::~SessionWriter() {
  // Without Finalize() the segments are still closed cleanly; the session then lacks its
  // manifest and is recoverable.
  for (auto& stream : streams_) (void)stream->Close();
}

Expected<SessionManifest> SessionWriter::Finalize(const FinalizeInput& input) {
  if (finalized_) return Status(StatusCode::kFailedPrecondition, "session already finalized");
  finalized_ = true;
  std::vector<std::vector<FrameLocation>> frames;
  std::vector<std::vector<SegmentInfo>> segments;
  FinalizeInput full = input;
  full.camera_errors.resize(streams_.size());
  for (size_t slot = 0; slot < streams_.size(); ++slot) {
    Status closed = streams_[slot]->Close();
    if (!closed.ok() && full.camera_errors[slot].empty()) full.camera_errors[slot] = closed.ToString();
    frames.push_back(streams_[slot]->frames());
    segments.push_back(streams_[slot]->segments());
  }
  return FinalizeSessionFolder(folder_, description_, frames, segments, full);
}

Expected<SessionManifest> FinalizeSessionFolder(
    const std::filesystem::path& folder, const SessionDescription& description,
    const std::vector<std::vector<FrameLocation>>& frames,
    const std::vector<std::vector<SegmentInfo>>& segments, const FinalizeInput& input) {
  std::error_code ec;
  std::filesystem::remove(folder / kReserveFile, ec);
  const size_t n = description.cameras.size();
  std::vector<std::vector<RecordMeta>> metas(n);
  for (size_t slot = 0; slot < n; ++slot) {
    for (const FrameLocation& f : frames[slot]) metas[slot].push_back(f.meta);
  }
  const AssemblyResult assembly = AssembleFramesets(metas, description.grouping);

  SessionManifest manifest;
  manifest.state = input.state;
  manifest.stop_reason = input.stop_reason;
  manifest.start_ns = description.start_ns;
  manifest.end_ns = RealtimeNs();
  manifest.grouping_used = std::string(GroupingModeName(assembly.mode_used));
  manifest.framesets = assembly.framesets.size();
  for (const FramesetEntry& set : assembly.framesets) manifest.complete_framesets += set.Complete();
  manifest.missing_pulses = assembly.missing_pulses;
  manifest.recorder = input.recorder;
  for (size_t slot = 0; slot < n; ++slot) {
    ManifestCamera camera;
    camera.id = description.cameras[slot].id;
    camera.name = description.cameras[slot].name;
    camera.frames = frames[slot].size();
    camera.sequence_gaps = SequenceGaps(frames[slot]);
    camera.queue_drops = slot < input.queue_drops.size() ? input.queue_drops[slot] : 0;
    camera.error = slot < input.camera_errors.size() ? input.camera_errors[slot] : "";
    camera.segments = segments[slot];
    manifest.cameras.push_back(std::move(camera));
  }

  SessionIndex index;
  for (const SessionCamera& c : description.cameras) index.camera_ids.push_back(c.id);
  index.frames = frames;
  index.framesets = assembly.framesets;
  Expected<uint32_t> crc = WriteSessionIndex(folder / kIndexFile, index);
  if (crc) {
    manifest.has_index = true;
    manifest.index_crc32c = *crc;
  } else {
    // Readers rebuild the index from the segments; the recording itself is intact.
    FOOTSCAN_LOG_WARN("capture", "no index written ({}); readers will scan the segments",
                      crc.status().ToString());
  }
  if (Status s = WriteManifest(folder, manifest); !s.ok()) {
    return s.WithContext("cannot finalize session " + folder.string() +
                         " (run `footscan session recover` once there is space)");
  }
  return manifest;
}

}  // namespace footscan
