#include "capture/frame_record.h"

#include <fmt/format.h>

#include <bit>
#include <chrono>
#include <cstring>
#include <optional>

#include "capture/crc32c.h"

namespace footscan {

static_assert(std::endian::native == std::endian::little,
              "the session format is little-endian; add byte swaps for this platform");

namespace {

// Header field offsets (docs/formats.md, "Frame record").
enum RecordOffset : size_t {
  kOffMagic = 0, kOffVersion = 4, kOffHeaderSize = 6, kOffCamera = 8, kOffStatus = 12,
  kOffSequence = 16, kOffPulse = 24, kOffDeviceTime = 32, kOffClock = 40, kOffPixelFormat = 44,
  kOffHostTime = 48, kOffExposure = 56, kOffGain = 64, kOffWidth = 72, kOffHeight = 76,
  kOffStride = 80, kOffPayloadCrc = 84, kOffPayloadSize = 88, kOffRecordSize = 96,
  kOffDeviceFrameId = 104, kOffMissingPackets = 112, kOffHeaderCrc = 124,
};

// On-disk codes of the drivers' enums. Stored in files: never renumber, only append.
constexpr PixelFormat kPixelFormatCodes[] = {
    PixelFormat::kMono8,    PixelFormat::kMono10,   PixelFormat::kMono12,   PixelFormat::kMono16,
    PixelFormat::kBayerRG8, PixelFormat::kBayerGR8, PixelFormat::kBayerGB8, PixelFormat::kBayerBG8,
    PixelFormat::kRgb8,     PixelFormat::kBgr8,     PixelFormat::kYuyv,     PixelFormat::kMjpeg};
constexpr FrameStatus kStatusCodes[] = {FrameStatus::kComplete, FrameStatus::kMissingPackets,
                                        FrameStatus::kTimeout, FrameStatus::kAborted,
                                        FrameStatus::kError};
constexpr TimestampClock kClockCodes[] = {TimestampClock::kNone, TimestampClock::kDeviceCounter,
                                          TimestampClock::kPtp, TimestampClock::kHostMonotonic,
                                          TimestampClock::kSimulated};

// Code = 1 + position for pixel formats (0 is never valid), position for the others.
template <typename E, size_t N>
uint32_t CodeOf(const E (&table)[N], E value, uint32_t base) {
  for (size_t i = 0; i < N; ++i) {
    if (table[i] == value) return static_cast<uint32_t>(i) + base;
  }
  return 0xFFFFFFFFu;
}
template <typename E, size_t N>
std::optional<E> ValueOf(const E (&table)[N], uint32_t code, uint32_t base) {
  if (code < base || code - base >= N) return std::nullopt;
  return table[code - base];
}

constexpr char kSegmentMagic[8] = {'F', 'S', 'S', 'E', 'G', 'M', 'N', 'T'};
constexpr size_t kSegmentCrcOffset = kSegmentHeaderSize - 4;
constexpr size_t kSegmentNameOffset = 32;
constexpr size_t kSegmentNameSize = 64;

template <typename T>
void Put(uint8_t* out, size_t offset, T value) {
  std::memcpy(out + offset, &value, sizeof(T));
}
template <typename T>
T Take(const uint8_t* in, size_t offset) {
  T value;
  std::memcpy(&value, in + offset, sizeof(T));
  return value;
}

Status Corrupt(std::string message) { return Status(StatusCode::kDataLoss, std::move(message)); }

}  // namespace

bool SameRecord(const RecordMeta& a, const RecordMeta& b) {
  return EncodeRecordHeader(a) == EncodeRecordHeader(b);
}

Expected<ImageFormat> RecordImageFormat(const FrameMetadata& frame) {
  std::optional<ImageFormat> format = ImageFormatOf(frame.pixel_format, frame.width, frame.height);
  if (!format) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("pixel format {} has no image layout (read the raw payload)",
                              PixelFormatName(frame.pixel_format)));
  }
  return *format;
}

