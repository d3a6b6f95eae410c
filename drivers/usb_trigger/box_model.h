// TriggerBoxModel: the trigger box firmware's behaviour as a pure state machine, used to emulate
// the box (tests run it behind umockdev's usbdevfs emulation) and documented in
// docs/trigger-box.md. It answers command frames exactly as the protocol says and produces
// the pulse reports that fall due at the programmed rate.
//
//        ARM             START
//   idle -----> armed ---------> running
//    ^  <-----------------------'  |
//    '---- STOP, or the last of ----'
//          SET_PULSE_COUNT pulses
//
// Time is passed in explicitly (nanoseconds of the box clock), so the model is deterministic.
#pragma once

#include "drivers/usb_trigger/protocol.h"

#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <vector>

namespace footscan::usb_trigger {

class TriggerBoxModel {
 public:
  // Firmware defaults: 60 Hz, 1 ms pulses, 64 queued reports.
  static constexpr uint32_t kDefaultPeriodNs = 16'666'667;
  static constexpr uint32_t kDefaultWidthNs = 1'000'000;
  static constexpr size_t kReportQueueSize = 64;

  explicit TriggerBoxModel(BoxInfo info);

  // Handles one command transfer received at box time now_ns and returns the reply frame's
  // bytes (ACK, INFO, STATUS or NAK). A transfer that is not a decodable frame is answered
  // with a NAK carrying the sequence number if the header was readable, else 0.
  std::vector<uint8_t> HandleCommand(std::span<const uint8_t> bytes, uint64_t now_ns);

  // Pulse reports due by now_ns, oldest first, at most max_reports (the rest stay queued).
  std::vector<PulseReport> TakePulseReports(uint64_t now_ns, size_t max_reports);

  // Box time of the next pulse when running.
  std::optional<uint64_t> NextPulseTimeNs() const;

  BoxStatus StatusAt(uint64_t now_ns);
  const BoxInfo& info() const { return info_; }

 private:
  Frame Handle(const Frame& command, uint64_t now_ns);
  Frame HandleSetValue(const Frame& command, uint32_t& target, uint32_t min, uint32_t max);
  void Advance(uint64_t now_ns);  // generates the pulses due by now_ns

  BoxInfo info_;
  BoxState state_ = BoxState::kIdle;
  uint32_t period_ns_ = kDefaultPeriodNs;
  uint32_t width_ns_ = kDefaultWidthNs;
  uint32_t pulse_count_ = 0;  // 0 = until STOP
  uint64_t start_time_ns_ = 0;
  uint64_t pulses_emitted_ = 0;
  uint32_t reports_dropped_ = 0;
  std::deque<PulseReport> reports_;
};

}  // namespace footscan::usb_trigger
