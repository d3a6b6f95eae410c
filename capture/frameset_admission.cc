#include "capture/frameset_admission.h"

#include "core/error.h"

namespace footscan {

FramesetAdmission::FramesetAdmission(const std::vector<size_t>& buffers, uint64_t window)
    : available_(buffers.begin(), buffers.end()), alive_(buffers.size(), 1), window_(window) {
  if (window == 0) throw InvalidArgument("FramesetAdmission: window must be >= 1 pulse");
}

FramesetAdmission::Verdict FramesetAdmission::OnFrame(size_t camera, pulse_id_t pulse) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto found = decisions_.find(pulse);
  Decision& decision = found != decisions_.end() ? found->second : Decide(pulse);
  if (!decision.admitted) return Verdict::kDropFrameset;
  if (decision.claimed[camera]) {
    // A second frame with the same pulse id (a duplicate delivery): it has no reservation.
    if (available_[camera] <= 0) return Verdict::kDropFrameset;
    --available_[camera];
    return Verdict::kTake;
  }
  decision.claimed[camera] = 1;  // its reserved buffer becomes the frame's buffer
  return Verdict::kTake;
}

// First sight of `pulse`: admitted when every live camera has a buffer to spare, which is then
// reserved. Older decisions beyond the window are dropped first, so their leftover
// reservations count again.
FramesetAdmission::Decision& FramesetAdmission::Decide(pulse_id_t pulse) {
  Expire(pulse);
  Decision decision;
  decision.claimed.assign(available_.size(), 0);
  decision.admitted = true;
  for (size_t c = 0; c < available_.size(); ++c) {
    if (alive_[c] && available_[c] <= 0) decision.admitted = false;
  }
  if (decision.admitted) {
    for (size_t c = 0; c < available_.size(); ++c) {
      if (alive_[c]) --available_[c];
    }
  } else {
    ++refused_;
  }
  return decisions_.emplace(pulse, std::move(decision)).first->second;
}

void FramesetAdmission::Expire(pulse_id_t newest) {
  while (!decisions_.empty() && decisions_.begin()->first + window_ < newest) {
    const Decision& old = decisions_.begin()->second;
    if (old.admitted) {
      for (size_t c = 0; c < available_.size(); ++c) {
        if (!old.claimed[c] && alive_[c]) ++available_[c];  // the frame never came
      }
    }
    decisions_.erase(decisions_.begin());
  }
}

bool FramesetAdmission::TakeUncoordinated(size_t camera) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (available_[camera] <= 0) return false;
  --available_[camera];
  return true;
}

void FramesetAdmission::OnBufferFreed(size_t camera) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++available_[camera];
}

void FramesetAdmission::OnCameraLost(size_t camera) {
  std::lock_guard<std::mutex> lock(mutex_);
  alive_[camera] = 0;
}

uint64_t FramesetAdmission::framesets_refused() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return refused_;
}

int64_t FramesetAdmission::available(size_t camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return available_[camera];
}

}  // namespace footscan