void EncodeRecordHeader(const RecordMeta& meta, uint8_t* out) {
  const FrameMetadata& f = meta.frame;
  std::memset(out, 0, kRecordHeaderSize);
  Put<uint32_t>(out, kOffMagic, kRecordMagic);
  Put<uint16_t>(out, kOffVersion, kRecordVersion);
  Put<uint16_t>(out, kOffHeaderSize, static_cast<uint16_t>(kRecordHeaderSize));
  Put<uint32_t>(out, kOffCamera, f.camera_id);
  Put<uint32_t>(out, kOffStatus, CodeOf(kStatusCodes, f.status, 0));
  Put<uint64_t>(out, kOffSequence, f.sequence);
  Put<uint64_t>(out, kOffPulse, f.pulse_id);
  Put<int64_t>(out, kOffDeviceTime, f.device_timestamp_ns);
  Put<uint32_t>(out, kOffClock, CodeOf(kClockCodes, f.timestamp_clock, 0));
  Put<uint32_t>(out, kOffPixelFormat, CodeOf(kPixelFormatCodes, f.pixel_format, 1));
  Put<int64_t>(out, kOffHostTime, f.host_timestamp_ns);
  Put<double>(out, kOffExposure, f.exposure_s);
  Put<double>(out, kOffGain, f.gain_db);
  Put<uint32_t>(out, kOffWidth, static_cast<uint32_t>(f.width));
  Put<uint32_t>(out, kOffHeight, static_cast<uint32_t>(f.height));
  Put<uint32_t>(out, kOffStride, static_cast<uint32_t>(f.stride_bytes));
  Put<uint32_t>(out, kOffPayloadCrc, meta.payload_crc32c);
  Put<uint64_t>(out, kOffPayloadSize, f.bytes_used);
  Put<uint64_t>(out, kOffRecordSize, RecordSizeFor(f.bytes_used));
  Put<uint64_t>(out, kOffDeviceFrameId, f.device_frame_id);
  Put<uint32_t>(out, kOffMissingPackets, f.missing_packets);
  Put<uint32_t>(out, kOffHeaderCrc, Crc32c(out, kOffHeaderCrc));
}

RecordHeaderBytes EncodeRecordHeader(const RecordMeta& meta) {
  RecordHeaderBytes bytes;
  EncodeRecordHeader(meta, bytes.data());
  return bytes;
}

