#include "fitting/npz.h"

#include <fmt/format.h>
#include <zip.h>

#include <algorithm>
#include <cctype>
#include <bit>
#include <cstring>
#include <limits>
#include <fcntl.h>
#include <unistd.h>

#include "core/error.h"
#include "core/file_util.h"

namespace footscan {

namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;
// Deflate cannot expand data by more than about 1032:1; a member claiming more is corrupt.
constexpr uint64_t kMaxDeflateRatio = 1100;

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

// The header dictionary of a .npy file, e.g. {'descr': '<f8', 'fortran_order': False,
// 'shape': (266, 3), }, parsed by a small recursive-descent reader of that literal subset.
struct NpyHeader {
  std::string descr;
  bool fortran_order = false;
  std::vector<int64_t> shape;
};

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

// The prefix of a .npy image: magic, version, header length; returns the data offset.
struct NpyPrefix {
  size_t header_offset = 0;
  size_t header_length = 0;
};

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

std::string ZipErrorString(int code) {
  zip_error_t error;
  zip_error_init_with_code(&error, code);
  std::string message = zip_error_strerror(&error);
  zip_error_fini(&error);
  return message;
}

}  // namespace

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
  std::memcpy(array.data.data(), values.data(), array.data.size());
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
  std::memcpy(array.data.data(), values.data(), array.data.size());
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
  const NpyHeader header = HeaderParser(text, file, field).Parse();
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

// ---------------------------------------------------------------------------------------
// NpzReader

struct NpzReader::Archive {
  zip_t* zip = nullptr;
  uint64_t file_size = 0;
  ~Archive() {
    if (zip != nullptr) zip_discard(zip);
  }
};

NpzReader::NpzReader(const std::filesystem::path& path)
    : path_(path), archive_(std::make_unique<Archive>()) {
  std::error_code ec;
  archive_->file_size = std::filesystem::file_size(path, ec);
  if (ec) throw IoError(fmt::format("{}: cannot open: {}", path.string(), ec.message()));
  int code = 0;
  archive_->zip = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code);
  if (archive_->zip == nullptr) {
    throw ParseError(path.string(), "",
                     fmt::format("not a readable .npz (zip) archive: {}", ZipErrorString(code)));
  }
  const zip_int64_t count = zip_get_num_entries(archive_->zip, 0);
  for (zip_int64_t i = 0; i < count; ++i) {
    const char* name = zip_get_name(archive_->zip, i, ZIP_FL_ENC_RAW);
    if (name == nullptr) continue;
    std::string key = name;
    if (key.size() > 4 && key.ends_with(".npy")) key.resize(key.size() - 4);
    keys_.push_back(key);
  }
}

NpzReader::~NpzReader() = default;

bool NpzReader::Has(const std::string& key) const {
  return std::find(keys_.begin(), keys_.end(), key) != keys_.end();
}

