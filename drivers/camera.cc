#include "drivers/camera.h"

#include <fmt/format.h>

#include <algorithm>
#include <utility>

#include "core/logging.h"
#include "drivers/camera_backend.h"

namespace footscan {

std::string_view TriggerModeName(TriggerMode mode) {
  switch (mode) {
    case TriggerMode::kFreeRun: return "free-run";
    case TriggerMode::kSoftware: return "software";
    case TriggerMode::kHardware: return "hardware";
  }
  return "unknown";
}

std::string_view CameraStateName(CameraState state) {
  switch (state) {
    case CameraState::kAcquired: return "acquired";
    case CameraState::kConfigured: return "configured";
    case CameraState::kRunning: return "running";
    case CameraState::kDisconnected: return "disconnected";
    case CameraState::kReleased: return "released";
  }
  return "unknown";
}

std::string_view ConfigurationStatusName(ConfigurationStatus status) {
  switch (status) {
    case ConfigurationStatus::kValid: return "valid";
    case ConfigurationStatus::kAdjusted: return "adjusted";
    case ConfigurationStatus::kInvalid: return "invalid";
  }
  return "unknown";
}

std::string ValidationResult::ToString() const {
  std::string text(ConfigurationStatusName(status));
  const std::vector<std::string>& details =
      status == ConfigurationStatus::kInvalid ? problems : adjustments;
  if (!details.empty()) text += ": " + fmt::format("{}", fmt::join(details, "; "));
  return text;
}

// Forwards the device's callbacks to the camera (kept out of Camera's public surface).
class Camera::Sink : public FrameSink {
 public:
  explicit Sink(Camera* camera) : camera_(camera) {}
  void OnFrame(Frame frame) override { camera_->Deliver(std::move(frame)); }
  void OnFrameDropped(bool buffer_underrun) override {
    std::lock_guard lock(camera_->mutex_);
    ++camera_->stats_.frames_dropped;
    if (buffer_underrun) ++camera_->stats_.buffer_underruns;
  }
  void OnPacketStatistics(uint64_t missing, uint64_t resent) override {
    std::lock_guard lock(camera_->mutex_);
    camera_->stats_.missing_packets += missing;
    camera_->stats_.resent_packets += resent;
  }
  void OnDisconnected(Status reason) override { camera_->Disconnect(std::move(reason)); }

 private:
  Camera* camera_;
};

Camera::Camera(std::unique_ptr<CameraDevice> device)
    : device_(std::move(device)), sink_(std::make_unique<Sink>(this)) {}

Camera::~Camera() {
  CameraState state = state_.load();
  if (state == CameraState::kRunning) (void)Stop();
  if (state_.load() != CameraState::kReleased) (void)Release();
}

const CameraInfo& Camera::info() const { return device_->info(); }

Status Camera::CheckState(std::string_view call,
                          std::initializer_list<CameraState> allowed) const {
  CameraState state = state_.load();
  if (std::find(allowed.begin(), allowed.end(), state) != allowed.end()) return Status::Ok();
  std::vector<std::string_view> names;
  for (CameraState s : allowed) names.push_back(CameraStateName(s));
  std::string message = fmt::format("{}: {}() is not allowed in state '{}' (allowed: {})",
                                    uri(), call, CameraStateName(state), fmt::join(names, ", "));
  if (state == CameraState::kDisconnected) {
    message += "; the camera was lost (" + disconnect_reason().message() +
               "): Release() it and open it again";
  }
  return Status(StatusCode::kFailedPrecondition, std::move(message));
}

ValidationResult Camera::Validate(CameraConfiguration& config) const {
  ValidationResult result = device_->Validate(config);
  // Generic fields, the same for every backend.
  int buffers = std::clamp(config.buffer_count, 2, 256);
  if (buffers != config.buffer_count) {
    result.adjustments.push_back(
        fmt::format("buffer_count: {} -> {} (range 2..256)", config.buffer_count, buffers));
    config.buffer_count = buffers;
  }
  if (!(config.frame_timeout_s > 0.0)) {
    result.problems.push_back(
        fmt::format("frame_timeout_s = {}: must be > 0", config.frame_timeout_s));
  }
  if (!result.problems.empty()) {
    result.status = ConfigurationStatus::kInvalid;
  } else if (!result.adjustments.empty()) {
    result.status = ConfigurationStatus::kAdjusted;
  } else {
    result.status = ConfigurationStatus::kValid;
  }
  return result;
}

Status Camera::Configure(const CameraConfiguration& config) {
  if (Status s = CheckState("Configure", {CameraState::kAcquired, CameraState::kConfigured});
      !s.ok()) {
    return s;
  }
  CameraConfiguration checked = config;
  ValidationResult validation = Validate(checked);
  if (validation.status != ConfigurationStatus::kValid) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("{}: configuration is {}; call Validate() and configure with the "
                              "result",
                              uri(), validation.ToString()));
  }
  if (Status s = device_->Configure(checked); !s.ok()) return s.WithContext(uri());
  size_t payload = device_->PayloadBytes();
  std::shared_ptr<BufferPool> pool =
      BufferPool::Create(static_cast<size_t>(checked.buffer_count), payload);
  if (!pool) {
    return Status(StatusCode::kResourceExhausted,
                  fmt::format("{}: cannot allocate {} buffers of {} bytes", uri(),
                              checked.buffer_count, payload));
  }
  pool_ = std::move(pool);
  config_ = checked;
  state_ = CameraState::kConfigured;
  FOOTSCAN_LOG_DEBUG("drivers", "{}: configured {} {}x{}+{}+{}, {} buffers of {} bytes", uri(),
                     PixelFormatName(config_.pixel_format), config_.roi.width,
                     config_.roi.height, config_.roi.x, config_.roi.y, config_.buffer_count,
                     payload);
  return Status::Ok();
}

