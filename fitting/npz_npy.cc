// The .npy half of npz.h: dtypes, header parsing and validation, serialization.
#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "fitting/npz.h"
#include "fitting/npz_internal.h"

namespace footscan {

// Arrays are stored little-endian and copied as host values.
static_assert(std::endian::native == std::endian::little,
              "footscan's npz code assumes a little-endian host");

namespace npy_internal {


struct DtypeInfo {
  NpyDtype dtype;
  char kind;  // 'f', 'i', 'u', 'b'
  int size;
};

constexpr DtypeInfo kDtypes[] = {
    {NpyDtype::kFloat32, 'f', 4}, {NpyDtype::kFloat64, 'f', 8}, {NpyDtype::kInt32, 'i', 4},
    {NpyDtype::kInt64, 'i', 8},   {NpyDtype::kUInt32, 'u', 4},  {NpyDtype::kUInt64, 'u', 8},
    {NpyDtype::kBool, 'b', 1},    {NpyDtype::kUInt8, 'u', 1},
};

const DtypeInfo& Info(NpyDtype dtype) {
  for (const DtypeInfo& info : kDtypes) {
    if (info.dtype == dtype) return info;
  }
  throw InvalidArgument("unknown NpyDtype");
}

// Reads the literal subset of Python that .npy headers use (a dict of strings, booleans and a
// tuple of integers) by recursive descent.
class HeaderParser {
 public:
  HeaderParser(std::string_view text, const std::string& file, const std::string& field)
      : text_(text), file_(file), field_(field) {}

  NpyHeader Parse() {
    NpyHeader header;
    bool has_descr = false, has_order = false, has_shape = false;
    Expect('{');
    while (true) {
      SkipSpace();
      if (Peek() == '}') break;
      const std::string key = ParseString();
      Expect(':');
      if (key == "descr") {
        header.descr = ParseString();
        has_descr = true;
      } else if (key == "fortran_order") {
        header.fortran_order = ParseBool();
        has_order = true;
      } else if (key == "shape") {
        header.shape = ParseShape();
        has_shape = true;
      } else {
        Fail(fmt::format("unknown header key '{}'", key));
      }
      SkipSpace();
      if (Peek() == ',') ++pos_;
    }
    if (!has_descr || !has_order || !has_shape) {
      Fail("header needs 'descr', 'fortran_order' and 'shape'");
    }
    return header;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw ParseError(file_, field_,
                     fmt::format("bad .npy header at header byte {}: {} (header: {})", pos_, what,
                                 std::string(text_.substr(0, 200))));
  }
  void SkipSpace() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\n')) ++pos_;
  }
  char Peek() {
    SkipSpace();
    if (pos_ >= text_.size()) Fail("unexpected end");
    return text_[pos_];
  }
  void Expect(char c) {
    if (Peek() != c) Fail(fmt::format("expected '{}'", c));
    ++pos_;
  }
  std::string ParseString() {
    const char quote = Peek();
    if (quote != '\'' && quote != '"') Fail("expected a quoted string");
    const size_t end = text_.find(quote, pos_ + 1);
    if (end == std::string_view::npos) Fail("unterminated string");
    std::string value(text_.substr(pos_ + 1, end - pos_ - 1));
    pos_ = end + 1;
    return value;
  }
  bool ParseBool() {
    Peek();
    if (text_.substr(pos_, 4) == "True") {
      pos_ += 4;
      return true;
    }
    if (text_.substr(pos_, 5) == "False") {
      pos_ += 5;
      return false;
    }
    Fail("expected True or False");
  }
  std::vector<int64_t> ParseShape() {
    Expect('(');
    std::vector<int64_t> shape;
    while (Peek() != ')') {
      if (!std::isdigit(static_cast<unsigned char>(text_[pos_]))) Fail("expected a dimension");
      int64_t value = 0;
      while (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) {
        if (value > (std::numeric_limits<int64_t>::max() - 9) / 10) Fail("dimension too large");
        value = value * 10 + (text_[pos_++] - '0');
      }
      shape.push_back(value);
      if (Peek() == ',') ++pos_;
      if (shape.size() > 32) Fail("more than 32 dimensions");
    }
    ++pos_;
    return shape;
  }

