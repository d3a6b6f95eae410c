#include "drivers/software_trigger.h"

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include "core/logging.h"
#include "drivers/internal/periodic_trigger.h"

namespace footscan {
namespace {

// How long Emit() waits for the cameras to accept a pulse before it returns. A camera that
// has not answered by then (a GigE camera that died: every command waits for Aravis' GVCP
// timeouts and retries, seconds) is left to finish in the background and misses the pulses
// fired meanwhile, so the other cameras keep their rate (docs/reliability.md, F4).
constexpr std::chrono::milliseconds kAcceptTimeout{20};

// One camera's sender: a thread that sends the pulses handed to it, one at a time.
class CameraSender {
 public:
  explicit CameraSender(std::shared_ptr<Camera> camera)
      : camera_(std::move(camera)), thread_([this] { Run(); }) {}
  ~CameraSender() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }

  // Hands `pulse_id` to the thread; false (the pulse is missed) if the camera is gone or
  // still busy with an earlier pulse.
  bool Post(pulse_id_t pulse_id) {
    if (camera_->state() == CameraState::kDisconnected) return false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (busy_) return false;
      busy_ = true;
      next_ = pulse_id;
    }
    wake_.notify_all();
    return true;
  }

  // Waits until the posted pulse was sent or `deadline`; the send's status, or nullopt if
  // it is still in progress.
  std::optional<Status> WaitSent(std::chrono::steady_clock::time_point deadline) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!done_.wait_until(lock, deadline, [&] { return !busy_; })) return std::nullopt;
    return last_status_;
  }

  const Camera& camera() const { return *camera_; }

 private:
  void Run() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return stop_ || next_.has_value(); });
      if (stop_) return;
      const pulse_id_t pulse_id = *next_;
      next_.reset();
      lock.unlock();
      Status status = camera_->Trigger(pulse_id);
      lock.lock();
      last_status_ = std::move(status);
      busy_ = false;
      done_.notify_all();
    }
  }

  std::shared_ptr<Camera> camera_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  std::optional<pulse_id_t> next_;
  bool busy_ = false;
  bool stop_ = false;
  Status last_status_;
  std::thread thread_;  // last: starts once the members above exist
};

// Sends Camera::Trigger(pulse_id) to every attached camera, all at once (one sender thread
// per camera), so that one camera that hangs does not hold up the others.
class SoftwareTriggerSource final : public PeriodicTrigger {
 public:
  explicit SoftwareTriggerSource(std::vector<std::shared_ptr<Camera>> cameras)
      : PeriodicTrigger(MakeInfo()) {
    for (std::shared_ptr<Camera>& camera : cameras) {
      senders_.push_back(std::make_unique<CameraSender>(std::move(camera)));
    }
  }
  ~SoftwareTriggerSource() override {
    Shutdown();
    senders_.clear();  // joins each sender once its send returned
  }

 private:
  static TriggerSourceInfo MakeInfo() {
    TriggerSourceInfo info;
    info.uri = "software:";
    info.backend = "software";
    info.vendor = "footscan";
    info.model = "software trigger";
    info.outputs = {"TriggerSoftware"};
    info.max_rate_hz = 1000.0;
    return info;
  }

  Expected<TriggerPulse> Emit(pulse_id_t pulse_id) override {
    TriggerPulse pulse;
    pulse.pulse_id = pulse_id;
    pulse.clock = TimestampClock::kHostMonotonic;
    pulse.device_time_ns = HostMonotonicNs();
    pulse.host_time_ns = pulse.device_time_ns;
    std::vector<bool> posted(senders_.size());
    for (size_t i = 0; i < senders_.size(); ++i) posted[i] = senders_[i]->Post(pulse_id);
    const auto deadline = std::chrono::steady_clock::now() + kAcceptTimeout;
    // Failed: the camera is gone or refused the trigger. A send still in progress (or one that
    // made the camera miss this pulse) is not a failure of the pulse as a whole.
    size_t failed = 0;
    Status last_error(StatusCode::kUnavailable, "camera disconnected");
    for (size_t i = 0; i < senders_.size(); ++i) {
      const Camera& camera = senders_[i]->camera();
      std::optional<Status> sent;
      if (posted[i]) sent = senders_[i]->WaitSent(deadline);
      if (sent && sent->ok()) continue;
      if (sent || camera.state() == CameraState::kDisconnected) {
        ++failed;
        if (sent) last_error = *sent;
      }
      FOOTSCAN_LOG_DEBUG("drivers", "software trigger {} to {}: {}", pulse_id, camera.info().uri,
                         !posted[i] ? "missed (camera gone or busy with an earlier pulse)"
                         : sent     ? sent->ToString()
                                    : "not accepted yet");
    }
    if (!senders_.empty() && failed == senders_.size()) {
      return Status(StatusCode::kUnavailable,
                    "software trigger: no camera accepted the trigger (last: " +
                        last_error.ToString() + ")");
    }
    return pulse;
  }

  std::vector<std::unique_ptr<CameraSender>> senders_;
};

}  // namespace

std::unique_ptr<TriggerSource> CreateSoftwareTriggerSource(
    std::vector<std::shared_ptr<Camera>> cameras) {
  return std::make_unique<SoftwareTriggerSource>(std::move(cameras));
}

}  // namespace footscan
