// NumPy .npy arrays and .npz archives (a zip of .npy members, stored or deflated), read with
// libzip. The reader treats the file as untrusted: every header field and every size is
// checked against the member's real length before anything is allocated, and errors
// (ParseError) name the file, the key and the byte offset.
//
//   NpzReader npz("model.npz");
//   NpyArray a = npz.Read("v_template");       // dtype, shape, C-order bytes
//   std::vector<double> v = a.ToDoubles();
//   NpzWriter out;  out.Add("x", NpyArray::FromDoubles({2, 3}, values));  out.Write("x.npz");
//
// Format: https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html (versions
// 1.0, 2.0, 3.0; little-endian or single-byte dtypes; fortran_order True is converted to C
// order on reading).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace footscan {

enum class NpyDtype { kFloat32, kFloat64, kInt32, kInt64, kUInt32, kUInt64, kBool, kUInt8 };

// "<f8", "|b1", ...
std::string NpyDtypeDescr(NpyDtype dtype);
int NpyDtypeSize(NpyDtype dtype);
bool NpyDtypeIsFloat(NpyDtype dtype);

// One array in C (row-major) order.
struct NpyArray {
  NpyDtype dtype = NpyDtype::kFloat64;
  std::vector<int64_t> shape;  // empty for a scalar
  std::vector<uint8_t> data;   // num_elements() * element size, little-endian

  int64_t num_elements() const;
  std::string ShapeString() const;  // "(266, 3)"
  // Converted values; integers to double exactly up to 2^53.
  std::vector<double> ToDoubles() const;
  // Integer (or bool) arrays as int64; throws InvalidArgument for floats or uint64 > int64.
  std::vector<int64_t> ToInt64s() const;

  static NpyArray FromDoubles(std::vector<int64_t> shape, std::span<const double> values);
  static NpyArray FromInt32s(std::vector<int64_t> shape, std::span<const int32_t> values);
  static NpyArray FromBytes(std::span<const uint8_t> bytes);  // 1-D uint8
};

// Parses one .npy image (header and data). `file` and `key` only name the source in errors.
NpyArray ParseNpy(std::span<const uint8_t> bytes, const std::string& file,
                  const std::string& key);
// Serializes an array as .npy version 1.0 (header padded to 64 bytes, as NumPy does).
std::vector<uint8_t> SerializeNpy(const NpyArray& array);

// Read access to an .npz archive; keys are member names without ".npy".
class NpzReader {
 public:
  explicit NpzReader(const std::filesystem::path& path);  // throws IoError / ParseError
  ~NpzReader();
  NpzReader(const NpzReader&) = delete;
  NpzReader& operator=(const NpzReader&) = delete;

  const std::vector<std::string>& keys() const { return keys_; }
  bool Has(const std::string& key) const;
  // Reads and parses one member; throws NotFound for a missing key, ParseError for bad data.
  NpyArray Read(const std::string& key) const;
  const std::filesystem::path& path() const { return path_; }

 private:
  struct Archive;
  std::filesystem::path path_;
  std::unique_ptr<Archive> archive_;
  std::vector<std::string> keys_;
};

struct NpzWriteOptions {
  bool compress = true;  // deflate members (false: stored)
};

// Collects arrays and writes them as .npz, members in insertion order with a fixed timestamp
// (1980-01-01 00:00), so the same arrays give byte-identical files. The write is atomic.
class NpzWriter {
 public:
  void Add(const std::string& key, NpyArray array);  // throws InvalidArgument on duplicates
  void Write(const std::filesystem::path& path, const NpzWriteOptions& options = {}) const;

 private:
  std::vector<std::pair<std::string, NpyArray>> arrays_;
};

}  // namespace footscan
