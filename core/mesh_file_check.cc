#include "core/mesh_file_check.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <locale>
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

namespace {

// One OBJ line as OpenMesh 9's _OBJReader_ reads it: trimmed of " \t\r\n", skipped when empty
// or starting with '#' or another space character, then read with an istream (keyword and
// numbers separated by any isspace() character). False for a skipped line.
bool ReadObjLine(std::string_view raw, std::istringstream& stream, std::string& keyword) {
  const size_t first = raw.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return false;
  const size_t last = raw.find_last_not_of(" \t\r\n");
  const std::string_view line = raw.substr(first, last - first + 1);
  if (line[0] == '#' || std::isspace(static_cast<unsigned char>(line[0]))) return false;
  stream.clear();
  stream.str(std::string(line));
  keyword.clear();
  stream >> keyword;
  return true;
}

// Reads three floats as OpenMesh does (operator>> in the classic locale); false if they are
// not all there.
bool ReadThreeFloats(std::istringstream& stream, float (&v)[3]) {
  stream >> v[0] >> v[1] >> v[2];
  return !stream.fail();
}

constexpr const char* kObjKinds[3] = {"vertex", "texture coordinate", "normal"};

// The indices of one face line ("v", "v/t", "v//n" or "v/t/n" per corner): each a whole
// non-zero integer referring to an element defined before it.
template <typename Fail>
void CheckObjFace(std::istringstream& stream, const int64_t (&defined)[3], const Fail& fail) {
  std::string corner;
  while (stream >> corner) {
    std::string_view token = corner;
    for (int part = 0; part < 3 && !token.empty(); ++part) {
      const size_t slash = token.find('/');
      const std::string_view number = token.substr(0, slash);
      token = slash == std::string_view::npos ? std::string_view() : token.substr(slash + 1);
      if (number.empty() && part > 0) continue;  // "v//n" has no texture index
      int64_t index = 0;
      const auto [ptr, ec] = std::from_chars(number.data(), number.data() + number.size(), index);
      if (ec != std::errc() || ptr != number.data() + number.size() || index == 0 ||
          index > defined[part] || index < -defined[part]) {
        fail(fmt::format("face {} index '{}' must be a non-zero integer referring to one of the "
                         "{} {}s defined before it (1..{}, or -1..-{} from the last)",
                         kObjKinds[part], std::string(number), defined[part], kObjKinds[part],
                         defined[part], defined[part]));
      }
    }
  }
}

}  // namespace

void CheckObjIndices(std::string_view contents, const std::string& file) {
  int64_t defined[3] = {0, 0, 0};  // v, vt, vn seen so far
  size_t offset = 0, line_number = 0;
  std::istringstream stream;
  stream.imbue(std::locale::classic());
  std::string key;
  auto fail = [&](const std::string& what) {
    throw ParseError(file, fmt::format("line {} (byte offset {})", line_number, offset), what);
  };
  while (offset < contents.size()) {
    ++line_number;
    size_t end = contents.find('\n', offset);
    if (end == std::string_view::npos) end = contents.size();
    if (ReadObjLine(contents.substr(offset, end - offset), stream, key)) {
      float xyz[3];
      if (key == "v" || key == "vn" || key == "vc") {
        // OpenMesh skips a "v" line whose x y z do not read, yet counts it when it resolves
        // face indices: every later vertex index then points one past its vertex, and
        // set_normal wrote past the normal array (heap overflow, found by fuzz/mesh_obj_fuzz).
        if (!ReadThreeFloats(stream, xyz)) {
          fail(fmt::format("a '{}' line must start with three numbers", key));
        }
        // "v x y z r g b" and "vc r g b": OpenMesh converts a colour to bytes by r * 255,
        // undefined behaviour outside [0, 1] (found by fuzz/mesh_obj_fuzz).
        float rgb[3];
        const bool colour = key == "vc" || (key == "v" && ReadThreeFloats(stream, rgb));
        if (key == "vc") std::copy(xyz, xyz + 3, rgb);
        for (int k = 0; colour && k < 3; ++k) {
          if (!(rgb[k] >= 0.0f && rgb[k] <= 1.0f)) {
            fail(fmt::format("vertex colour component '{}' must be a number in [0, 1]", rgb[k]));
          }
        }
        if (key == "v") ++defined[0];
        if (key == "vn") ++defined[2];
      } else if (key == "vt") {
        ++defined[1];
      } else if (key == "f") {
        CheckObjFace(stream, defined, fail);
      }
    }
    offset = end + 1;
  }
}

}  // namespace footscan
