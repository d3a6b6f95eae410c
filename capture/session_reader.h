// SessionReader: random access to the framesets of a finalized session, for every later stage
// (calibration and reconstruction read their input through it). Opening reads manifest.json,
// session.json and index.fsidx; if the index is missing or damaged it scans the segments
// instead (and says so). Every frame read is checked against its header CRC, its payload CRC
// and the index; a bad frame is reported with its file and byte offset.
//
//   Expected<SessionReader> session = SessionReader::Open("sessions/foot01");
//   for (size_t i = 0; i < session->num_framesets(); ++i) {
//     Expected<Frameset> set = session->ReadFrameset(i);
//     if (!set) return set.status();
//     for (const std::optional<SessionFrame>& frame : set->frames) { ... frame->image ... }
//   }
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "capture/segment_reader.h"
#include "capture/session_layout.h"
#include "capture/session_index.h"
#include "core/image.h"
#include "core/status.h"

namespace footscan {

struct SessionFrame {
  RecordMeta meta;
  Image image;  // decoded pixels (stride = row bytes)
};

struct Frameset {
  frameset_id_t id = 0;
  pulse_id_t pulse_id = kInvalidId<pulse_id_t>;
  double time_s = 0.0;  // since the first frameset of the session
  std::vector<std::optional<SessionFrame>> frames;  // per camera slot; nullopt = dropped
};

class SessionReader {
 public:
  // kFailedPrecondition for a session without manifest (interrupted recording: recover it).
  static Expected<SessionReader> Open(const std::filesystem::path& folder);
  SessionReader(SessionReader&&) noexcept;
  SessionReader& operator=(SessionReader&&) noexcept;
  ~SessionReader();

  const std::filesystem::path& folder() const { return folder_; }
  const SessionDescription& description() const { return description_; }
  const SessionManifest& manifest() const { return manifest_; }
  const std::vector<SessionCamera>& cameras() const { return description_.cameras; }
  size_t num_cameras() const { return description_.cameras.size(); }
  size_t num_framesets() const { return index_.framesets.size(); }
  const FramesetEntry& frameset_entry(size_t i) const { return index_.framesets.at(i); }
  const std::vector<FrameLocation>& frames(size_t slot) const { return index_.frames.at(slot); }
  // True when the index was rebuilt by scanning because index.fsidx was missing or bad.
  bool index_rebuilt() const { return index_rebuilt_; }

  // Seconds from the first frameset to frameset i.
  double FramesetTime(size_t i) const;
  // The frameset nearest to `time_s` seconds after the first; kNotFound for an empty session.
  Expected<size_t> FindFrameset(double time_s) const;

  Expected<Frameset> ReadFrameset(size_t i) const;
  // Frame `index` of camera `slot`, with checksums verified.
  Expected<SessionFrame> ReadFrame(size_t slot, size_t index) const;
  // The raw payload of a frame (stride kept), checksums verified.
  Expected<std::vector<uint8_t>> ReadPayload(size_t slot, size_t index) const;

 private:
  SessionReader() = default;
  Expected<const SegmentFile*> Segment(size_t slot, uint32_t number) const;

  std::filesystem::path folder_;
  SessionDescription description_;
  SessionManifest manifest_;
  SessionIndex index_;
  bool index_rebuilt_ = false;
  // segments_[slot][number]; null where the manifest lists no such segment.
  std::vector<std::vector<std::unique_ptr<SegmentFile>>> segments_;
};

}  // namespace footscan