NpyArray NpzReader::Read(const std::string& key) const {
  const std::string file = path_.string();
  const std::string member = key + ".npy";
  const zip_int64_t index = zip_name_locate(archive_->zip, member.c_str(), ZIP_FL_ENC_RAW);
  if (index < 0) {
    std::string present;
    for (const std::string& k : keys_) present += (present.empty() ? "" : ", ") + k;
    throw NotFound(fmt::format("{}: no array '{}' in the archive (it holds: {})", file, key,
                               present));
  }
  zip_stat_t stat;
  if (zip_stat_index(archive_->zip, index, 0, &stat) != 0 || !(stat.valid & ZIP_STAT_SIZE) ||
      !(stat.valid & ZIP_STAT_COMP_SIZE)) {
    throw ParseError(file, member, "cannot read the zip directory entry");
  }
  // The sizes in the zip directory are untrusted too: bound them by the file's size.
  const bool stored = (stat.valid & ZIP_STAT_COMP_METHOD) && stat.comp_method == ZIP_CM_STORE;
  if (stat.comp_size > archive_->file_size ||
      stat.size > (stored ? stat.comp_size : stat.comp_size * kMaxDeflateRatio + 1024)) {
    throw ParseError(file, member,
                     fmt::format("zip entry claims {} bytes ({} compressed) in a file of {} "
                                 "bytes: corrupt archive",
                                 stat.size, stat.comp_size, archive_->file_size));
  }
  zip_file_t* handle = zip_fopen_index(archive_->zip, index, 0);
  if (handle == nullptr) {
    throw ParseError(file, member, fmt::format("cannot open: {}", zip_strerror(archive_->zip)));
  }
  std::unique_ptr<zip_file_t, int (*)(zip_file_t*)> closer(handle, &zip_fclose);
  auto read_exactly = [&](uint8_t* out, uint64_t size, uint64_t offset) {
    uint64_t done = 0;
    while (done < size) {
      const zip_int64_t n = zip_fread(handle, out + done, size - done);
      if (n <= 0) {
        throw ParseError(file, member,
                         fmt::format("byte offset {}: truncated or corrupt data ({})",
                                     offset + done, zip_file_strerror(handle)));
      }
      done += static_cast<uint64_t>(n);
    }
  };
  // Read and check the header before allocating the data.
  std::vector<uint8_t> bytes(std::min<uint64_t>(stat.size, 12));
  read_exactly(bytes.data(), bytes.size(), 0);
  const NpyPrefix prefix = ParsePrefix(bytes, file, member);
  const uint64_t data_offset = prefix.header_offset + prefix.header_length;
  if (data_offset > stat.size) {
    throw ParseError(file, member,
                     fmt::format("byte offset 8: header length {} exceeds the member size {}",
                                 prefix.header_length, stat.size));
  }
  bytes.resize(data_offset);
  if (data_offset > 12) read_exactly(bytes.data() + 12, data_offset - 12, 12);
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()) + prefix.header_offset,
                              prefix.header_length);
  const NpyHeader header = HeaderParser(text, file, member).Parse();
  bool swap = false;
  NpyArray array;
  array.dtype = ParseDescr(header.descr, swap, file, member);
  array.shape = header.shape;
  const int element_size = NpyDtypeSize(array.dtype);
  CheckedElementCount(header, element_size, stat.size - data_offset, data_offset, file, member);
  // Validated: the data is exactly the rest of the member; read it in place.
  array.data.resize(stat.size - data_offset);
  read_exactly(array.data.data(), array.data.size(), data_offset);
  // Reading past the end lets libzip check the CRC and reports data beyond the declared size.
  uint8_t extra;
  if (zip_fread(handle, &extra, 1) != 0) {
    throw ParseError(file, member,
                     fmt::format("byte offset {}: corrupt member (CRC or size mismatch: {})",
                                 stat.size, zip_file_strerror(handle)));
  }
  if (swap) SwapBytes(array.data, element_size);
  if (header.fortran_order && array.shape.size() > 1) {
    array.data = FortranToC(array.data, array.shape, element_size);
  }
  return array;
}

// ---------------------------------------------------------------------------------------
// NpzWriter

void NpzWriter::Add(const std::string& key, NpyArray array) {
  for (const auto& [existing, unused] : arrays_) {
    if (existing == key) throw InvalidArgument(fmt::format("NpzWriter: duplicate key '{}'", key));
  }
  arrays_.emplace_back(key, std::move(array));
}

void NpzWriter::Write(const std::filesystem::path& path, const NpzWriteOptions& options) const {
  if (arrays_.empty()) {
    throw InvalidArgument(fmt::format("{}: an .npz needs at least one array", path.string()));
  }
  const std::filesystem::path temp =
      path.string() + fmt::format(".tmp-{}", static_cast<long>(getpid()));
  std::filesystem::remove(temp);
  int code = 0;
  zip_t* zip = zip_open(temp.c_str(), ZIP_CREATE | ZIP_EXCL, &code);
  if (zip == nullptr) {
    throw IoError(fmt::format("{}: cannot create: {}", temp.string(), ZipErrorString(code)));
  }
  // libzip reads the buffers at zip_close, so they must outlive it.
  std::vector<std::vector<uint8_t>> images;
  images.reserve(arrays_.size());
  auto fail = [&](const std::string& what) {
    const std::string message = fmt::format("{}: {}: {}", path.string(), what, zip_strerror(zip));
    zip_discard(zip);
    std::filesystem::remove(temp);
    throw IoError(message);
  };
  for (const auto& [key, array] : arrays_) {
    images.push_back(SerializeNpy(array));
    zip_source_t* source = zip_source_buffer(zip, images.back().data(), images.back().size(), 0);
    if (source == nullptr) fail("cannot add " + key);
    const zip_int64_t index = zip_file_add(zip, (key + ".npy").c_str(), source, ZIP_FL_ENC_UTF_8);
    if (index < 0) {
      zip_source_free(source);
      fail("cannot add " + key);
    }
    const zip_int32_t method = options.compress ? ZIP_CM_DEFLATE : ZIP_CM_STORE;
    // Fixed DOS timestamp 1980-01-01 00:00:00 for byte-identical output.
    if (zip_set_file_compression(zip, index, method, options.compress ? 6 : 0) != 0 ||
        zip_file_set_dostime(zip, index, 0, (1 << 5) | 1, 0) != 0) {
      fail("cannot set the attributes of " + key);
    }
  }
  if (zip_close(zip) != 0) fail("cannot write");
  // libzip does not fsync; do it before the rename makes the file visible.
  const int fd = ::open(temp.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::filesystem::remove(temp);
    throw IoError(fmt::format("{}: cannot rename the temporary file: {}", path.string(),
                              ec.message()));
  }
  SyncDirectory(path.has_parent_path() ? path.parent_path() : std::filesystem::path("."));
}

}  // namespace footscan
