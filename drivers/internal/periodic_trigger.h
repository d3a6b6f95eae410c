// PeriodicTrigger: the common part of the in-process trigger sources (software, sim): the
// TriggerSource state machine, a thread that fires at the configured rate on an absolute
// schedule (no drift: pulse n at start + n / rate_hz), and the bounded queue of pulse reports
// behind WaitPulse(). A subclass only says how one pulse is emitted.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "drivers/trigger_source.h"

namespace footscan {

class PeriodicTrigger : public TriggerSource {
 public:
  explicit PeriodicTrigger(TriggerSourceInfo info);
  ~PeriodicTrigger() override;

  const TriggerSourceInfo& info() const override { return info_; }
  TriggerState state() const override { return state_.load(); }
  Status Configure(const TriggerConfiguration& config) override;
  Status Start() override;
  Status Stop() override;
  Expected<TriggerPulse> Fire() override;
  Expected<TriggerPulse> WaitPulse(std::chrono::microseconds timeout) override;
  uint64_t pulses_fired() const override { return fired_.load(); }

  static constexpr size_t kMaxQueuedReports = 4096;

 protected:
  // Emits pulse `pulse_id` now and returns its report. Called from the firing thread or from
  // Fire(), never concurrently.
  virtual Expected<TriggerPulse> Emit(pulse_id_t pulse_id) = 0;
  // Stops the firing thread; subclasses call it first in their destructor, so Emit() never
  // runs on a half-destroyed object.
  void Shutdown();

 private:
  void Run();
  Expected<TriggerPulse> EmitAndReport(pulse_id_t pulse_id);

  TriggerSourceInfo info_;
  TriggerConfiguration config_;
  std::atomic<TriggerState> state_{TriggerState::kIdle};
  std::atomic<uint64_t> fired_{0};
  pulse_id_t next_pulse_id_ = 0;
  std::mutex emit_mutex_;  // serialises Emit()

  std::thread thread_;
  std::mutex mutex_;  // guards stop_requested_, reports_, dropped_reports_
  std::condition_variable wake_;
  bool stop_requested_ = false;
  std::deque<TriggerPulse> reports_;
  uint64_t dropped_reports_ = 0;
};

// Host CLOCK_MONOTONIC in ns.
int64_t HostMonotonicNs();

}  // namespace footscan
