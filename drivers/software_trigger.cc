#include "drivers/software_trigger.h"

#include <chrono>
#include <condition_variable>
#include <deque>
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
// timeouts and retries, seconds) is left to finish in the background; its later pulses queue
// up behind it (kMaxQueuedPulses), then it misses them, and the other cameras keep their rate
// (docs/reliability.md, F4).
constexpr std::chrono::milliseconds kAcceptTimeout{20};

// Pulses a camera's sender may hold before the camera misses one: enough for the sender
// thread to be scheduled late on a loaded machine (a few frame periods), few enough that a
// camera stuck in GVCP timeouts does not get a backlog of stale triggers.
constexpr size_t kMaxQueuedPulses = 8;

// One camera's sender: a thread that sends the pulses handed to it, in order.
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

  // Queues `pulse_id` for the thread and returns its number (1, 2, ...), or 0 (the pulse is
  // missed) if the camera is gone or kMaxQueuedPulses are still waiting.
  uint64_t Post(pulse_id_t pulse_id) {
    if (camera_->state() == CameraState::kDisconnected) return 0;
    uint64_t number;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (queue_.size() + (sending_ ? 1 : 0) >= kMaxQueuedPulses) return 0;
      queue_.push_back(pulse_id);
      number = ++posted_;
    }
    wake_.notify_all();
    return number;
  }

  // Waits until post `number` was sent or `deadline`; the status of the last send, or
  // nullopt if it is still waiting.
  std::optional<Status> WaitSent(uint64_t number, std::chrono::steady_clock::time_point deadline) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!done_.wait_until(lock, deadline, [&] { return sent_ >= number; })) return std::nullopt;
    return last_status_;
  }

  const Camera& camera() const { return *camera_; }

 private:
  void Run() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      const pulse_id_t pulse_id = queue_.front();
      queue_.pop_front();
      sending_ = true;
      lock.unlock();
      // A camera found gone meanwhile gets none of the pulses still queued (each would wait
      // for the GVCP timeouts again).
      Status status = camera_->state() == CameraState::kDisconnected
                          ? Status(StatusCode::kUnavailable, "camera disconnected")
                          : camera_->Trigger(pulse_id);
      lock.lock();
      sending_ = false;
      last_status_ = std::move(status);
      ++sent_;
      done_.notify_all();
    }
  }

  std::shared_ptr<Camera> camera_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  std::deque<pulse_id_t> queue_;
  bool sending_ = false;
  uint64_t posted_ = 0;  // pulses queued so far
  uint64_t sent_ = 0;    // of them, sent (in order)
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
    std::vector<uint64_t> posted(senders_.size());
    for (size_t i = 0; i < senders_.size(); ++i) posted[i] = senders_[i]->Post(pulse_id);
    const auto deadline = std::chrono::steady_clock::now() + kAcceptTimeout;
    // Failed: the camera is gone or refused the trigger. A send still in progress (or one that
    // made the camera miss this pulse) is not a failure of the pulse as a whole.
    size_t failed = 0;
    Status last_error(StatusCode::kUnavailable, "camera disconnected");
    for (size_t i = 0; i < senders_.size(); ++i) {
      const Camera& camera = senders_[i]->camera();
      std::optional<Status> sent;
      if (posted[i] != 0) sent = senders_[i]->WaitSent(posted[i], deadline);
      if (sent && sent->ok()) continue;
      if (sent || camera.state() == CameraState::kDisconnected) {
        ++failed;
        if (sent) last_error = *sent;
      }
      FOOTSCAN_LOG_DEBUG("drivers", "software trigger {} to {}: {}", pulse_id, camera.info().uri,
                         posted[i] == 0 ? "missed (camera gone, or stuck with earlier pulses)"
                         : sent         ? sent->ToString()
                                        : "not sent yet");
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
