#include "viewer/frame_payload.h"

#include <fmt/format.h>

#include <bit>
#include <cstring>

#include "core/error.h"
#include "core/json_io.h"

namespace footscan {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the frame payload is written in the host's byte order: little-endian only");

constexpr size_t kPrefixBytes = 12;

size_t PadTo4(size_t n) { return (n + 3) & ~size_t{3}; }

void AppendU32(std::string& out, uint32_t value) {
  char bytes[4];
  std::memcpy(bytes, &value, 4);
  out.append(bytes, 4);
}

uint32_t ReadU32(std::string_view bytes, size_t at) {
  uint32_t value;
  std::memcpy(&value, bytes.data() + at, 4);
  return value;
}

template <typename T>
std::vector<T> CopyValues(std::string_view bytes, size_t at, size_t count) {
  std::vector<T> values(count);
  if (count > 0) std::memcpy(values.data(), bytes.data() + at, count * sizeof(T));
  return values;
}

}  // namespace

std::string_view PayloadBuffer::type() const {
  switch (data.index()) {
    case 0: return "float32";
    case 1: return "uint32";
    default: return "uint8";
  }
}

size_t PayloadBuffer::num_values() const {
  return std::visit([](const auto& values) { return values.size(); }, data);
}

const PayloadBuffer* FramePayload::Find(std::string_view name) const {
  for (const PayloadBuffer& buffer : buffers) {
    if (buffer.name == name) return &buffer;
  }
  return nullptr;
}

std::string EncodeFramePayload(const FramePayload& payload) {
  if (payload.header.contains("buffers")) {
    throw InvalidArgument("EncodeFramePayload: the header must not have a key \"buffers\"");
  }
  nlohmann::json header = payload.header;
  header["format"] = kFramePayloadFormat;
  header["version"] = kFramePayloadVersion;
  header["buffers"] = nlohmann::json::array();
  size_t offset = 0;
  for (const PayloadBuffer& buffer : payload.buffers) {
    const size_t n = buffer.num_values();
    if (buffer.components < 1 || n % static_cast<size_t>(buffer.components) != 0) {
      throw InvalidArgument(fmt::format("EncodeFramePayload: buffer {} has {} values, not a "
                                        "multiple of its {} components",
                                        buffer.name, n, buffer.components));
    }
    const size_t bytes = std::visit(
        [](const auto& v) { return v.size() * sizeof(typename std::decay_t<decltype(v)>::value_type); },
        buffer.data);
    header["buffers"].push_back({{"name", buffer.name}, {"type", buffer.type()},
                                 {"components", buffer.components},
                                 {"count", n / static_cast<size_t>(buffer.components)},
                                 {"offset", offset}, {"byte_length", bytes}});
    offset += PadTo4(bytes);
  }
  std::string text = header.dump();
  text.resize(PadTo4(text.size()), ' ');
  std::string out;
  out.reserve(kPrefixBytes + text.size() + offset);
  out.append(kFramePayloadMagic);
  AppendU32(out, kFramePayloadVersion);
  AppendU32(out, static_cast<uint32_t>(text.size()));
  out += text;
  for (const PayloadBuffer& buffer : payload.buffers) {
    std::visit(
        [&out](const auto& v) {
          out.append(reinterpret_cast<const char*>(v.data()),
                     v.size() * sizeof(typename std::decay_t<decltype(v)>::value_type));
        },
        buffer.data);
    out.resize(PadTo4(out.size()), '\0');
  }
  return out;
}

FramePayload DecodeFramePayload(std::string_view bytes, const std::string& source) {
  if (bytes.size() < kPrefixBytes || bytes.substr(0, 4) != kFramePayloadMagic) {
    throw ParseError(source, "bytes 0..3", "expected the magic \"FSVF\" of a viewer frame");
  }
  const uint32_t version = ReadU32(bytes, 4);
  if (version != kFramePayloadVersion) {
    throw ParseError(source, "bytes 4..7", fmt::format("expected version {}, got {}",
                                                       kFramePayloadVersion, version));
  }
  const size_t header_bytes = ReadU32(bytes, 8);
  if (header_bytes % 4 != 0 || kPrefixBytes + header_bytes > bytes.size()) {
    throw ParseError(source, "bytes 8..11",
                     fmt::format("header length {} must be a multiple of 4 within the {} bytes",
                                 header_bytes, bytes.size()));
  }
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.substr(kPrefixBytes, header_bytes));
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(source, "header", std::string("expected JSON: ") + e.what());
  }
  const size_t data_start = kPrefixBytes + header_bytes;
  FramePayload payload;
  JsonReader root(header, source);
  for (const JsonReader& entry : root.Array("buffers")) {
    PayloadBuffer buffer;
    buffer.name = entry.Get<std::string>("name");
    buffer.components = entry.Get<int>("components");
    const std::string type = entry.Get<std::string>("type");
    const size_t count = entry.Get<size_t>("count"), offset = entry.Get<size_t>("offset");
    const size_t size = type == "float32" || type == "uint32" ? 4 : type == "uint8" ? 1 : 0;
    if (size == 0) entry.Fail("type", "expected float32, uint32 or uint8, got " + type);
    if (buffer.components < 1) entry.Fail("components", "expected >= 1");
    const size_t values = count * static_cast<size_t>(buffer.components);
    if (offset % 4 != 0 || data_start + offset + values * size > bytes.size()) {
      entry.Fail("offset", fmt::format("the buffer ({} bytes at {}) must start at a multiple of 4 "
                                       "and lie within the payload", values * size, offset));
    }
    const size_t at = data_start + offset;
    if (type == "float32") buffer.data = CopyValues<float>(bytes, at, values);
    if (type == "uint32") buffer.data = CopyValues<uint32_t>(bytes, at, values);
    if (type == "uint8") buffer.data = CopyValues<uint8_t>(bytes, at, values);
    payload.buffers.push_back(std::move(buffer));
  }
  header.erase("buffers");
  payload.header = std::move(header);
  return payload;
}

}  // namespace footscan
