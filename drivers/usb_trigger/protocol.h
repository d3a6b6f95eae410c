// The wire protocol of the footscan USB trigger box (docs/trigger-box.md is the reference).
// Every message is one frame of at most 64 bytes (one full-speed bulk packet):
//
//   offset size field
//   0      2    magic 0x46 0x53 ("FS")
//   2      1    protocol version (kProtocolVersion)
//   3      1    message type (MessageType)
//   4      2    sequence number, little-endian (replies echo the command's)
//   6      1    payload length n (0..kMaxPayload)
//   7      n    payload (little-endian fields, layout per type)
//   7+n    2    CRC-16/CCITT-FALSE over bytes [0, 7+n), little-endian
//
// This file is pure code (no USB): framing, checksum, typed encode/decode. The decoders take a
// span and never read outside it; every malformed input yields a non-ok Status naming what was
// wrong (a fuzz target can call DecodeFrame on arbitrary bytes).
#pragma once

#include "core/status.h"
#include "core/types.h"

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace footscan::usb_trigger {

inline constexpr uint8_t kMagic0 = 0x46;  // 'F'
inline constexpr uint8_t kMagic1 = 0x53;  // 'S'
inline constexpr uint8_t kProtocolVersion = 1;
inline constexpr size_t kHeaderSize = 7;
inline constexpr size_t kCrcSize = 2;
inline constexpr size_t kMaxFrameSize = 64;
inline constexpr size_t kMaxPayload = kMaxFrameSize - kHeaderSize - kCrcSize;  // 55

// USB identity and endpoints of the box (pid.codes test VID/PID range).
inline constexpr uint16_t kUsbVendorId = 0x1209;
inline constexpr uint16_t kUsbProductId = 0xF5C4;
inline constexpr uint8_t kInterfaceNumber = 0;
inline constexpr uint8_t kEndpointCommandOut = 0x01;  // bulk OUT: commands
inline constexpr uint8_t kEndpointReplyIn = 0x81;     // bulk IN: replies to commands
inline constexpr uint8_t kEndpointPulseIn = 0x82;     // interrupt IN: pulse reports

enum class MessageType : uint8_t {
  // host -> box
  kGetInfo = 0x01,        // no payload; reply kInfo
  kSetRate = 0x02,        // u32 period_ns; reply kAck
  kSetPulseWidth = 0x03,  // u32 width_ns; reply kAck
  kArm = 0x04,            // no payload; idle -> armed, pulse counter reset to 0; reply kAck
  kStart = 0x05,          // no payload; armed -> running; reply kAck
  kStop = 0x06,           // no payload; running/armed -> idle; reply kAck
  kGetStatus = 0x07,      // no payload; reply kStatus
  kSetPulseCount = 0x08,  // u32 pulses per START, 0 = until STOP; reply kAck
  // box -> host
  kAck = 0x80,          // u8 acknowledged type
  kInfo = 0x81,         // see BoxInfo
  kStatus = 0x82,       // see BoxStatus
  kNak = 0x8E,          // u8 rejected type, u8 NakCode
  kPulseReport = 0x90,  // see PulseReport; sent on kEndpointPulseIn, sequence 0
};

// "GET_INFO", "PULSE_REPORT", ...; "0x5A" for an unknown value.
std::string MessageTypeName(uint8_t type);
bool IsKnownMessageType(uint8_t type);

// Why the box rejected a command (payload of kNak).
enum class NakCode : uint8_t {
  kBadChecksum = 1,     // the command's CRC did not match
  kUnknownMessage = 2,  // unknown message type
  kBadLength = 3,       // payload length wrong for the type
  kWrongState = 4,      // e.g. START while idle
  kOutOfRange = 5,      // rate or width outside the box's limits
  kBadVersion = 6,      // protocol version the box does not speak
};
std::string NakCodeName(uint8_t code);

enum class BoxState : uint8_t { kIdle = 0, kArmed = 1, kRunning = 2 };
std::string_view BoxStateName(BoxState state);

// One decoded frame: header fields and the raw payload.
struct Frame {
  uint8_t version = kProtocolVersion;
  MessageType type = MessageType::kGetStatus;
  uint16_t sequence = 0;
  std::vector<uint8_t> payload;
};

// Box limits, reported by kInfo.
struct BoxInfo {
  uint16_t firmware_version = 0;  // major << 8 | minor
  uint32_t min_period_ns = 0;     // fastest rate the box can fire
  uint32_t max_period_ns = 0;     // slowest rate
  uint32_t min_width_ns = 0;      // shortest pulse
  uint8_t num_outputs = 0;        // trigger output connectors (all fire together)
  std::string serial;             // up to 16 ASCII characters
};

struct BoxStatus {
  BoxState state = BoxState::kIdle;
  uint32_t period_ns = 0;        // current pulse period
  uint32_t width_ns = 0;         // current pulse width
  uint32_t pulse_count = 0;      // pulses per START (0 = until STOP)
  uint64_t pulses_emitted = 0;   // since the last ARM
  uint64_t device_time_ns = 0;   // the box clock (since power-on) when the status was built
  uint32_t reports_dropped = 0;  // pulse reports lost because the host did not read them
};

// A trigger pulse as the box reports it: every camera was fired at device_time_ns.
struct PulseReport {
  pulse_id_t pulse_id = 0;      // 0 for the first pulse after ARM, +1 per pulse
  uint64_t device_time_ns = 0;  // box clock at the rising edge
};

// CRC-16/CCITT-FALSE: polynomial 0x1021, init 0xFFFF, no reflection, no final XOR
// (check value 0x29B1 for "123456789").
uint16_t Crc16Ccitt(std::span<const uint8_t> bytes);

// Full frame encoding. Returns kInvalidArgument if the payload exceeds kMaxPayload.
Expected<std::vector<uint8_t>> EncodeFrame(const Frame& frame);

// Decodes one frame from exactly `bytes` (a USB transfer holds one frame; trailing bytes are
// an error). Checks, in order: length, magic, declared length, CRC, version, known type
// (the header layout and CRC placement are the same in every protocol version).
// Errors are kDataLoss (short/long frame, bad magic, bad CRC), kUnimplemented (version)
// and kInvalidArgument (unknown message type). Never reads outside `bytes`.
Expected<Frame> DecodeFrame(std::span<const uint8_t> bytes);

// Typed payloads. Encoders build a whole Frame; decoders check type and payload length.
Frame MakeCommand(MessageType type, uint16_t sequence);
Frame MakeSetRate(uint16_t sequence, uint32_t period_ns);
Frame MakeSetPulseWidth(uint16_t sequence, uint32_t width_ns);
Frame MakeSetPulseCount(uint16_t sequence, uint32_t count);
Frame MakeAck(uint16_t sequence, MessageType acknowledged);
Frame MakeNak(uint16_t sequence, uint8_t rejected_type, NakCode code);
Frame MakeInfo(uint16_t sequence, const BoxInfo& info);
Frame MakeStatus(uint16_t sequence, const BoxStatus& status);
Frame MakePulseReport(const PulseReport& report);

// kSetRate, kSetPulseWidth, kSetPulseCount
Expected<uint32_t> DecodeU32Payload(const Frame& frame);
Expected<MessageType> DecodeAck(const Frame& frame);
struct Nak {
  uint8_t rejected_type = 0;
  uint8_t code = 0;
};
Expected<Nak> DecodeNak(const Frame& frame);
Expected<BoxInfo> DecodeInfo(const Frame& frame);
Expected<BoxStatus> DecodeStatus(const Frame& frame);
Expected<PulseReport> DecodePulseReport(const Frame& frame);

}  // namespace footscan::usb_trigger
