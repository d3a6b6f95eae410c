#include "capture/frameset_assembly.h"

#include <algorithm>
#include <map>

namespace footscan {

std::string_view GroupingModeName(FramesetGrouping::Mode mode) {
  switch (mode) {
    case FramesetGrouping::Mode::kAuto: return "auto";
    case FramesetGrouping::Mode::kPulseId: return "pulse_id";
    case FramesetGrouping::Mode::kTimestamp: return "timestamp";
  }
  return "unknown";
}

size_t FramesetEntry::NumPresent() const {
  return static_cast<size_t>(std::count_if(frames.begin(), frames.end(),
                                           [](int64_t f) { return f != kMissingFrame; }));
}

int64_t GroupingTimeNs(const FrameMetadata& frame) {
  switch (frame.timestamp_clock) {
    case TimestampClock::kPtp:
    case TimestampClock::kHostMonotonic:
    case TimestampClock::kSimulated: return frame.device_timestamp_ns;
    default: return frame.host_timestamp_ns;
  }
}

namespace {

void ByPulse(const std::vector<std::vector<RecordMeta>>& frames, AssemblyResult& result) {
  const size_t n = frames.size();
  std::map<pulse_id_t, FramesetEntry> by_pulse;
  for (size_t slot = 0; slot < n; ++slot) {
    for (size_t i = 0; i < frames[slot].size(); ++i) {
      const FrameMetadata& meta = frames[slot][i].frame;
      if (meta.pulse_id == kInvalidId<pulse_id_t>) {
        ++result.unassigned_frames;
        continue;
      }
      auto [it, inserted] = by_pulse.try_emplace(meta.pulse_id);
      FramesetEntry& set = it->second;
      if (inserted) {
        set.pulse_id = meta.pulse_id;
        set.time_ns = meta.host_timestamp_ns;
        set.frames.assign(n, kMissingFrame);
      }
      if (meta.status != FrameStatus::kComplete) {
        ++result.incomplete_frames;  // the pulse has a frameset, without this view
        continue;
      }
      if (set.frames[slot] != kMissingFrame) {
        ++result.duplicate_frames;
        continue;
      }
      set.frames[slot] = static_cast<int64_t>(i);
      set.time_ns = std::min(set.time_ns, meta.host_timestamp_ns);
    }
  }
  for (auto& [pulse, set] : by_pulse) result.framesets.push_back(std::move(set));
  if (!by_pulse.empty()) {
    const uint64_t span = by_pulse.rbegin()->first - by_pulse.begin()->first + 1;
    result.missing_pulses = span - by_pulse.size();
  }
}

void ByTimestamp(const std::vector<std::vector<RecordMeta>>& frames, double tolerance_s,
                 AssemblyResult& result) {
  struct Item {
    int64_t time_ns;
    size_t slot;
    size_t index;
  };
  std::vector<Item> items;
  for (size_t slot = 0; slot < frames.size(); ++slot) {
    for (size_t i = 0; i < frames[slot].size(); ++i) {
      if (frames[slot][i].frame.status != FrameStatus::kComplete) {
        ++result.incomplete_frames;
        continue;
      }
      items.push_back({GroupingTimeNs(frames[slot][i].frame), slot, i});
    }
  }
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.time_ns < b.time_ns; });
  const auto tolerance_ns = static_cast<int64_t>(tolerance_s * 1e9);
  int64_t cluster_start = 0;
  for (const Item& item : items) {
    // A frameset spans at most the tolerance from its first frame and holds one frame per
    // camera; a second frame of a camera inside the window starts the next frameset.
    const bool fits = !result.framesets.empty() && item.time_ns - cluster_start <= tolerance_ns &&
                      result.framesets.back().frames[item.slot] == kMissingFrame;
    if (!fits) {
      FramesetEntry set;
      set.frames.assign(frames.size(), kMissingFrame);
      set.time_ns = frames[item.slot][item.index].frame.host_timestamp_ns;
      result.framesets.push_back(std::move(set));
      cluster_start = item.time_ns;
    }
    FramesetEntry& set = result.framesets.back();
    set.frames[item.slot] = static_cast<int64_t>(item.index);
    set.time_ns = std::min(set.time_ns, frames[item.slot][item.index].frame.host_timestamp_ns);
    if (set.pulse_id == kInvalidId<pulse_id_t>) {
      set.pulse_id = frames[item.slot][item.index].frame.pulse_id;
    }
  }
}

}  // namespace

AssemblyResult AssembleFramesets(const std::vector<std::vector<RecordMeta>>& frames,
                                 const FramesetGrouping& grouping) {
  AssemblyResult result;
  FramesetGrouping::Mode mode = grouping.mode;
  if (mode == FramesetGrouping::Mode::kAuto) {
    bool all_pulses = true;
    for (const auto& camera : frames) {
      for (const RecordMeta& meta : camera) all_pulses &= meta.frame.pulse_id != kInvalidId<pulse_id_t>;
    }
    mode = all_pulses ? FramesetGrouping::Mode::kPulseId : FramesetGrouping::Mode::kTimestamp;
  }
  result.mode_used = mode;
  if (mode == FramesetGrouping::Mode::kPulseId) {
    ByPulse(frames, result);
  } else {
    ByTimestamp(frames, grouping.tolerance_s, result);
  }
  for (size_t i = 0; i < result.framesets.size(); ++i) result.framesets[i].id = i;
  return result;
}

}  // namespace footscan
