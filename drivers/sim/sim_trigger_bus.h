// The in-process "wires" between sim trigger sources and sim cameras: a process-wide map from
// wire name to subscribers. Publish() calls every subscriber of the wire under one mutex, and
// Unsubscribe() takes the same mutex, so no callback runs after Unsubscribe() returns.
// Subscribers must be quick (they queue a request and return).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>

#include "drivers/trigger_source.h"

namespace footscan {

class SimTriggerBus {
 public:
  using Subscriber = std::function<void(const TriggerPulse& pulse)>;

  static SimTriggerBus& Instance();

  uint64_t Subscribe(const std::string& wire, Subscriber subscriber);
  void Unsubscribe(uint64_t token);
  // Returns the number of subscribers reached.
  size_t Publish(const std::string& wire, const TriggerPulse& pulse);

 private:
  struct Entry {
    std::string wire;
    Subscriber subscriber;
  };
  std::mutex mutex_;
  uint64_t next_token_ = 1;
  std::map<uint64_t, Entry> subscribers_;
};

}  // namespace footscan
