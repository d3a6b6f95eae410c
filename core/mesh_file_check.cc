#include "core/mesh_file_check.h"

#include <fmt/format.h>

#include <charconv>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"

namespace footscan {

namespace {

// Byte size of a PLY scalar type, 0 if unknown.
int PlyTypeSize(std::string_view type) {
  static constexpr std::pair<std::string_view, int> kTypes[] = {
      {"char", 1},    {"uchar", 1},  {"int8", 1},    {"uint8", 1},  {"short", 2},
      {"ushort", 2},  {"int16", 2},  {"uint16", 2},  {"int", 4},    {"uint", 4},
      {"int32", 4},   {"uint32", 4}, {"float", 4},   {"float32", 4}, {"double", 8},
      {"float64", 8},
  };
  for (const auto& [name, size] : kTypes) {
    if (name == type) return size;
  }
  return 0;
}

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  uint64_t min_binary_bytes = 0;  // per record: scalars plus list counts (lists may be empty)
  uint64_t properties = 0;
  size_t line = 0;
};

std::vector<std::string_view> Words(std::string_view line) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

}  // namespace

void CheckPlyHeader(std::string_view contents, const std::string& file) {
  size_t offset = 0, line_number = 0;
  auto fail = [&](const std::string& what) {
    throw ParseError(file, fmt::format("line {} (byte offset {})", line_number, offset), what);
  };
  bool binary = false, have_format = false;
  std::vector<PlyElement> elements;
  while (true) {
    ++line_number;
    if (offset >= contents.size() || offset >= kMaxPlyHeaderBytes) {
      fail(fmt::format("no end_header line in the first {} bytes: truncated or not a PLY file",
                       std::min(contents.size(), kMaxPlyHeaderBytes)));
    }
    const size_t end = contents.find('\n', offset);
    if (end == std::string_view::npos) fail("no end_header line: truncated header");
    const std::string_view line = contents.substr(offset, end - offset);
    const std::vector<std::string_view> w = Words(line);
    if (line_number == 1) {
      if (w.size() != 1 || w[0] != "ply") fail("expected 'ply' (the PLY magic)");
    } else if (w.empty() || w[0] == "comment" || w[0] == "obj_info") {
    } else if (w[0] == "format") {
      if (w.size() != 3 || w[2] != "1.0" ||
          (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian")) {
        fail("expected 'format ascii|binary_little_endian|binary_big_endian 1.0'");
      }
      binary = w[1] != "ascii";
      have_format = true;
    } else if (w[0] == "element") {
      uint64_t count = 0;
      const auto [ptr, ec] =
          w.size() == 3 ? std::from_chars(w[2].data(), w[2].data() + w[2].size(), count)
                        : std::from_chars_result{nullptr, std::errc::invalid_argument};
      if (ec != std::errc() || ptr != w[2].data() + w[2].size()) {
        fail("expected 'element <name> <count>' with a non-negative integer count");
      }
      elements.push_back({std::string(w[1]), count, 0, 0, line_number});
    } else if (w[0] == "property") {
      if (elements.empty()) fail("property before any element");
      PlyElement& element = elements.back();
      const bool list = w.size() == 5 && w[1] == "list";
      if (list ? (PlyTypeSize(w[2]) == 0 || PlyTypeSize(w[3]) == 0)
               : (w.size() != 3 || PlyTypeSize(w[1]) == 0)) {
        fail("expected 'property <type> <name>' or 'property list <count type> <type> <name>' "
             "with PLY types (char, uchar, short, ushort, int, uint, float, double, ...)");
      }
      element.min_binary_bytes += PlyTypeSize(list ? w[2] : w[1]);
      ++element.properties;
    } else if (w[0] == "end_header") {
      offset = end + 1;
      break;
    } else {
      fail(fmt::format("unknown header line '{}'", std::string(line.substr(0, 60))));
    }
    offset = end + 1;
  }
  if (!have_format) fail("the header has no format line");
  // Every record needs at least its minimal bytes: binary scalars, or in ASCII one digit and
  // one separator per property.
  const uint64_t body = contents.size() - offset;
  uint64_t needed = 0;
  for (const PlyElement& element : elements) {
    const uint64_t per_record = binary ? element.min_binary_bytes : 2 * element.properties;
    if (per_record == 0 && element.count > 0) {
      throw ParseError(file, fmt::format("line {}", element.line),
                       fmt::format("element {} declares {} records but no properties",
                                   element.name, element.count));
    }
    if (per_record != 0 && element.count > (body - std::min(needed, body)) / per_record) {
      throw ParseError(file, fmt::format("line {}", element.line),
                       fmt::format("element {} declares {} records of at least {} bytes, but the "
                                   "file has {} bytes after the header (byte offset {})",
                                   element.name, element.count, per_record, body, offset));
    }
    needed += element.count * per_record;
  }
}

void CheckObjIndices(std::string_view contents, const std::string& file) {
  int64_t defined[3] = {0, 0, 0};  // v, vt, vn seen so far
  static constexpr const char* kKinds[3] = {"vertex", "texture coordinate", "normal"};
  size_t offset = 0, line_number = 0;
  while (offset < contents.size()) {
    ++line_number;
    size_t end = contents.find('\n', offset);
    if (end == std::string_view::npos) end = contents.size();
    const std::vector<std::string_view> w = Words(contents.substr(offset, end - offset));
    if (!w.empty()) {
      if (w[0] == "v") {
        ++defined[0];
        // "v x y z r g b": OpenMesh converts the colour to bytes by r * 255, which is undefined
        // behaviour outside [0, 1] (found by fuzz/mesh_obj_fuzz).
        for (size_t k = 4; k < w.size() && k < 7; ++k) {
          double value = 0.0;
          const auto [ptr, ec] = std::from_chars(w[k].data(), w[k].data() + w[k].size(), value);
          if (ec != std::errc() || ptr != w[k].data() + w[k].size() || !(value >= 0.0) ||
              value > 1.0) {
            throw ParseError(file, fmt::format("line {} (byte offset {})", line_number, offset),
                             fmt::format("vertex colour component '{}' must be a number in "
                                         "[0, 1]",
                                         std::string(w[k].substr(0, 40))));
          }
        }
      } else if (w[0] == "vt") ++defined[1];
      else if (w[0] == "vn") ++defined[2];
      else if (w[0] == "f") {
        for (size_t k = 1; k < w.size(); ++k) {
          // "v", "v/t", "v//n" or "v/t/n"
          std::string_view token = w[k];
          for (int part = 0; part < 3 && !token.empty(); ++part) {
            const size_t slash = token.find('/');
            const std::string_view number = token.substr(0, slash);
            token = slash == std::string_view::npos ? std::string_view() : token.substr(slash + 1);
            if (number.empty() && part > 0) continue;  // "v//n" has no texture index
            int64_t index = 0;
            const auto [ptr, ec] =
                std::from_chars(number.data(), number.data() + number.size(), index);
            if (ec != std::errc() || ptr != number.data() + number.size() || index == 0 ||
                index > defined[part] || index < -defined[part]) {
              throw ParseError(
                  file, fmt::format("line {} (byte offset {})", line_number, offset),
                  fmt::format("face {} index '{}' must be a non-zero integer referring to one "
                              "of the {} {}s defined before it (1..{}, or -1..-{} from the last)",
                              kKinds[part], std::string(number), defined[part], kKinds[part],
                              defined[part], defined[part]));
            }
          }
        }
      }
    }
    offset = end + 1;
  }
}

}  // namespace footscan
