#include "drivers/sim/sim_trigger.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <utility>

#include "drivers/internal/periodic_trigger.h"
#include "drivers/sim/sim_trigger_bus.h"

namespace footscan {

int64_t SimClockNowNs() {
  static const int64_t epoch_ns = HostMonotonicNs();
  return HostMonotonicNs() - epoch_ns;
}

SimTriggerBus& SimTriggerBus::Instance() {
  static SimTriggerBus bus;
  return bus;
}

uint64_t SimTriggerBus::Subscribe(const std::string& wire, Subscriber subscriber) {
  std::lock_guard lock(mutex_);
  uint64_t token = next_token_++;
  subscribers_.emplace(token, Entry{wire, std::move(subscriber)});
  return token;
}

void SimTriggerBus::Unsubscribe(uint64_t token) {
  std::lock_guard lock(mutex_);
  subscribers_.erase(token);
}

size_t SimTriggerBus::Publish(const std::string& wire, const TriggerPulse& pulse) {
  std::lock_guard lock(mutex_);
  size_t reached = 0;
  for (auto& [token, entry] : subscribers_) {
    if (entry.wire != wire) continue;
    entry.subscriber(pulse);
    ++reached;
  }
  return reached;
}

namespace {

class SimTriggerSource final : public PeriodicTrigger {
 public:
  explicit SimTriggerSource(const std::string& wire) : PeriodicTrigger(MakeInfo(wire)), wire_(wire) {}
  ~SimTriggerSource() override { Shutdown(); }

  static TriggerSourceInfo MakeInfo(const std::string& wire) {
    TriggerSourceInfo info;
    info.uri = "sim-trigger:" + wire;
    info.backend = "sim-trigger";
    info.vendor = "footscan";
    info.model = "sim trigger";
    info.serial = "SIMTRIG-" + wire;
    info.outputs = {wire};
    info.max_rate_hz = 10000.0;
    return info;
  }

 private:
  Expected<TriggerPulse> Emit(pulse_id_t pulse_id) override {
    TriggerPulse pulse;
    pulse.pulse_id = pulse_id;
    pulse.clock = TimestampClock::kSimulated;
    pulse.device_time_ns = SimClockNowNs();
    pulse.host_time_ns = HostMonotonicNs();
    SimTriggerBus::Instance().Publish(wire_, pulse);
    return pulse;
  }

  std::string wire_;
};

class SimTriggerBackend final : public TriggerBackend {
 public:
  explicit SimTriggerBackend(std::vector<std::string> wires) : wires_(std::move(wires)) {}
  std::string_view scheme() const override { return "sim-trigger"; }

  Expected<std::vector<TriggerSourceInfo>> Enumerate() override {
    std::vector<TriggerSourceInfo> infos;
    for (const std::string& wire : wires_) infos.push_back(SimTriggerSource::MakeInfo(wire));
    return infos;
  }

  Expected<std::unique_ptr<TriggerSource>> Open(std::string_view id) override {
    if (std::find(wires_.begin(), wires_.end(), id) == wires_.end()) {
      return Status(StatusCode::kNotFound,
                    fmt::format("no sim trigger on wire '{}' (wires: {})", id,
                                fmt::join(wires_, ", ")));
    }
    return std::unique_ptr<TriggerSource>(
        std::make_unique<SimTriggerSource>(std::string(id)));
  }

 private:
  std::vector<std::string> wires_;
};

}  // namespace

std::unique_ptr<TriggerBackend> CreateSimTriggerBackend(std::vector<std::string> wires) {
  return std::make_unique<SimTriggerBackend>(std::move(wires));
}

std::unique_ptr<TriggerSource> CreateSimTriggerSource(const std::string& wire) {
  return std::make_unique<SimTriggerSource>(wire);
}

}  // namespace footscan