  std::string_view text_;
  const std::string& file_;
  const std::string& field_;
  size_t pos_ = 0;
};

// Maps a descr such as '<f8' to a dtype; sets swap for big-endian data.
NpyDtype ParseDescr(const std::string& descr, bool& swap, const std::string& file,
                    const std::string& field) {
  if (descr.size() >= 2) {
    const char order = descr[0];
    const char kind = descr[1];
    int size = 0;
    try {
      size = std::stoi(descr.substr(2));
    } catch (const std::exception&) {
      size = 0;
    }
    if (order == '<' || order == '>' || order == '|' || order == '=') {
      for (const DtypeInfo& info : kDtypes) {
        if (info.kind == kind && info.size == size && descr.size() == 3) {
          swap = order == '>' && size > 1;
          return info.dtype;
        }
      }
    }
  }
  const std::string hint = descr.find('O') != std::string::npos
                               ? " (Python objects: convert the file with "
                                 "tools/scripts/convert_supr_npy.py)"
                               : "";
  throw ParseError(file, field,
                   fmt::format("unsupported dtype '{}': expected one of <f4 <f8 <i4 <i8 <u4 <u8 "
                               "|b1 |u1{}",
                               descr, hint));
}

// Reorders a Fortran-order (column-major) element buffer to C order.
std::vector<uint8_t> FortranToC(const std::vector<uint8_t>& in, const std::vector<int64_t>& shape,
                                int element_size) {
  std::vector<uint8_t> out(in.size());
  const size_t n = shape.size();
  int64_t count = 1;
  for (int64_t d : shape) count *= d;
  std::vector<int64_t> index(n, 0), fortran_stride(n, 1);
  for (size_t k = 1; k < n; ++k) fortran_stride[k] = fortran_stride[k - 1] * shape[k - 1];
  for (int64_t c = 0; c < count; ++c) {
    int64_t f = 0;
    for (size_t k = 0; k < n; ++k) f += index[k] * fortran_stride[k];
    std::memcpy(out.data() + c * element_size, in.data() + f * element_size, element_size);
    for (size_t k = n; k-- > 0;) {  // C-order increment, last index fastest
      if (++index[k] < shape[k]) break;
      index[k] = 0;
    }
  }
  return out;
}

void SwapBytes(std::vector<uint8_t>& data, int element_size) {
  for (size_t i = 0; i + element_size <= data.size(); i += element_size) {
    std::reverse(data.begin() + i, data.begin() + i + element_size);
  }
}

template <typename T>
T Load(const uint8_t* p) {
  T value;
  std::memcpy(&value, p, sizeof(T));
  return value;
}


NpyPrefix ParsePrefix(std::span<const uint8_t> bytes, const std::string& file,
                      const std::string& field) {
  if (bytes.size() < 10 || std::memcmp(bytes.data(), kMagic, kMagicSize) != 0) {
    throw ParseError(file, field, "byte offset 0: not a .npy array (no \\x93NUMPY magic)");
  }
  const int major = bytes[6];
  NpyPrefix prefix;
  if (major == 1) {
    prefix.header_offset = 10;
    prefix.header_length = bytes[8] | (bytes[9] << 8);
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw ParseError(file, field, "byte offset 8: truncated header");
    prefix.header_offset = 12;
    prefix.header_length = static_cast<size_t>(Load<uint32_t>(bytes.data() + 8));
  } else {
    throw ParseError(file, field,
                     fmt::format("byte offset 6: .npy version {}.{} (expected 1, 2 or 3)", major,
                                 static_cast<int>(bytes[7])));
  }
  return prefix;
}

// Checks the header against the total size and returns the element count (no allocation).
int64_t CheckedElementCount(const NpyHeader& header, int element_size, uint64_t data_bytes,
                            size_t data_offset, const std::string& file,
                            const std::string& field) {
  int64_t count = 1;
  for (int64_t d : header.shape) {
    if (d != 0 && count > std::numeric_limits<int64_t>::max() / element_size / d) {
      count = -1;
      break;
    }
    count *= d;
  }
  if (count < 0 || static_cast<uint64_t>(count) * element_size != data_bytes) {
    NpyArray shape_only;
    shape_only.shape = header.shape;
    const std::string shape = shape_only.ShapeString();
    throw ParseError(file, field,
                     fmt::format("byte offset {}: shape {} of '{}' needs {} bytes of data, the "
                                 "member holds {}",
                                 data_offset, shape, header.descr,
                                 count < 0 ? std::string("more than 2^63")
                                           : std::to_string(count * element_size),
                                 data_bytes));
  }
  return count;
}

NpyHeader ParseHeader(std::string_view text, const std::string& file, const std::string& field) {
  return HeaderParser(text, file, field).Parse();
}

}  // namespace npy_internal

