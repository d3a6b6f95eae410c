// The binary answer of the viewer's /api/frame/N (docs/viewer.md, "Frame payload", version 1):
// one response holding a JSON header and typed little-endian arrays the page wraps as
// Float32Array / Uint32Array / Uint8Array views without copying:
//
//   bytes 0..3    "FSVF"
//   bytes 4..7    uint32 version (1)
//   bytes 8..11   uint32 n: length of the JSON header in bytes (a multiple of 4, space padded)
//   bytes 12..    the JSON header (UTF-8), then the arrays, each starting at a multiple of 4
//
// The header is {"format": "footscan-viewer-frame", "version": 1, ..., "buffers": [{"name":
// "scan.positions", "type": "float32", "components": 3, "count": V, "offset": 0,
// "byte_length": 12 V}, ...]}, with offsets from the end of the header.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace footscan {

inline constexpr std::string_view kFramePayloadMagic = "FSVF";
inline constexpr std::string_view kFramePayloadFormat = "footscan-viewer-frame";
inline constexpr uint32_t kFramePayloadVersion = 1;

struct PayloadBuffer {
  std::string name;  // e.g. "scan.positions"
  int components = 1;  // values per element (3 for positions and triangles)
  std::variant<std::vector<float>, std::vector<uint32_t>, std::vector<uint8_t>> data;

  std::string_view type() const;  // "float32", "uint32" or "uint8"
  size_t num_values() const;
};

struct FramePayload {
  nlohmann::json header = nlohmann::json::object();  // everything but "buffers"
  std::vector<PayloadBuffer> buffers;

  const PayloadBuffer* Find(std::string_view name) const;  // nullptr if absent
};

// The bytes of a payload. Throws InvalidArgument when a buffer's size is not a multiple of its
// components or the header has a key "buffers".
std::string EncodeFramePayload(const FramePayload& payload);

// Reads bytes back (the tests' and tools' reader); ParseError naming `source` and the field.
FramePayload DecodeFramePayload(std::string_view bytes, const std::string& source);

}  // namespace footscan