Expected<RecordMeta> DecodeRecordHeader(const uint8_t* in) {
  if (Take<uint32_t>(in, kOffMagic) != kRecordMagic) return Corrupt("no frame record magic");
  const uint32_t stored_crc = Take<uint32_t>(in, kOffHeaderCrc);
  const uint32_t actual_crc = Crc32c(in, kOffHeaderCrc);
  if (stored_crc != actual_crc) {
    return Corrupt(fmt::format("record header checksum mismatch (stored {:08x}, computed {:08x})",
                               stored_crc, actual_crc));
  }
  const uint16_t version = Take<uint16_t>(in, kOffVersion);
  if (version != kRecordVersion) {
    return Corrupt(fmt::format("record version {} (this build reads version {})", version,
                               kRecordVersion));
  }
  if (Take<uint16_t>(in, kOffHeaderSize) != kRecordHeaderSize) {
    return Corrupt("record header_size is not 128");
  }
  const auto status = ValueOf(kStatusCodes, Take<uint32_t>(in, kOffStatus), 0);
  const auto clock = ValueOf(kClockCodes, Take<uint32_t>(in, kOffClock), 0);
  const auto pixel_format = ValueOf(kPixelFormatCodes, Take<uint32_t>(in, kOffPixelFormat), 1);
  if (!status || !clock || !pixel_format) return Corrupt("unknown status, clock or pixel format code");
  RecordMeta meta;
  FrameMetadata& f = meta.frame;
  f.camera_id = Take<uint32_t>(in, kOffCamera);
  f.status = *status;
  f.sequence = Take<uint64_t>(in, kOffSequence);
  f.pulse_id = Take<uint64_t>(in, kOffPulse);
  f.device_timestamp_ns = Take<int64_t>(in, kOffDeviceTime);
  f.timestamp_clock = *clock;
  f.pixel_format = *pixel_format;
  f.host_timestamp_ns = Take<int64_t>(in, kOffHostTime);
  f.exposure_s = Take<double>(in, kOffExposure);
  f.gain_db = Take<double>(in, kOffGain);
  f.width = static_cast<int>(Take<uint32_t>(in, kOffWidth));
  f.height = static_cast<int>(Take<uint32_t>(in, kOffHeight));
  f.stride_bytes = Take<uint32_t>(in, kOffStride);
  f.bytes_used = Take<uint64_t>(in, kOffPayloadSize);
  f.device_frame_id = Take<uint64_t>(in, kOffDeviceFrameId);
  f.missing_packets = Take<uint32_t>(in, kOffMissingPackets);
  meta.payload_crc32c = Take<uint32_t>(in, kOffPayloadCrc);
  if (Take<uint64_t>(in, kOffRecordSize) != RecordSizeFor(f.bytes_used)) {
    return Corrupt("record_size does not match payload_size");
  }
  if (f.width < 0 || f.height < 0) return Corrupt("negative image size");
  if (std::optional<ImageFormat> image = ImageFormatOf(f.pixel_format, f.width, f.height)) {
    if (f.stride_bytes < image->MinStride() ||
        static_cast<uint64_t>(f.stride_bytes) * static_cast<uint64_t>(f.height) > f.bytes_used) {
      return Corrupt(fmt::format("{}x{} {} with stride {} does not fit a payload of {} bytes",
                                 f.width, f.height, PixelFormatName(f.pixel_format),
                                 f.stride_bytes, f.bytes_used));
    }
  }
  return meta;
}

void EncodeSegmentHeader(const SegmentHeader& header, uint8_t* out) {
  std::memset(out, 0, kSegmentHeaderSize);
  std::memcpy(out, kSegmentMagic, sizeof(kSegmentMagic));
  Put<uint32_t>(out, 8, kSegmentVersion);
  Put<uint32_t>(out, 12, static_cast<uint32_t>(kSegmentHeaderSize));
  Put<uint32_t>(out, 16, header.camera_id);
  Put<uint32_t>(out, 20, header.segment_number);
  Put<int64_t>(out, 24, header.created_ns);
  std::memcpy(out + kSegmentNameOffset, header.camera_name.data(),
              std::min(header.camera_name.size(), kSegmentNameSize - 1));
  Put<uint32_t>(out, kSegmentCrcOffset, Crc32c(out, kSegmentCrcOffset));
}

Expected<SegmentHeader> DecodeSegmentHeader(const uint8_t* in) {
  if (std::memcmp(in, kSegmentMagic, sizeof(kSegmentMagic)) != 0) {
    return Corrupt("not a footscan segment (magic FSSEGMNT missing)");
  }
  if (Take<uint32_t>(in, kSegmentCrcOffset) != Crc32c(in, kSegmentCrcOffset)) {
    return Corrupt("segment header checksum mismatch");
  }
  const uint32_t version = Take<uint32_t>(in, 8);
  if (version != kSegmentVersion) {
    return Corrupt(fmt::format("segment version {} (this build reads version {})", version,
                               kSegmentVersion));
  }
  SegmentHeader header;
  header.camera_id = Take<uint32_t>(in, 16);
  header.segment_number = Take<uint32_t>(in, 20);
  header.created_ns = Take<int64_t>(in, 24);
  const char* name = reinterpret_cast<const char*>(in + kSegmentNameOffset);
  header.camera_name.assign(name, strnlen(name, kSegmentNameSize - 1));
  return header;
}

int64_t RealtimeNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace footscan
