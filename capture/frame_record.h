// The on-disk frame record of a session segment (docs/formats.md, "Frame record").
//
// A segment file is a 4096-byte segment header followed by records, each starting on a
// 4096-byte boundary (so segments can be written with O_DIRECT):
//
//   [record header, 128 bytes][payload, payload_size bytes][zero padding to 4096]
//
// The header carries the frame's metadata, the payload's CRC-32C and its own CRC-32C, so a
// reader can validate a record alone and a recovery scan can resynchronise on the next
// 4096-byte boundary after a damaged one. All integers are little-endian.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/image.h"
#include "core/status.h"
#include "core/types.h"
#include "drivers/frame.h"

namespace footscan {

// What a record stores about a frame: the driver's metadata (drivers/frame.h; every field but
// camera_uri, which is per camera in session.json) and the CRC-32C of the payload, whose size
// is frame.bytes_used. Host timestamps are CLOCK_MONOTONIC as the drivers give them;
// session.json holds the realtime/monotonic pair that converts them to wall-clock time.
struct RecordMeta {
  FrameMetadata frame;
  uint32_t payload_crc32c = 0;

  uint64_t payload_size() const { return frame.bytes_used; }
};

// Every stored field equal (camera_uri ignored).
bool SameRecord(const RecordMeta& a, const RecordMeta& b);

// The image layout of a record's payload; kInvalidArgument for YUYV/MJPEG (no image layout).
Expected<ImageFormat> RecordImageFormat(const FrameMetadata& frame);

inline constexpr size_t kRecordAlignment = 4096;
inline constexpr size_t kRecordHeaderSize = 128;
inline constexpr size_t kSegmentHeaderSize = 4096;
inline constexpr uint32_t kRecordMagic = 0x52465346u;  // "FSFR" in file byte order
inline constexpr uint16_t kRecordVersion = 1;
inline constexpr uint32_t kSegmentVersion = 1;

// Header + payload + padding, rounded up to kRecordAlignment.
inline uint64_t RecordSizeFor(uint64_t payload_size) {
  const uint64_t raw = kRecordHeaderSize + payload_size;
  return (raw + kRecordAlignment - 1) / kRecordAlignment * kRecordAlignment;
}

using RecordHeaderBytes = std::array<uint8_t, kRecordHeaderSize>;

// Serialises `meta` (payload_crc32c included) with its record size and header CRC.
void EncodeRecordHeader(const RecordMeta& meta, uint8_t* out);
RecordHeaderBytes EncodeRecordHeader(const RecordMeta& meta);

// Parses and validates a record header: magic, version, header CRC, sizes consistent
// (stride * height <= payload for image formats), known enum codes. kDataLoss with the reason
// otherwise.
Expected<RecordMeta> DecodeRecordHeader(const uint8_t* bytes);

// Segment file header (first 4096 bytes of a segment).
struct SegmentHeader {
  camera_id_t camera_id = 0;
  uint32_t segment_number = 0;
  int64_t created_ns = 0;   // CLOCK_REALTIME
  std::string camera_name;  // up to 63 bytes
};

void EncodeSegmentHeader(const SegmentHeader& header, uint8_t* out);  // writes 4096 bytes
Expected<SegmentHeader> DecodeSegmentHeader(const uint8_t* bytes);   // reads 4096 bytes

// Current CLOCK_REALTIME in ns since the epoch.
int64_t RealtimeNs();
// Current CLOCK_MONOTONIC in ns (the drivers' host timestamp clock).
int64_t MonotonicNs();

}  // namespace footscan
