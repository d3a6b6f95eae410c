// TriggerSource: something that fires trigger pulses at cameras and reports each pulse with
// its id and the time it fired. Implemented by the USB trigger box (drivers/usb_trigger/),
// the software trigger (drivers/software_trigger.h: sends GenICam TriggerSoftware to cameras
// in TriggerMode::kSoftware) and the sim trigger (drivers/sim/sim_trigger.h: drives sim
// cameras in TriggerMode::kHardware).
//
// Pulses are counted from 0 at each Start() (or at the first Fire()) by the source; the
// recorder matches frames to pulses by pulse id where the camera backend knows it, else by
// timestamp.
//
//   [kIdle] --Configure()--> [kIdle] --Start()--> [kRunning] --Stop()--> [kIdle]
//   Fire() fires one pulse in kIdle (where supported); a lost device -> [kDisconnected].
// Calls in the wrong state return kFailedPrecondition. Nothing throws.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "core/types.h"
#include "drivers/frame.h"

namespace footscan {

// One pulse, as the source reports it.
struct TriggerPulse {
  pulse_id_t pulse_id = 0;        // counted by the source from 0
  int64_t device_time_ns = 0;     // when the pulse fired, in `clock`
  TimestampClock clock = TimestampClock::kHostMonotonic;
  int64_t host_time_ns = 0;       // CLOCK_MONOTONIC when the host learned of the pulse
};

struct TriggerSourceInfo {
  std::string uri;                    // "sim-trigger:rig", "usb-trigger:<serial>", "software:"
  std::string backend;                // "sim-trigger", "usb-trigger", "software"
  std::string vendor;
  std::string model;
  std::string serial;
  std::vector<std::string> outputs;   // output lines / wires ("out0", "rig")
  double max_rate_hz = 0.0;           // fastest periodic rate, Hz
};

struct TriggerConfiguration {
  double rate_hz = 30.0;          // periodic rate for Start(), Hz, > 0
  double pulse_width_s = 0.001;   // electrical pulse width, s, > 0 (ignored by software/sim)
  uint64_t pulse_count = 0;       // pulses per Start(); 0 = until Stop()
  Status Check() const;           // "TriggerConfiguration::rate_hz = 0: must be > 0"
};

enum class TriggerState : uint8_t { kIdle, kRunning, kDisconnected };

class TriggerSource {
 public:
  virtual ~TriggerSource() = default;

  virtual const TriggerSourceInfo& info() const = 0;
  virtual TriggerState state() const = 0;
  // kIdle only. kOutOfRange when the rate is beyond the source.
  virtual Status Configure(const TriggerConfiguration& config) = 0;
  // kIdle -> kRunning: pulses at the configured rate (pulse ids restart at 0).
  virtual Status Start() = 0;
  // kRunning -> kIdle (idempotent in kIdle).
  virtual Status Stop() = 0;
  // One pulse now, in kIdle; kUnimplemented where the source cannot.
  virtual Expected<TriggerPulse> Fire() = 0;
  // Next reported pulse (in order), waiting up to `timeout`; kTimeout when none came.
  // Reports are queued (a bounded queue; the oldest are dropped and counted when full).
  virtual Expected<TriggerPulse> WaitPulse(std::chrono::microseconds timeout) = 0;
  // Pulses fired since the last Start().
  virtual uint64_t pulses_fired() const = 0;
};

// Enumerates and opens the trigger sources of one URI scheme.
class TriggerBackend {
 public:
  virtual ~TriggerBackend() = default;
  virtual std::string_view scheme() const = 0;
  virtual Expected<std::vector<TriggerSourceInfo>> Enumerate() = 0;
  // Opens `id` (the URI after "<scheme>:"); kNotFound if there is none.
  virtual Expected<std::unique_ptr<TriggerSource>> Open(std::string_view id) = 0;
};

}  // namespace footscan
