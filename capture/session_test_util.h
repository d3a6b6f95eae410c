// Test helpers: synthetic frames with known pixels and a temporary folder per test.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "capture/frame_record.h"

namespace footscan::testing {

// A fresh, empty folder under the build tree's temporary space, removed at destruction.
class TempDir {
 public:
  explicit TempDir(const std::string& name) {
    path_ = std::filesystem::temp_directory_path() /
            ("footscan_" + name + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Pixel (x, y) of frame `sequence` of camera `camera`: a pattern that differs per frame.
inline uint8_t PatternPixel(camera_id_t camera, frame_id_t sequence, int x, int y) {
  return static_cast<uint8_t>(x * 3 + y * 7 + sequence * 11 + camera * 29);
}

inline std::vector<uint8_t> PatternPayload(camera_id_t camera, frame_id_t sequence, int width,
                                           int height, size_t stride) {
  std::vector<uint8_t> payload(stride * height, 0xEE);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) payload[y * stride + x] = PatternPixel(camera, sequence, x, y);
  }
  return payload;
}

inline RecordMeta PatternMeta(camera_id_t camera, frame_id_t sequence, int width, int height,
                              size_t stride, int64_t period_ns = 16'666'667) {
  RecordMeta meta;
  meta.frame.camera_id = camera;
  meta.frame.sequence = sequence;
  meta.frame.device_frame_id = sequence + 100;
  meta.frame.pulse_id = sequence;
  meta.frame.device_timestamp_ns = static_cast<int64_t>(sequence) * period_ns + camera * 1000;
  meta.frame.timestamp_clock = TimestampClock::kDeviceCounter;
  meta.frame.host_timestamp_ns = 1'000'000'000 + static_cast<int64_t>(sequence) * period_ns +
                                 camera * 20'000;
  meta.frame.exposure_s = 0.002;
  meta.frame.gain_db = 1.5;
  meta.frame.pixel_format = PixelFormat::kMono8;
  meta.frame.width = width;
  meta.frame.height = height;
  meta.frame.stride_bytes = stride;
  meta.frame.bytes_used = stride * height;
  return meta;
}

}  // namespace footscan::testing