using namespace npy_internal;

std::string NpyDtypeDescr(NpyDtype dtype) {
  const DtypeInfo& info = Info(dtype);
  return fmt::format("{}{}{}", info.size == 1 ? '|' : '<', info.kind, info.size);
}

int NpyDtypeSize(NpyDtype dtype) { return Info(dtype).size; }

bool NpyDtypeIsFloat(NpyDtype dtype) { return Info(dtype).kind == 'f'; }

int64_t NpyArray::num_elements() const {
  int64_t count = 1;
  for (int64_t d : shape) count *= d;
  return count;
}

std::string NpyArray::ShapeString() const {
  std::string text = "(";
  for (size_t k = 0; k < shape.size(); ++k) {
    text += (k ? ", " : "") + std::to_string(shape[k]);
  }
  return text + (shape.size() == 1 ? ",)" : ")");
}

std::vector<double> NpyArray::ToDoubles() const {
  const int64_t n = num_elements();
  std::vector<double> values(n);
  const uint8_t* p = data.data();
  for (int64_t i = 0; i < n; ++i) {
    switch (dtype) {
      case NpyDtype::kFloat32: values[i] = Load<float>(p + 4 * i); break;
      case NpyDtype::kFloat64: values[i] = Load<double>(p + 8 * i); break;
      case NpyDtype::kInt32: values[i] = Load<int32_t>(p + 4 * i); break;
      case NpyDtype::kInt64: values[i] = static_cast<double>(Load<int64_t>(p + 8 * i)); break;
      case NpyDtype::kUInt32: values[i] = Load<uint32_t>(p + 4 * i); break;
      case NpyDtype::kUInt64: values[i] = static_cast<double>(Load<uint64_t>(p + 8 * i)); break;
      case NpyDtype::kBool:
      case NpyDtype::kUInt8: values[i] = p[i]; break;
    }
  }
  return values;
}

std::vector<int64_t> NpyArray::ToInt64s() const {
  if (NpyDtypeIsFloat(dtype)) {
    throw InvalidArgument(fmt::format("array of dtype {} is not an integer array",
                                      NpyDtypeDescr(dtype)));
  }
  const int64_t n = num_elements();
  std::vector<int64_t> values(n);
  const uint8_t* p = data.data();
  for (int64_t i = 0; i < n; ++i) {
    switch (dtype) {
      case NpyDtype::kInt32: values[i] = Load<int32_t>(p + 4 * i); break;
      case NpyDtype::kInt64: values[i] = Load<int64_t>(p + 8 * i); break;
      case NpyDtype::kUInt32: values[i] = Load<uint32_t>(p + 4 * i); break;
      case NpyDtype::kUInt64: {
        const uint64_t value = Load<uint64_t>(p + 8 * i);
        if (value > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
          throw InvalidArgument(fmt::format("uint64 value {} at element {} exceeds int64", value, i));
        }
        values[i] = static_cast<int64_t>(value);
        break;
      }
      default: values[i] = p[i]; break;
    }
  }
  return values;
}

