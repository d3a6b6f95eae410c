#include "drivers/software_trigger.h"

#include <utility>

#include "core/logging.h"
#include "drivers/internal/periodic_trigger.h"

namespace footscan {
namespace {

// Sends Camera::Trigger(pulse_id) to every attached camera, in order.
class SoftwareTriggerSource final : public PeriodicTrigger {
 public:
  explicit SoftwareTriggerSource(std::vector<std::shared_ptr<Camera>> cameras)
      : PeriodicTrigger(MakeInfo()), cameras_(std::move(cameras)) {}
  ~SoftwareTriggerSource() override { Shutdown(); }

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
    size_t failed = 0;
    Status last_error;
    for (const std::shared_ptr<Camera>& camera : cameras_) {
      if (Status s = camera->Trigger(pulse_id); !s.ok()) {
        ++failed;
        last_error = s;
        FOOTSCAN_LOG_DEBUG("drivers", "software trigger {}: {}", pulse_id, s.ToString());
      }
    }
    if (!cameras_.empty() && failed == cameras_.size()) {
      return Status(StatusCode::kUnavailable,
                    "software trigger: no camera accepted the trigger (last: " +
                        last_error.ToString() + ")");
    }
    return pulse;
  }

  std::vector<std::shared_ptr<Camera>> cameras_;
};

}  // namespace

std::unique_ptr<TriggerSource> CreateSoftwareTriggerSource(
    std::vector<std::shared_ptr<Camera>> cameras) {
  return std::make_unique<SoftwareTriggerSource>(std::move(cameras));
}

}  // namespace footscan
