#include "drivers/usb_trigger/box_model.h"

#include <utility>

namespace footscan::usb_trigger {

TriggerBoxModel::TriggerBoxModel(BoxInfo info) : info_(std::move(info)) {}

std::vector<uint8_t> TriggerBoxModel::HandleCommand(std::span<const uint8_t> bytes,
                                                    uint64_t now_ns) {
  Frame reply;
  Expected<Frame> command = DecodeFrame(bytes);
  if (command) {
    reply = Handle(*command, now_ns);
  } else {
    // Echo what can be read of the header so the host can match the NAK to its command.
    const bool header_readable = bytes.size() >= kHeaderSize;
    const uint16_t sequence =
        header_readable ? static_cast<uint16_t>(bytes[4] | (bytes[5] << 8)) : 0;
    const uint8_t type = header_readable ? bytes[3] : 0;
    NakCode code = NakCode::kBadLength;
    if (command.status().code() == StatusCode::kUnimplemented) code = NakCode::kBadVersion;
    if (command.status().code() == StatusCode::kInvalidArgument) code = NakCode::kUnknownMessage;
    if (header_readable && bytes.size() == kHeaderSize + bytes[6] + kCrcSize) {
      const size_t body = kHeaderSize + bytes[6];
      const uint16_t crc = static_cast<uint16_t>(bytes[body] | (bytes[body + 1] << 8));
      if (crc != Crc16Ccitt(bytes.first(body))) code = NakCode::kBadChecksum;
    }
    reply = MakeNak(sequence, type, code);
  }
  return *EncodeFrame(reply);
}

Frame TriggerBoxModel::Handle(const Frame& command, uint64_t now_ns) {
  Advance(now_ns);
  const uint16_t seq = command.sequence;
  const auto type = static_cast<uint8_t>(command.type);
  const bool no_payload_command = command.type != MessageType::kSetRate &&
                                  command.type != MessageType::kSetPulseWidth &&
                                  command.type != MessageType::kSetPulseCount;
  if (type >= 0x80) return MakeNak(seq, type, NakCode::kUnknownMessage);  // a reply type
  if (no_payload_command && !command.payload.empty()) {
    return MakeNak(seq, type, NakCode::kBadLength);
  }
  switch (command.type) {
    case MessageType::kGetInfo:
      return MakeInfo(seq, info_);
    case MessageType::kGetStatus:
      return MakeStatus(seq, StatusAt(now_ns));
    case MessageType::kSetRate:
      return HandleSetValue(command, period_ns_, info_.min_period_ns, info_.max_period_ns);
    case MessageType::kSetPulseWidth:
      return HandleSetValue(command, width_ns_, info_.min_width_ns, period_ns_ / 2);
    case MessageType::kSetPulseCount:
      return HandleSetValue(command, pulse_count_, 0, UINT32_MAX);
    case MessageType::kArm:
      if (state_ != BoxState::kIdle) return MakeNak(seq, type, NakCode::kWrongState);
      if (width_ns_ > period_ns_ / 2) return MakeNak(seq, type, NakCode::kOutOfRange);
      state_ = BoxState::kArmed;
      pulses_emitted_ = 0;
      reports_dropped_ = 0;
      reports_.clear();
      return MakeAck(seq, command.type);
    case MessageType::kStart:
      if (state_ != BoxState::kArmed) return MakeNak(seq, type, NakCode::kWrongState);
      state_ = BoxState::kRunning;
      start_time_ns_ = now_ns;
      return MakeAck(seq, command.type);
    case MessageType::kStop:
      if (state_ == BoxState::kIdle) return MakeNak(seq, type, NakCode::kWrongState);
      state_ = BoxState::kIdle;
      return MakeAck(seq, command.type);
    default:
      return MakeNak(seq, type, NakCode::kUnknownMessage);
  }
}

Frame TriggerBoxModel::HandleSetValue(const Frame& command, uint32_t& target, uint32_t min,
                                      uint32_t max) {
  const auto type = static_cast<uint8_t>(command.type);
  Expected<uint32_t> value = DecodeU32Payload(command);
  if (!value) return MakeNak(command.sequence, type, NakCode::kBadLength);
  if (state_ == BoxState::kRunning) return MakeNak(command.sequence, type, NakCode::kWrongState);
  if (*value < min || *value > max) {
    return MakeNak(command.sequence, type, NakCode::kOutOfRange);
  }
  target = *value;
  return MakeAck(command.sequence, command.type);
}

void TriggerBoxModel::Advance(uint64_t now_ns) {
  if (state_ != BoxState::kRunning || now_ns < start_time_ns_) return;
  uint64_t due = (now_ns - start_time_ns_) / period_ns_ + 1;
  if (pulse_count_ != 0 && due >= pulse_count_) {
    due = pulse_count_;
    state_ = BoxState::kIdle;  // the last pulse of the programmed count fired
  }
  for (; pulses_emitted_ < due; ++pulses_emitted_) {
    if (reports_.size() >= kReportQueueSize) {
      ++reports_dropped_;
      continue;
    }
    reports_.push_back({pulses_emitted_, start_time_ns_ + pulses_emitted_ * period_ns_});
  }
}

std::vector<PulseReport> TriggerBoxModel::TakePulseReports(uint64_t now_ns, size_t max_reports) {
  Advance(now_ns);
  std::vector<PulseReport> out;
  while (!reports_.empty() && out.size() < max_reports) {
    out.push_back(reports_.front());
    reports_.pop_front();
  }
  return out;
}

std::optional<uint64_t> TriggerBoxModel::NextPulseTimeNs() const {
  if (state_ != BoxState::kRunning) return std::nullopt;
  return start_time_ns_ + pulses_emitted_ * period_ns_;
}

BoxStatus TriggerBoxModel::StatusAt(uint64_t now_ns) {
  Advance(now_ns);
  BoxStatus status;
  status.state = state_;
  status.period_ns = period_ns_;
  status.width_ns = width_ns_;
  status.pulse_count = pulse_count_;
  status.pulses_emitted = pulses_emitted_;
  status.device_time_ns = now_ns;
  status.reports_dropped = reports_dropped_;
  return status;
}

}  // namespace footscan::usb_trigger