NpyArray NpyArray::FromDoubles(std::vector<int64_t> shape, std::span<const double> values) {
  NpyArray array;
  array.dtype = NpyDtype::kFloat64;
  array.shape = std::move(shape);
  if (array.num_elements() != static_cast<int64_t>(values.size())) {
    throw InvalidArgument(fmt::format("NpyArray::FromDoubles: shape {} needs {} values, got {}",
                                      array.ShapeString(), array.num_elements(), values.size()));
  }
  array.data.resize(values.size() * sizeof(double));
  if (!values.empty()) std::memcpy(array.data.data(), values.data(), array.data.size());
  return array;
}

NpyArray NpyArray::FromInt32s(std::vector<int64_t> shape, std::span<const int32_t> values) {
  NpyArray array;
  array.dtype = NpyDtype::kInt32;
  array.shape = std::move(shape);
  if (array.num_elements() != static_cast<int64_t>(values.size())) {
    throw InvalidArgument(fmt::format("NpyArray::FromInt32s: shape {} needs {} values, got {}",
                                      array.ShapeString(), array.num_elements(), values.size()));
  }
  array.data.resize(values.size() * sizeof(int32_t));
  if (!values.empty()) std::memcpy(array.data.data(), values.data(), array.data.size());
  return array;
}

NpyArray NpyArray::FromBytes(std::span<const uint8_t> bytes) {
  NpyArray array;
  array.dtype = NpyDtype::kUInt8;
  array.shape = {static_cast<int64_t>(bytes.size())};
  array.data.assign(bytes.begin(), bytes.end());
  return array;
}

NpyArray ParseNpy(std::span<const uint8_t> bytes, const std::string& file,
                  const std::string& key) {
  const std::string field = key + ".npy";
  const NpyPrefix prefix = ParsePrefix(bytes, file, field);
  const size_t data_offset = prefix.header_offset + prefix.header_length;
  if (prefix.header_length > bytes.size() || data_offset > bytes.size()) {
    throw ParseError(file, field,
                     fmt::format("byte offset 8: header length {} exceeds the member size {}",
                                 prefix.header_length, bytes.size()));
  }
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()) + prefix.header_offset,
                              prefix.header_length);
  const NpyHeader header = ParseHeader(text, file, field);
  bool swap = false;
  NpyArray array;
  array.dtype = ParseDescr(header.descr, swap, file, field);
  array.shape = header.shape;
  const int element_size = NpyDtypeSize(array.dtype);
  CheckedElementCount(header, element_size, bytes.size() - data_offset, data_offset, file,
                      field);
  array.data.assign(bytes.begin() + data_offset, bytes.end());
  if (swap) SwapBytes(array.data, element_size);
  if (header.fortran_order && array.shape.size() > 1) {
    array.data = FortranToC(array.data, array.shape, element_size);
  }
  return array;
}

std::vector<uint8_t> SerializeNpy(const NpyArray& array) {
  if (static_cast<int64_t>(array.data.size()) != array.num_elements() * NpyDtypeSize(array.dtype)) {
    throw InvalidArgument(fmt::format("SerializeNpy: {} bytes for shape {} of {}",
                                      array.data.size(), array.ShapeString(),
                                      NpyDtypeDescr(array.dtype)));
  }
  std::string header = fmt::format("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
                                   NpyDtypeDescr(array.dtype), array.ShapeString());
  // NumPy pads with spaces so that magic + length + header + '\n' is a multiple of 64.
  const size_t unpadded = kMagicSize + 4 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  if (header.size() > 65535) throw InvalidArgument("SerializeNpy: shape too long for v1.0");
  std::vector<uint8_t> bytes(kMagicSize + 4 + header.size() + array.data.size());
  std::memcpy(bytes.data(), kMagic, kMagicSize);
  bytes[6] = 1;
  bytes[7] = 0;
  bytes[8] = header.size() & 0xff;
  bytes[9] = (header.size() >> 8) & 0xff;
  std::memcpy(bytes.data() + 10, header.data(), header.size());
  if (!array.data.empty()) {
    std::memcpy(bytes.data() + 10 + header.size(), array.data.data(), array.data.size());
  }
  return bytes;
}

}  // namespace footscan
