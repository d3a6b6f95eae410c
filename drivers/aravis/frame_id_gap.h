// How many frames a GigE Vision stream lost between two delivered buffers, from their frame
// (block) ids, with the two things a plain difference gets wrong (docs/reliability.md, F5):
//   - GigE Vision 1 block ids are 16 bit and skip 0: after 65535 comes 1, not a step back;
//   - under packet loss a buffer's id can be bogus (a buffer whose leader was lost, a stale
//     id), and a jump of thousands made the driver count thousands of dropped frames and pop
//     as many pending software-trigger pulses, shifting the pulse ids of every later frame.
// So only the gaps a stream could really have: at most `max_gap` frames (for a software-
// triggered camera, the triggers still awaiting their frame, less this one). A larger or
// backward jump is not a loss: it counts nothing (the caller logs it and resynchronises).
#pragma once

#include <cstdint>
#include <optional>

namespace footscan::aravis_internal {

inline constexpr uint64_t kGv1MaxBlockId = 65535;  // 16-bit block ids, 0 never used

// Frames lost between `last` and `current`, or nullopt for an implausible jump.
inline std::optional<uint64_t> FrameIdGap(uint64_t last, uint64_t current, uint64_t max_gap) {
  uint64_t gap = 0;
  if (current > last) {
    gap = current - last - 1;
  } else if (last <= kGv1MaxBlockId && current >= 1) {
    gap = (kGv1MaxBlockId - last) + (current - 1);  // wrapped past 65535 (0 is skipped)
  } else {
    return std::nullopt;  // backwards, or the same id again
  }
  if (gap > max_gap) return std::nullopt;
  return gap;
}

}  // namespace footscan::aravis_internal
