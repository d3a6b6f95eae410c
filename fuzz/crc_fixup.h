// Checksum fix-ups for the capture fuzz targets: random bytes almost never carry a valid
// CRC-32C, so without these the fuzzer would only ever test the checksum comparison. Each
// target recomputes the checksums of its (copied) input, the way a writer would, so the
// parser behind the checksum sees the fuzzed fields. Offsets: docs/formats.md.
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include "capture/crc32c.h"
#include "capture/frame_record.h"

namespace footscan::fuzz {

inline constexpr size_t kRecordPayloadCrcOffset = 84;
inline constexpr size_t kRecordPayloadSizeOffset = 88;
inline constexpr size_t kRecordHeaderCrcOffset = 124;

inline void PutU32(uint8_t* out, uint32_t value) { std::memcpy(out, &value, 4); }

// The record header at `offset`: payload CRC (if the payload lies in the buffer), header CRC.
inline void FixRecordCrcs(std::vector<uint8_t>& bytes, size_t offset) {
  if (offset + kRecordHeaderSize > bytes.size()) return;
  uint8_t* header = bytes.data() + offset;
  uint64_t payload_size;
  std::memcpy(&payload_size, header + kRecordPayloadSizeOffset, 8);
  const size_t payload_at = offset + kRecordHeaderSize;
  if (payload_size <= bytes.size() - payload_at) {
    PutU32(header + kRecordPayloadCrcOffset, Crc32c(bytes.data() + payload_at, payload_size));
  }
  PutU32(header + kRecordHeaderCrcOffset, Crc32c(header, kRecordHeaderCrcOffset));
}

inline void FixSegmentHeaderCrc(std::vector<uint8_t>& bytes) {
  if (bytes.size() < kSegmentHeaderSize) return;
  PutU32(bytes.data() + kSegmentHeaderSize - 4, Crc32c(bytes.data(), kSegmentHeaderSize - 4));
}

// Every record header of a segment: each 4096-byte boundary that starts with the magic.
inline void FixSegmentCrcs(std::vector<uint8_t>& bytes) {
  FixSegmentHeaderCrc(bytes);
  for (size_t offset = kSegmentHeaderSize; offset + kRecordHeaderSize <= bytes.size();
       offset += kRecordAlignment) {
    uint32_t magic;
    std::memcpy(&magic, bytes.data() + offset, 4);
    if (magic == kRecordMagic) FixRecordCrcs(bytes, offset);
  }
}

// Record header copies anywhere in `bytes` (index.fsidx embeds them): header CRC only.
inline void FixEmbeddedRecordHeaders(std::vector<uint8_t>& bytes) {
  for (size_t offset = 0; offset + kRecordHeaderSize <= bytes.size(); ++offset) {
    uint32_t magic;
    std::memcpy(&magic, bytes.data() + offset, 4);
    if (magic != kRecordMagic) continue;
    uint8_t* header = bytes.data() + offset;
    PutU32(header + kRecordHeaderCrcOffset, Crc32c(header, kRecordHeaderCrcOffset));
    offset += kRecordHeaderSize - 1;
  }
}

// The CRC-32C trailer of index.fsidx (over everything before it).
inline void FixTrailerCrc(std::vector<uint8_t>& bytes) {
  if (bytes.size() < 4) return;
  PutU32(bytes.data() + bytes.size() - 4, Crc32c(bytes.data(), bytes.size() - 4));
}

}  // namespace footscan::fuzz
