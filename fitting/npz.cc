// The .npz half of npz.h: zip archives of .npy members through libzip.
#include "fitting/npz.h"

#include <fmt/format.h>
#include <zip.h>

#include <algorithm>
#include <fcntl.h>
#include <unistd.h>

#include "core/error.h"
#include "core/file_util.h"
#include "fitting/npz_internal.h"

namespace footscan {

namespace {

// Deflate cannot expand data by more than about 1032:1; a member claiming more is corrupt.
constexpr uint64_t kMaxDeflateRatio = 1100;
// The largest member read (a full-body SUPR posedirs in float64 is about 0.5 GiB).
constexpr uint64_t kMaxMemberBytes = 8ull << 30;
// Member data is read in chunks of this size, so memory follows the bytes libzip really
// inflates rather than the size the zip directory claims.
constexpr uint64_t kReadChunkBytes = 16ull << 20;

std::string ZipErrorString(int code) {
  zip_error_t error;
  zip_error_init_with_code(&error, code);
  std::string message = zip_error_strerror(&error);
  zip_error_fini(&error);
  return message;
}


}  // namespace

using namespace npy_internal;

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
  if (stat.size > kMaxMemberBytes) {
    throw ParseError(file, member,
                     fmt::format("zip entry claims {} bytes, more than the {} bytes footscan "
                                 "reads from one member: corrupt archive",
                                 stat.size, kMaxMemberBytes));
  }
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
  const NpyHeader header = ParseHeader(text, file, member);
  bool swap = false;
  NpyArray array;
  array.dtype = ParseDescr(header.descr, swap, file, member);
  array.shape = header.shape;
  const int element_size = NpyDtypeSize(array.dtype);
  CheckedElementCount(header, element_size, stat.size - data_offset, data_offset, file, member);
  // Validated: the data is exactly the rest of the member; read it in place, a chunk at a
  // time (a directory entry may still lie about the inflated size).
  const uint64_t data_size = stat.size - data_offset;
  while (array.data.size() < data_size) {
    const uint64_t done = array.data.size();
    array.data.resize(done + std::min(kReadChunkBytes, data_size - done));
    read_exactly(array.data.data() + done, array.data.size() - done, data_offset + done);
  }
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
