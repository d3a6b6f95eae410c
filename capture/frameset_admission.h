// FramesetAdmission: when the disk falls behind, the recorder drops whole framesets, not one
// frame here and there.
//
// A reconstruction needs every view of a trigger pulse; with per-frame dropping a disk 30 %
// too slow for 12 cameras left almost no complete frameset (measured: 27 complete of 1,201
// at 60 fps), although it had room for 70 % of them. So the decision is taken once per pulse,
// by the first camera whose frame of that pulse arrives: the pulse is admitted only while every
// live camera's write queue (record buffers in use) is below its high-water mark, and every
// camera follows that decision for its own frame of the pulse. The headroom above the mark
// (a quarter of the buffers, at least one) is left for the frames of admitted pulses that
// other cameras deliver later, so admitted framesets are kept whole; a camera that is merely
// late with its frames (acquisition lag, not the disk) holds no buffer and blocks nothing.
// A follower that still finds no buffer drops its frame alone (counted as a frame drop).
// Frames without a pulse id (free-running cameras) take a buffer while one is free.
//
// Thread-safe: one mutex, taken once per frame and once per buffer the writer frees.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <vector>

#include "core/types.h"

namespace footscan {

class FramesetAdmission {
 public:
  // `buffers[i]`: record buffers of camera i (all free at the start); `window`: decisions are
  // remembered for this many pulses after the newest (>= 1).
  FramesetAdmission(const std::vector<size_t>& buffers, uint64_t window);

  enum class Verdict {
    kTake,          // take a free buffer: one is there for this frame
    kDropFrameset,  // the pulse was refused: drop the frame (the whole frameset goes)
    kDropFrame,     // the pulse was admitted but this camera has no free buffer left
  };
  // Camera `camera` received a frame of `pulse`.
  Verdict OnFrame(size_t camera, pulse_id_t pulse);
  // Camera `camera` received a frame without a pulse id: true if it may take a buffer.
  bool TakeUncoordinated(size_t camera);
  // The writer returned one of camera `camera`'s buffers to its free list.
  void OnBufferFreed(size_t camera);
  // A camera that was lost no longer takes part in the decisions.
  void OnCameraLost(size_t camera);

  uint64_t framesets_refused() const;
  size_t in_use(size_t camera) const;      // buffers taken and not yet written
  size_t high_water(size_t camera) const;  // admission needs in_use <= this for every camera

 private:
  bool Decide(pulse_id_t pulse);

  mutable std::mutex mutex_;
  std::vector<size_t> buffers_;
  std::vector<size_t> high_water_;
  std::vector<size_t> in_use_;
  std::vector<uint8_t> alive_;
  std::map<pulse_id_t, bool> decisions_;  // pulse -> admitted
  uint64_t window_;
  uint64_t refused_ = 0;
};

}  // namespace footscan
