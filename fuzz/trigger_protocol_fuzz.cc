// Fuzz target: the USB trigger box protocol decoder (drivers/usb_trigger/protocol.h), fed
// what a device (or a broken cable) could send. The CRC is fixed up so the typed decoders
// see the fuzzed payloads; a frame that decodes must encode back to exactly its bytes.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "drivers/usb_trigger/protocol.h"

using namespace footscan;
using namespace footscan::usb_trigger;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  // Even-length inputs get their CRC fixed up; odd-length ones keep their own (so the checksum
  // path is fuzzed too).
  if (bytes.size() > kCrcSize && (bytes.size() % 2 == 0)) {
    const uint16_t crc = Crc16Ccitt(std::span<const uint8_t>(bytes.data(), bytes.size() - 2));
    bytes[bytes.size() - 2] = static_cast<uint8_t>(crc & 0xFF);
    bytes[bytes.size() - 1] = static_cast<uint8_t>(crc >> 8);
  }
  Expected<Frame> frame = DecodeFrame(bytes);
  if (!frame) return 0;
  (void)MessageTypeName(static_cast<uint8_t>(frame->type));
  (void)DecodeU32Payload(*frame);
  (void)DecodeAck(*frame);
  if (Expected<Nak> nak = DecodeNak(*frame)) (void)NakCodeName(nak->code);
  (void)DecodeInfo(*frame);
  if (Expected<BoxStatus> status = DecodeStatus(*frame)) (void)BoxStateName(status->state);
  (void)DecodePulseReport(*frame);
  Expected<std::vector<uint8_t>> encoded = EncodeFrame(*frame);
  if (!encoded || *encoded != bytes) std::abort();
  return 0;
}
