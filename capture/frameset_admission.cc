#include "capture/frameset_admission.h"

#include <algorithm>

#include "core/error.h"

namespace footscan {

FramesetAdmission::FramesetAdmission(const std::vector<size_t>& buffers, uint64_t window)
    : buffers_(buffers), in_use_(buffers.size(), 0), alive_(buffers.size(), 1), window_(window) {
  if (window == 0) throw InvalidArgument("FramesetAdmission: window must be >= 1 pulse");
  for (size_t n : buffers_) {
    const size_t headroom = std::max<size_t>(1, n / 4);
    high_water_.push_back(n > headroom ? n - headroom : 0);
  }
}

FramesetAdmission::Verdict FramesetAdmission::OnFrame(size_t camera, pulse_id_t pulse) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto found = decisions_.find(pulse);
  const bool admitted = found != decisions_.end() ? found->second : Decide(pulse);
  if (!admitted) return Verdict::kDropFrameset;
  if (in_use_[camera] >= buffers_[camera]) return Verdict::kDropFrame;
  ++in_use_[camera];
  return Verdict::kTake;
}

// First sight of `pulse`: admitted while every live camera is at or below its high-water mark.
bool FramesetAdmission::Decide(pulse_id_t pulse) {
  while (!decisions_.empty() && decisions_.begin()->first + window_ < pulse) {
    decisions_.erase(decisions_.begin());
  }
  bool admitted = true;
  for (size_t c = 0; c < buffers_.size(); ++c) {
    if (alive_[c] && in_use_[c] > high_water_[c]) admitted = false;
  }
  if (!admitted) ++refused_;
  decisions_.emplace(pulse, admitted);
  return admitted;
}

bool FramesetAdmission::TakeUncoordinated(size_t camera) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (in_use_[camera] >= buffers_[camera]) return false;
  ++in_use_[camera];
  return true;
}

void FramesetAdmission::OnBufferFreed(size_t camera) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (in_use_[camera] > 0) --in_use_[camera];
}

void FramesetAdmission::OnCameraLost(size_t camera) {
  std::lock_guard<std::mutex> lock(mutex_);
  alive_[camera] = 0;
}

uint64_t FramesetAdmission::framesets_refused() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return refused_;
}

size_t FramesetAdmission::in_use(size_t camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return in_use_[camera];
}

size_t FramesetAdmission::high_water(size_t camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return high_water_[camera];
}

}  // namespace footscan
