#include "drivers/usb_trigger/protocol.h"

#include <fmt/format.h>

#include <algorithm>

namespace footscan::usb_trigger {
namespace {

constexpr size_t kInfoPayloadSize = 31;
constexpr size_t kStatusPayloadSize = 33;
constexpr size_t kPulsePayloadSize = 16;
constexpr size_t kSerialSize = 16;

// Little-endian writer into a payload.
class Writer {
 public:
  explicit Writer(std::vector<uint8_t>& out) : out_(out) {}
  void U8(uint8_t v) { out_.push_back(v); }
  void U16(uint16_t v) { Le(v, 2); }
  void U32(uint32_t v) { Le(v, 4); }
  void U64(uint64_t v) { Le(v, 8); }

 private:
  void Le(uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t>& out_;
};

// Little-endian reader over a span whose size the caller checked first.
class Reader {
 public:
  explicit Reader(std::span<const uint8_t> in) : in_(in) {}
  uint8_t U8() { return static_cast<uint8_t>(Le(1)); }
  uint16_t U16() { return static_cast<uint16_t>(Le(2)); }
  uint32_t U32() { return static_cast<uint32_t>(Le(4)); }
  uint64_t U64() { return Le(8); }
  std::span<const uint8_t> Bytes(size_t n) {
    auto s = in_.subspan(pos_, n);
    pos_ += n;
    return s;
  }

 private:
  uint64_t Le(int bytes) {
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(in_[pos_ + i]) << (8 * i);
    pos_ += bytes;
    return v;
  }
  std::span<const uint8_t> in_;
  size_t pos_ = 0;
};

Status CheckPayload(const Frame& frame, MessageType type, size_t size) {
  if (frame.type != type) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("trigger box frame: expected {}, got {}",
                              MessageTypeName(static_cast<uint8_t>(type)),
                              MessageTypeName(static_cast<uint8_t>(frame.type))));
  }
  if (frame.payload.size() != size) {
    return Status(
        StatusCode::kDataLoss,
        fmt::format("trigger box {} frame: payload of {} bytes, expected {}",
                    MessageTypeName(static_cast<uint8_t>(type)), frame.payload.size(), size));
  }
  return Status::Ok();
}

Frame MakeFrame(MessageType type, uint16_t sequence) {
  Frame frame;
  frame.type = type;
  frame.sequence = sequence;
  return frame;
}

}  // namespace

std::string MessageTypeName(uint8_t type) {
  switch (static_cast<MessageType>(type)) {
    case MessageType::kGetInfo:
      return "GET_INFO";
    case MessageType::kSetRate:
      return "SET_RATE";
    case MessageType::kSetPulseWidth:
      return "SET_PULSE_WIDTH";
    case MessageType::kArm:
      return "ARM";
    case MessageType::kStart:
      return "START";
    case MessageType::kStop:
      return "STOP";
    case MessageType::kGetStatus:
      return "GET_STATUS";
    case MessageType::kSetPulseCount:
      return "SET_PULSE_COUNT";
    case MessageType::kAck:
      return "ACK";
    case MessageType::kInfo:
      return "INFO";
    case MessageType::kStatus:
      return "STATUS";
    case MessageType::kNak:
      return "NAK";
    case MessageType::kPulseReport:
      return "PULSE_REPORT";
  }
  return fmt::format("0x{:02X}", type);
}

bool IsKnownMessageType(uint8_t type) { return MessageTypeName(type)[0] != '0'; }

std::string NakCodeName(uint8_t code) {
  switch (static_cast<NakCode>(code)) {
    case NakCode::kBadChecksum:
      return "bad checksum";
    case NakCode::kUnknownMessage:
      return "unknown message";
    case NakCode::kBadLength:
      return "bad payload length";
    case NakCode::kWrongState:
      return "wrong state";
    case NakCode::kOutOfRange:
      return "value out of range";
    case NakCode::kBadVersion:
      return "unsupported protocol version";
  }
  return fmt::format("unknown NAK code {}", code);
}

std::string_view BoxStateName(BoxState state) {
  switch (state) {
    case BoxState::kIdle:
      return "idle";
    case BoxState::kArmed:
      return "armed";
    case BoxState::kRunning:
      return "running";
  }
  return "invalid";
}

