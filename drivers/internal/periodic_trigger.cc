#include "drivers/internal/periodic_trigger.h"

#include <fmt/format.h>

#include <chrono>
#include <utility>

#include "core/logging.h"

namespace footscan {

int64_t HostMonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Status TriggerConfiguration::Check() const {
  if (!(rate_hz > 0.0)) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("TriggerConfiguration::rate_hz = {}: must be > 0", rate_hz));
  }
  if (!(pulse_width_s > 0.0)) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("TriggerConfiguration::pulse_width_s = {}: must be > 0",
                              pulse_width_s));
  }
  if (pulse_width_s >= 1.0 / rate_hz) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("TriggerConfiguration::pulse_width_s = {}: must be < the period "
                              "1 / rate_hz = {} s",
                              pulse_width_s, 1.0 / rate_hz));
  }
  return Status::Ok();
}

PeriodicTrigger::PeriodicTrigger(TriggerSourceInfo info) : info_(std::move(info)) {}

PeriodicTrigger::~PeriodicTrigger() { Shutdown(); }

void PeriodicTrigger::Shutdown() {
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

Status PeriodicTrigger::Configure(const TriggerConfiguration& config) {
  if (state_.load() != TriggerState::kIdle) {
    return Status(StatusCode::kFailedPrecondition,
                  info_.uri + ": Configure() is only allowed while idle; Stop() first");
  }
  if (Status s = config.Check(); !s.ok()) return s;
  if (info_.max_rate_hz > 0.0 && config.rate_hz > info_.max_rate_hz) {
    return Status(StatusCode::kOutOfRange,
                  fmt::format("{}: rate_hz = {} exceeds the source's maximum {} Hz", info_.uri,
                              config.rate_hz, info_.max_rate_hz));
  }
  config_ = config;
  return Status::Ok();
}

Status PeriodicTrigger::Start() {
  if (state_.load() != TriggerState::kIdle) {
    return Status(StatusCode::kFailedPrecondition, info_.uri + ": Start() while running");
  }
  if (thread_.joinable()) thread_.join();  // a run that ended after pulse_count pulses
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = false;
    reports_.clear();
  }
  next_pulse_id_ = 0;
  fired_ = 0;
  state_ = TriggerState::kRunning;
  thread_ = std::thread([this] { Run(); });
  return Status::Ok();
}

Status PeriodicTrigger::Stop() {
  if (state_.load() == TriggerState::kDisconnected) return Status::Ok();
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  state_ = TriggerState::kIdle;
  return Status::Ok();
}

Expected<TriggerPulse> PeriodicTrigger::Fire() {
  if (state_.load() != TriggerState::kIdle) {
    return Status(StatusCode::kFailedPrecondition,
                  info_.uri + ": Fire() is only allowed while idle (periodic firing is on)");
  }
  return EmitAndReport(next_pulse_id_++);
}

Expected<TriggerPulse> PeriodicTrigger::EmitAndReport(pulse_id_t pulse_id) {
  Expected<TriggerPulse> pulse = [&] {
    std::lock_guard lock(emit_mutex_);
    return Emit(pulse_id);
  }();
  if (!pulse) return pulse;
  ++fired_;
  {
    std::lock_guard lock(mutex_);
    if (reports_.size() >= kMaxQueuedReports) {
      reports_.pop_front();
      ++dropped_reports_;
    }
    reports_.push_back(*pulse);
  }
  wake_.notify_all();
  return pulse;
}

void PeriodicTrigger::Run() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const std::chrono::duration<double> period(1.0 / config_.rate_hz);
  for (uint64_t n = 0; config_.pulse_count == 0 || n < config_.pulse_count; ++n) {
    auto due = start + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(n));
    {
      std::unique_lock lock(mutex_);
      if (wake_.wait_until(lock, due, [&] { return stop_requested_; })) return;
    }
    Expected<TriggerPulse> pulse = EmitAndReport(next_pulse_id_++);
    if (!pulse) {
      FOOTSCAN_LOG_WARN("drivers", "{}: pulse {} failed: {}", info_.uri, n,
                        pulse.status().ToString());
    }
  }
  TriggerState running = TriggerState::kRunning;
  state_.compare_exchange_strong(running, TriggerState::kIdle);
}

Expected<TriggerPulse> PeriodicTrigger::WaitPulse(std::chrono::microseconds timeout) {
  std::unique_lock lock(mutex_);
  if (!wake_.wait_for(lock, timeout, [&] { return !reports_.empty(); })) {
    return Status(StatusCode::kTimeout,
                  fmt::format("{}: no pulse within {} ms", info_.uri, timeout.count() / 1000.0));
  }
  TriggerPulse pulse = reports_.front();
  reports_.pop_front();
  return pulse;
}

}  // namespace footscan
