// A small finalized session written with the capture writers (2 cameras x 3 Mono8 frames of
// 16 x 8 pixels), the frame the session fuzz targets put their input into, and the source of
// the session seeds (make_fuzz_seeds).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <vector>

#include "capture/session_writer.h"

namespace footscan::fuzz {

inline RecordMeta TemplateFrameMeta(camera_id_t camera, frame_id_t sequence) {
  RecordMeta meta;
  FrameMetadata& f = meta.frame;
  f.camera_id = camera;
  f.sequence = sequence;
  f.device_frame_id = sequence + 100;
  f.pulse_id = sequence;
  f.device_timestamp_ns = static_cast<int64_t>(sequence) * 16'666'667 + camera * 1000;
  f.timestamp_clock = TimestampClock::kDeviceCounter;
  f.host_timestamp_ns = 1'000'000'000 + static_cast<int64_t>(sequence) * 16'666'667;
  f.exposure_s = 0.002;
  f.gain_db = 1.5;
  f.pixel_format = PixelFormat::kMono8;
  f.width = 16;
  f.height = 8;
  f.stride_bytes = 16;
  f.bytes_used = 16 * 8;
  return meta;
}

// Writes the session into `folder` (which must not exist or be empty).
inline Status WriteTemplateSession(const std::filesystem::path& folder) {
  std::vector<SessionCamera> cameras = {{1, "cam1", "sim:cam1", "above"},
                                        {2, "cam2", "sim:cam2", "below"}};
  SessionWriterOptions options;
  options.segment.direct_io = false;
  options.segment.preallocate_bytes = 0;
  options.reserve_bytes = 4096;
  Expected<std::unique_ptr<SessionWriter>> writer =
      SessionWriter::Create(folder, cameras, options, nlohmann::json{{"version", 1}});
  if (!writer) return writer.status();
  for (size_t slot = 0; slot < cameras.size(); ++slot) {
    for (frame_id_t sequence = 0; sequence < 3; ++sequence) {
      const RecordMeta meta = TemplateFrameMeta(cameras[slot].id, sequence);
      std::vector<uint8_t> payload(meta.payload_size());
      for (size_t i = 0; i < payload.size(); ++i) {
        payload[i] = static_cast<uint8_t>(i * 3 + sequence * 11 + slot * 29);
      }
      Status status = (*writer)->stream(slot).Append(meta, payload);
      if (!status.ok()) return status;
    }
  }
  FinalizeInput input;
  input.stop_reason = "frame_count";
  Expected<SessionManifest> manifest = (*writer)->Finalize(input);
  return manifest ? Status::Ok() : manifest.status();
}

}  // namespace footscan::fuzz