uint16_t Crc16Ccitt(std::span<const uint8_t> bytes) {
  uint16_t crc = 0xFFFF;
  for (uint8_t byte : bytes) {
    crc ^= static_cast<uint16_t>(byte) << 8;
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000) ? static_cast<uint16_t>((crc << 1) ^ 0x1021)
                           : static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

Expected<std::vector<uint8_t>> EncodeFrame(const Frame& frame) {
  if (frame.payload.size() > kMaxPayload) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("trigger box frame: payload of {} bytes exceeds the maximum {}",
                              frame.payload.size(), kMaxPayload));
  }
  std::vector<uint8_t> out;
  out.reserve(kHeaderSize + frame.payload.size() + kCrcSize);
  Writer w(out);
  w.U8(kMagic0);
  w.U8(kMagic1);
  w.U8(frame.version);
  w.U8(static_cast<uint8_t>(frame.type));
  w.U16(frame.sequence);
  w.U8(static_cast<uint8_t>(frame.payload.size()));
  out.insert(out.end(), frame.payload.begin(), frame.payload.end());
  w.U16(Crc16Ccitt(out));
  return out;
}

Expected<Frame> DecodeFrame(std::span<const uint8_t> bytes) {
  if (bytes.size() < kHeaderSize + kCrcSize) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("trigger box frame: short frame of {} bytes, a frame has at "
                              "least {} (header and CRC)",
                              bytes.size(), kHeaderSize + kCrcSize));
  }
  if (bytes[0] != kMagic0 || bytes[1] != kMagic1) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("trigger box frame: bad magic 0x{:02X} 0x{:02X}, expected 0x{:02X} "
                              "0x{:02X}; is this a footscan trigger box?",
                              bytes[0], bytes[1], kMagic0, kMagic1));
  }
  const size_t payload_size = bytes[6];
  const size_t expected = kHeaderSize + payload_size + kCrcSize;
  if (payload_size > kMaxPayload || bytes.size() != expected) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("trigger box frame: {} bytes received, but the header declares a "
                              "payload of {} bytes (frame of {})",
                              bytes.size(), payload_size, expected));
  }
  Reader tail(bytes.subspan(expected - kCrcSize));
  const uint16_t received_crc = tail.U16();
  const uint16_t computed_crc = Crc16Ccitt(bytes.first(expected - kCrcSize));
  if (received_crc != computed_crc) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("trigger box frame: bad checksum 0x{:04X}, computed 0x{:04X} "
                              "(corrupted transfer; check the cable)",
                              received_crc, computed_crc));
  }
  if (bytes[2] != kProtocolVersion) {
    return Status(StatusCode::kUnimplemented,
                  fmt::format("trigger box frame: protocol version {}, this driver speaks version "
                              "{}; update the box firmware or footscan",
                              bytes[2], kProtocolVersion));
  }
  if (!IsKnownMessageType(bytes[3])) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("trigger box frame: unknown message type 0x{:02X}", bytes[3]));
  }
  Frame frame;
  Reader header(bytes);
  frame.version = header.Bytes(3)[2];
  frame.type = static_cast<MessageType>(header.U8());
  frame.sequence = header.U16();
  header.U8();
  auto payload = header.Bytes(payload_size);
  frame.payload.assign(payload.begin(), payload.end());
  return frame;
}

Frame MakeCommand(MessageType type, uint16_t sequence) { return MakeFrame(type, sequence); }

Frame MakeSetRate(uint16_t sequence, uint32_t period_ns) {
  Frame frame = MakeFrame(MessageType::kSetRate, sequence);
  Writer(frame.payload).U32(period_ns);
  return frame;
}

Frame MakeSetPulseWidth(uint16_t sequence, uint32_t width_ns) {
  Frame frame = MakeFrame(MessageType::kSetPulseWidth, sequence);
  Writer(frame.payload).U32(width_ns);
  return frame;
}

Frame MakeSetPulseCount(uint16_t sequence, uint32_t count) {
  Frame frame = MakeFrame(MessageType::kSetPulseCount, sequence);
  Writer(frame.payload).U32(count);
  return frame;
}

Frame MakeAck(uint16_t sequence, MessageType acknowledged) {
  Frame frame = MakeFrame(MessageType::kAck, sequence);
  frame.payload.push_back(static_cast<uint8_t>(acknowledged));
  return frame;
}

