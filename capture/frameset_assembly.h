// Frameset assembly: groups the frames of all cameras into synchronized sets, one frame per
// camera, by trigger pulse id when every frame carries one, else by timestamp within a
// tolerance. The recorder (at the end of a recording), recovery and the reader's fallback
// all use this one function, so a recovered session groups exactly as a finalized one. A frame
// whose status is not complete (missing packets, timeout...) is never part of a frameset: its
// slot stays missing, so a frameset with a corrupt view is not counted complete.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "capture/frame_record.h"
#include "core/types.h"

namespace footscan {

struct FramesetGrouping {
  enum class Mode { kAuto, kPulseId, kTimestamp };
  Mode mode = Mode::kAuto;     // kAuto: pulse ids if every frame has one, else timestamps
  double tolerance_s = 0.002;  // timestamp mode: max spread of one frameset (> 0)
};

std::string_view GroupingModeName(FramesetGrouping::Mode mode);  // "auto", "pulse_id", ...

inline constexpr int64_t kMissingFrame = -1;

struct FramesetEntry {
  frameset_id_t id = 0;
  pulse_id_t pulse_id = kInvalidId<pulse_id_t>;
  int64_t time_ns = 0;          // earliest host timestamp (CLOCK_MONOTONIC) of its frames
  std::vector<int64_t> frames;  // per camera slot: index into that camera's frames, or -1

  size_t NumPresent() const;
  bool Complete() const { return NumPresent() == frames.size(); }
};

struct AssemblyResult {
  FramesetGrouping::Mode mode_used = FramesetGrouping::Mode::kPulseId;
  std::vector<FramesetEntry> framesets;  // ordered by pulse id or time; ids 0, 1, ...
  uint64_t duplicate_frames = 0;         // a second frame of one camera for the same pulse
  uint64_t missing_pulses = 0;           // pulse ids in the range with no frame at all
  uint64_t unassigned_frames = 0;        // pulse mode: frames without a pulse id
  uint64_t incomplete_frames = 0;        // recorded with status != complete (lost packets...):
                                         // kept in the segments, flagged, in no frameset
};

// `frames[slot]` are the frames of camera slot `slot` in recording order.
AssemblyResult AssembleFramesets(const std::vector<std::vector<RecordMeta>>& frames,
                                 const FramesetGrouping& grouping);

// The time used to group by timestamp: the device timestamp when it is on a clock shared by
// the rig (PTP, host monotonic, simulated), else the host arrival time.
int64_t GroupingTimeNs(const FrameMetadata& frame);

}  // namespace footscan
