// FramesetAdmission: when the disk falls behind, the recorder drops whole framesets, not one
// frame here and there.
//
// A reconstruction needs every view of a trigger pulse; with per-frame dropping a disk 10 %
// too slow for 12 cameras leaves almost no complete frameset (measured: 27 complete of 1,201
// at 60 fps on a disk that took 70 % of the offered rate), although it had room for 70 % of
// them. So the decision is taken once per pulse, by the first camera whose frame of that pulse
// arrives: the pulse is admitted only if every live camera has a free record buffer, and one
// buffer of each camera is then reserved for it, so the other cameras' frames of that pulse
// find their buffer whenever they arrive. A pulse that is refused is dropped by every camera.
// A reservation whose frame never comes (lost by the camera) is released once the pulse is
// `window` pulses old. Frames without a pulse id (free-running cameras) are not coordinated.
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
  // `buffers[i]`: record buffers of camera i (all free at the start); `window`: pulses after
  // which an unclaimed reservation is released (>= 1).
  FramesetAdmission(const std::vector<size_t>& buffers, uint64_t window);

  enum class Verdict {
    kTake,          // take a free buffer: one is there for this frame
    kDropFrameset,  // the pulse was refused: drop the frame (the whole frameset goes)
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
  // Buffers of `camera` neither in use nor reserved (for tests).
  int64_t available(size_t camera) const;

 private:
  struct Decision {
    bool admitted = false;
    std::vector<uint8_t> claimed;  // per camera: its frame of the pulse arrived
  };
  Decision& Decide(pulse_id_t pulse);
  void Expire(pulse_id_t newest);

  mutable std::mutex mutex_;
  std::vector<int64_t> available_;  // free buffers minus reservations not yet claimed
  std::vector<uint8_t> alive_;
  std::map<pulse_id_t, Decision> decisions_;
  uint64_t window_;
  uint64_t refused_ = 0;
};

}  // namespace footscan