Frame MakeNak(uint16_t sequence, uint8_t rejected_type, NakCode code) {
  Frame frame = MakeFrame(MessageType::kNak, sequence);
  frame.payload = {rejected_type, static_cast<uint8_t>(code)};
  return frame;
}

Frame MakeInfo(uint16_t sequence, const BoxInfo& info) {
  Frame frame = MakeFrame(MessageType::kInfo, sequence);
  Writer w(frame.payload);
  w.U16(info.firmware_version);
  w.U32(info.min_period_ns);
  w.U32(info.max_period_ns);
  w.U32(info.min_width_ns);
  w.U8(info.num_outputs);
  for (size_t i = 0; i < kSerialSize; ++i) {
    w.U8(i < info.serial.size() ? static_cast<uint8_t>(info.serial[i]) : 0);
  }
  return frame;
}

Frame MakeStatus(uint16_t sequence, const BoxStatus& status) {
  Frame frame = MakeFrame(MessageType::kStatus, sequence);
  Writer w(frame.payload);
  w.U8(static_cast<uint8_t>(status.state));
  w.U32(status.period_ns);
  w.U32(status.width_ns);
  w.U32(status.pulse_count);
  w.U64(status.pulses_emitted);
  w.U64(status.device_time_ns);
  w.U32(status.reports_dropped);
  return frame;
}

Frame MakePulseReport(const PulseReport& report) {
  Frame frame = MakeFrame(MessageType::kPulseReport, 0);
  Writer w(frame.payload);
  w.U64(report.pulse_id);
  w.U64(report.device_time_ns);
  return frame;
}

Expected<uint32_t> DecodeU32Payload(const Frame& frame) {
  if (frame.payload.size() != 4) {
    return Status(
        StatusCode::kDataLoss,
        fmt::format("trigger box {} frame: payload of {} bytes, expected 4",
                    MessageTypeName(static_cast<uint8_t>(frame.type)), frame.payload.size()));
  }
  return Reader(frame.payload).U32();
}

Expected<MessageType> DecodeAck(const Frame& frame) {
  if (Status s = CheckPayload(frame, MessageType::kAck, 1); !s.ok()) return s;
  return static_cast<MessageType>(frame.payload[0]);
}

Expected<Nak> DecodeNak(const Frame& frame) {
  if (Status s = CheckPayload(frame, MessageType::kNak, 2); !s.ok()) return s;
  return Nak{frame.payload[0], frame.payload[1]};
}

Expected<BoxInfo> DecodeInfo(const Frame& frame) {
  if (Status s = CheckPayload(frame, MessageType::kInfo, kInfoPayloadSize); !s.ok()) return s;
  Reader r(frame.payload);
  BoxInfo info;
  info.firmware_version = r.U16();
  info.min_period_ns = r.U32();
  info.max_period_ns = r.U32();
  info.min_width_ns = r.U32();
  info.num_outputs = r.U8();
  auto serial = r.Bytes(kSerialSize);
  auto end = std::find(serial.begin(), serial.end(), uint8_t{0});
  info.serial.assign(serial.begin(), end);
  return info;
}

Expected<BoxStatus> DecodeStatus(const Frame& frame) {
  if (Status s = CheckPayload(frame, MessageType::kStatus, kStatusPayloadSize); !s.ok()) {
    return s;
  }
  Reader r(frame.payload);
  BoxStatus status;
  const uint8_t state = r.U8();
  if (state > static_cast<uint8_t>(BoxState::kRunning)) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("trigger box STATUS frame: state {} is not 0 (idle), 1 (armed) or "
                              "2 (running)",
                              state));
  }
  status.state = static_cast<BoxState>(state);
  status.period_ns = r.U32();
  status.width_ns = r.U32();
  status.pulse_count = r.U32();
  status.pulses_emitted = r.U64();
  status.device_time_ns = r.U64();
  status.reports_dropped = r.U32();
  return status;
}

Expected<PulseReport> DecodePulseReport(const Frame& frame) {
  if (Status s = CheckPayload(frame, MessageType::kPulseReport, kPulsePayloadSize); !s.ok()) {
    return s;
  }
  Reader r(frame.payload);
  PulseReport report;
  report.pulse_id = r.U64();
  report.device_time_ns = r.U64();
  return report;
}

}  // namespace footscan::usb_trigger