Status Camera::SetFrameCallback(FrameCallback callback) {
  if (Status s = CheckState("SetFrameCallback",
                            {CameraState::kAcquired, CameraState::kConfigured});
      !s.ok()) {
    return s;
  }
  callback_ = std::move(callback);
  return Status::Ok();
}

Status Camera::Start() {
  if (Status s = CheckState("Start", {CameraState::kConfigured}); !s.ok()) return s;
  {
    std::lock_guard lock(mutex_);
    stats_ = CameraStatistics{};
    queue_.clear();
    next_sequence_ = 0;
  }
  state_ = CameraState::kRunning;
  if (Status s = device_->Start(pool_, *sink_); !s.ok()) {
    CameraState expected = CameraState::kRunning;
    state_.compare_exchange_strong(expected, CameraState::kConfigured);
    (void)device_->Stop();
    return s.WithContext(uri());
  }
  return Status::Ok();
}

Status Camera::Stop() {
  CameraState state = state_.load();
  if (state == CameraState::kConfigured) return Status::Ok();
  if (Status s = CheckState("Stop", {CameraState::kRunning, CameraState::kDisconnected});
      !s.ok()) {
    return s;
  }
  Status stopped = device_->Stop();
  CameraState expected = CameraState::kRunning;
  state_.compare_exchange_strong(expected, CameraState::kConfigured);
  std::deque<Frame> discarded;
  {
    std::lock_guard lock(mutex_);
    discarded.swap(queue_);
  }
  frame_ready_.notify_all();
  discarded.clear();  // returns the buffers outside the lock
  return stopped.ok() ? stopped : stopped.WithContext(uri());
}

Status Camera::Release() {
  if (Status s = CheckState("Release", {CameraState::kAcquired, CameraState::kConfigured,
                                        CameraState::kDisconnected});
      !s.ok()) {
    return s;
  }
  (void)device_->Stop();  // a device lost while running still has its thread to join
  {
    std::lock_guard lock(mutex_);
    queue_.clear();
  }
  device_->Close();
  state_ = CameraState::kReleased;
  frame_ready_.notify_all();
  return Status::Ok();
}

void Camera::Deliver(Frame frame) {
  FrameCallback callback;
  {
    std::lock_guard lock(mutex_);
    FrameMetadata& metadata = frame.mutable_metadata();
    metadata.sequence = next_sequence_++;
    metadata.camera_id = config_.camera_id;
    metadata.camera_uri = info().uri;
    ++stats_.frames_delivered;
    if (metadata.status != FrameStatus::kComplete) ++stats_.frames_incomplete;
    if (!callback_) {
      queue_.push_back(std::move(frame));
    } else {
      callback = callback_;
    }
  }
  if (callback) {
    callback(std::move(frame));
  } else {
    frame_ready_.notify_one();
  }
}

void Camera::Disconnect(Status reason) {
  {
    std::lock_guard lock(mutex_);
    if (disconnect_reason_.ok()) disconnect_reason_ = reason;
  }
  CameraState state = state_.load();
  while (state != CameraState::kReleased && state != CameraState::kDisconnected &&
         !state_.compare_exchange_weak(state, CameraState::kDisconnected)) {
  }
  FOOTSCAN_LOG_WARN("drivers", "{}: disconnected: {}", uri(), reason.message());
  frame_ready_.notify_all();
}

Expected<Frame> Camera::WaitFrame(std::chrono::microseconds timeout) {
  std::unique_lock lock(mutex_);
  frame_ready_.wait_for(lock, timeout, [&] {
    return !queue_.empty() || state_.load() != CameraState::kRunning;
  });
  if (!queue_.empty()) {
    Frame frame = std::move(queue_.front());
    queue_.pop_front();
    return frame;
  }
  CameraState state = state_.load();
  if (state == CameraState::kDisconnected) {
    return Status(StatusCode::kUnavailable,
                  fmt::format("{}: camera lost: {}", uri(), disconnect_reason_.message()));
  }
  if (state != CameraState::kRunning) {
    return Status(StatusCode::kFailedPrecondition,
                  fmt::format("{}: WaitFrame() while '{}': Start() the camera first", uri(),
                              CameraStateName(state)));
  }
  return Status(StatusCode::kTimeout,
                fmt::format("{}: no frame within {} ms", uri(), timeout.count() / 1000.0));
}

Status Camera::Trigger(pulse_id_t pulse_id) {
  if (Status s = CheckState("Trigger", {CameraState::kRunning}); !s.ok()) return s;
  if (config_.trigger_mode != TriggerMode::kSoftware) {
    return Status(StatusCode::kFailedPrecondition,
                  fmt::format("{}: Trigger() needs trigger_mode software (configured: {})",
                              uri(), TriggerModeName(config_.trigger_mode)));
  }
  Status sent = device_->Trigger(pulse_id);
  if (sent.ok()) {
    std::lock_guard lock(mutex_);
    ++stats_.triggers_sent;
  }
  return sent;
}

CameraStatistics Camera::Statistics() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

Expected<PtpStatus> Camera::GetPtpStatus() {
  if (Status s = CheckState("GetPtpStatus", {CameraState::kAcquired, CameraState::kConfigured,
                                             CameraState::kRunning});
      !s.ok()) {
    return s;
  }
  return device_->GetPtpStatus();
}

Status Camera::disconnect_reason() const {
  std::lock_guard lock(mutex_);
  return disconnect_reason_;
}

}  // namespace footscan
