// Pixel format negotiation and conversion of the V4L2 backend: which V4L2 fourcc can feed a
// requested PixelFormat, and the per-frame conversion from the device's buffer into a
// BufferPool buffer (OpenCV for YUYV -> BGR and for MJPEG decoding).
#pragma once

#include "core/status.h"
#include "drivers/frame.h"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace footscan::v4l2 {

// "GREY", "YUYV", "MJPG", or the four characters of an unknown code.
std::string FourccName(uint32_t fourcc);

// The device formats that can produce `format`, most preferred first (least conversion).
std::vector<uint32_t> SourcesFor(PixelFormat format);

// The PixelFormats a device offering `fourccs` can deliver.
std::vector<PixelFormat> DeliverableFormats(const std::vector<uint32_t>& fourccs);

// Bytes one delivered frame needs (MJPEG: the device's sizeimage).
size_t DeliveredBytes(PixelFormat format, int width, int height, size_t device_sizeimage);

struct SourceFrame {
  uint32_t fourcc = 0;
  int width = 0;
  int height = 0;
  size_t bytes_per_line = 0;       // 0 for compressed formats
  std::span<const uint8_t> bytes;  // the bytes the device filled (bytesused)
};

// Converts `source` into `out` (capacity `out_size`) as `format`; returns the bytes written
// or kDataLoss (undecodable JPEG, wrong size) / kInvalidArgument (unsupported pairing).
Expected<size_t> ConvertFrame(const SourceFrame& source, PixelFormat format, uint8_t* out,
                              size_t out_size);

}  // namespace footscan::v4l2
