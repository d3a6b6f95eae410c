#include "fitting/npz.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <zip.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>

#include <unistd.h>

#include "core/error.h"
#include "core/file_util.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

class NpzTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("footscan_npz_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// A .npy image with a hand-written header, padded like NumPy's.
std::vector<uint8_t> RawNpy(const std::string& dict, std::span<const uint8_t> data, int major = 1) {
  std::string header = dict;
  const size_t prefix = major == 1 ? 10 : 12;
  header.append((64 - (prefix + header.size() + 1) % 64) % 64, ' ');
  header += '\n';
  std::vector<uint8_t> bytes = {0x93, 'N', 'U', 'M', 'P', 'Y', static_cast<uint8_t>(major), 0};
  const uint32_t length = static_cast<uint32_t>(header.size());
  for (size_t k = 0; k < prefix - 8; ++k) bytes.push_back((length >> (8 * k)) & 0xff);
  bytes.insert(bytes.end(), header.begin(), header.end());
  bytes.insert(bytes.end(), data.begin(), data.end());
  return bytes;
}

template <typename T>
std::span<const uint8_t> Bytes(const std::vector<T>& values) {
  return {reinterpret_cast<const uint8_t*>(values.data()), values.size() * sizeof(T)};
}

// Writes members verbatim into a zip with libzip (to craft broken archives).
void WriteRawZip(const fs::path& path,
                 const std::vector<std::pair<std::string, std::vector<uint8_t>>>& members) {
  int code = 0;
  zip_t* zip = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &code);
  ASSERT_NE(zip, nullptr);
  for (const auto& [name, bytes] : members) {
    zip_source_t* source = zip_source_buffer(zip, bytes.data(), bytes.size(), 0);
    ASSERT_GE(zip_file_add(zip, name.c_str(), source, 0), 0);
  }
  ASSERT_EQ(zip_close(zip), 0);
}

TEST_F(NpzTest, RoundTripStoredAndDeflated) {
  std::vector<double> values(2 * 3 * 4);
  std::iota(values.begin(), values.end(), -3.5);
  const std::vector<int32_t> ints = {-1, 0, 1, 2147483647};
  for (bool compress : {false, true}) {
    NpzWriter writer;
    writer.Add("a", NpyArray::FromDoubles({2, 3, 4}, values));
    writer.Add("b", NpyArray::FromInt32s({2, 2}, ints));
    writer.Add("empty", NpyArray::FromDoubles({0, 3}, {}));
    const fs::path path = dir_ / (compress ? "d.npz" : "s.npz");
    writer.Write(path, {.compress = compress});
    const NpzReader reader(path);
    EXPECT_EQ(reader.keys(), (std::vector<std::string>{"a", "b", "empty"}));
    const NpyArray a = reader.Read("a");
    EXPECT_EQ(a.dtype, NpyDtype::kFloat64);
    EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3, 4}));
    EXPECT_EQ(a.ToDoubles(), values);
    const NpyArray b = reader.Read("b");
    EXPECT_EQ(b.dtype, NpyDtype::kInt32);
    EXPECT_EQ(b.ToInt64s(), (std::vector<int64_t>{-1, 0, 1, 2147483647}));
    EXPECT_EQ(reader.Read("empty").num_elements(), 0);
  }
  // Deflate makes this compressible array smaller than the stored copy.
  EXPECT_LT(fs::file_size(dir_ / "d.npz"), fs::file_size(dir_ / "s.npz"));
}

TEST_F(NpzTest, WritingIsDeterministic) {
  std::vector<double> values(1000);
  std::iota(values.begin(), values.end(), 0.25);
  NpzWriter writer;
  writer.Add("x", NpyArray::FromDoubles({10, 100}, values));
  writer.Write(dir_ / "1.npz");
  writer.Write(dir_ / "2.npz");
  EXPECT_EQ(ReadFileToString(dir_ / "1.npz"), ReadFileToString(dir_ / "2.npz"));
  EXPECT_FALSE(fs::exists(dir_ / "1.npz.tmp"));
}

TEST_F(NpzTest, DuplicateAndEmptyAreRejected) {
  NpzWriter writer;
  EXPECT_THROW(writer.Write(dir_ / "none.npz"), InvalidArgument);
  writer.Add("x", NpyArray::FromDoubles({1}, std::vector<double>{1.0}));
  EXPECT_THROW(writer.Add("x", NpyArray::FromDoubles({1}, std::vector<double>{1.0})),
               InvalidArgument);
  EXPECT_THROW(NpyArray::FromDoubles({2, 2}, std::vector<double>{1.0}), InvalidArgument);
}

TEST(NpyTest, SerializedHeaderIsNumpyCompatible) {
  const std::vector<uint8_t> bytes =
      SerializeNpy(NpyArray::FromDoubles({3}, std::vector<double>{1, 2, 3}));
  const size_t header_end = 10 + (bytes[8] | (bytes[9] << 8));
  EXPECT_EQ(header_end % 64, 0u);
  EXPECT_EQ(bytes[header_end - 1], '\n');
  const std::string header(bytes.begin() + 10, bytes.begin() + header_end);
  EXPECT_EQ(header.substr(0, 57), "{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }");
}

TEST(NpyTest, ParsesEveryDtypeAndHeaderVersion) {
  const std::vector<float> f4 = {1.5f, -2.25f};
  const std::vector<int64_t> i8 = {-5, 1LL << 40};
  const std::vector<uint32_t> u4 = {4294967295u, 7u};
  const std::vector<uint64_t> u8 = {3u, 9u};
  const std::vector<uint8_t> b1 = {1, 0};
  for (int major : {1, 2, 3}) {
    const NpyArray a = ParseNpy(
        RawNpy("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }", Bytes(f4), major),
        "mem", "f4");
    EXPECT_EQ(a.dtype, NpyDtype::kFloat32);
    EXPECT_EQ(a.ToDoubles(), (std::vector<double>{1.5, -2.25}));
  }
  EXPECT_EQ(ParseNpy(RawNpy("{'descr': '<i8', 'fortran_order': False, 'shape': (2,), }",
                            Bytes(i8)),
                     "mem", "i8")
                .ToInt64s(),
            (std::vector<int64_t>{-5, 1LL << 40}));
  EXPECT_EQ(ParseNpy(RawNpy("{'descr': '<u4', 'fortran_order': False, 'shape': (2,), }",
                            Bytes(u4)),
                     "mem", "u4")
                .ToInt64s(),
            (std::vector<int64_t>{4294967295LL, 7}));
  EXPECT_EQ(ParseNpy(RawNpy("{'shape': (2,), 'fortran_order': False, 'descr': '<u8'}", Bytes(u8)),
                     "mem", "u8")
                .ToInt64s(),
            (std::vector<int64_t>{3, 9}));
  const NpyArray b = ParseNpy(
      RawNpy("{'descr': '|b1', 'fortran_order': False, 'shape': (2,), }", Bytes(b1)), "m", "b");
  EXPECT_EQ(b.dtype, NpyDtype::kBool);
  EXPECT_EQ(b.ToInt64s(), (std::vector<int64_t>{1, 0}));
  // A 0-d array (shape ()) holds one element.
  const std::vector<double> scalar = {4.0};
  EXPECT_EQ(ParseNpy(RawNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (), }",
                            Bytes(scalar)),
                     "m", "s")
                .ToDoubles(),
            scalar);
}

TEST(NpyTest, FortranOrderAndBigEndianAreConverted) {
  // The 2 x 3 matrix [[0,1,2],[3,4,5]] stored column by column.
  const std::vector<double> fortran = {0, 3, 1, 4, 2, 5};
  const NpyArray a = ParseNpy(
      RawNpy("{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }", Bytes(fortran)), "m",
      "a");
  EXPECT_EQ(a.ToDoubles(), (std::vector<double>{0, 1, 2, 3, 4, 5}));
  // A 2 x 2 x 2 array in Fortran order: element (i, j, k) at i + 2 j + 4 k.
  std::vector<int32_t> cube(8);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) cube[i + 2 * j + 4 * k] = 100 * i + 10 * j + k;
  EXPECT_EQ(ParseNpy(RawNpy("{'descr': '<i4', 'fortran_order': True, 'shape': (2, 2, 2), }",
                            Bytes(cube)),
                     "m", "c")
                .ToInt64s(),
            (std::vector<int64_t>{0, 1, 10, 11, 100, 101, 110, 111}));
  const std::vector<uint8_t> big = {0x3f, 0xf0, 0, 0, 0, 0, 0, 0};  // 1.0 big-endian
  EXPECT_EQ(ParseNpy(RawNpy("{'descr': '>f8', 'fortran_order': False, 'shape': (1,), }", big),
                     "m", "big")
                .ToDoubles(),
            (std::vector<double>{1.0}));
}

void ExpectParseError(const std::vector<uint8_t>& bytes, const std::string& fragment) {
  try {
    ParseNpy(bytes, "file.npz", "key");
    ADD_FAILURE() << "no error, expected one containing '" << fragment << "'";
  } catch (const ParseError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("file.npz"), std::string::npos) << message;
    EXPECT_NE(message.find("key.npy"), std::string::npos) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << message;
  }
}

TEST(NpyTest, BadImagesGiveNamedErrors) {
  const std::vector<double> two = {1, 2};
  ExpectParseError({'n', 'o', 't', ' ', 'n', 'p', 'y', '!', '!', '!', '!'}, "magic");
  ExpectParseError(RawNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }", Bytes(two)),
                   "byte offset 128: shape (3,) of '<f8' needs 24 bytes of data, the member holds 16");
  ExpectParseError(RawNpy("{'descr': '|O', 'fortran_order': False, 'shape': (2,), }", Bytes(two)),
                   "convert_supr_npy.py");
  ExpectParseError(RawNpy("{'descr': '<c16', 'fortran_order': False, 'shape': (1,), }",
                          Bytes(two)),
                   "unsupported dtype");
  ExpectParseError(RawNpy("{'descr': '<f8', 'shape': (2,), }", Bytes(two)), "fortran_order");
  ExpectParseError(RawNpy("{'descr': '<f8', 'fortran_order': Maybe, 'shape': (2,), }",
                          Bytes(two)),
                   "True or False");
  ExpectParseError(
      RawNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999, 99999999999), }",
             Bytes(two)),
      "more than 2^63");
  std::vector<uint8_t> version = RawNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }",
                                        Bytes(two));
  version[6] = 9;
  ExpectParseError(version, "version 9");
  std::vector<uint8_t> long_header = version;
  long_header[6] = 1;
  long_header[8] = 0xff;
  long_header[9] = 0xff;
  ExpectParseError(long_header, "exceeds the member size");
}

TEST_F(NpzTest, HugeShapeInSmallFileIsRejectedBeforeAllocating) {
  const std::vector<double> two = {1, 2};
  const fs::path path = dir_ / "huge.npz";
  WriteRawZip(path, {{"v_template.npy",
                      RawNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000, 3), }",
                             Bytes(two))}});
  const NpzReader reader(path);
  try {
    reader.Read("v_template");
    FAIL() << "expected a ParseError";
  } catch (const ParseError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_NE(message.find("v_template"), std::string::npos) << message;
    EXPECT_NE(message.find("byte offset 128"), std::string::npos) << message;
    EXPECT_NE(message.find("24000000000 bytes"), std::string::npos) << message;
  }
}

// A zip directory whose inflated size lies (larger than the deflate stream really gives, but
// within deflate's ratio and consistent with the .npy shape) is a truncation error at the
// offset where the data ends; the reader reads in chunks, never the claimed size at once.
TEST_F(NpzTest, InflatedSizeThatLiesIsATruncationError) {
  const std::vector<double> half(1000, 0.25);
  const std::vector<uint8_t> member =
      RawNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (2000,), }", Bytes(half));
  const fs::path path = dir_ / "liar.npz";
  WriteRawZip(path, {{"x.npy", member}});
  std::string bytes = ReadFileToString(path);
  // Claim the size the shape needs, in the local header (offset 22) and the central one (24).
  const uint32_t claimed = static_cast<uint32_t>(member.size() + 8000);
  const size_t local = bytes.find("PK\x03\x04"), central = bytes.find("PK\x01\x02");
  ASSERT_EQ(local, 0u);
  ASSERT_NE(central, std::string::npos);
  std::memcpy(bytes.data() + local + 22, &claimed, 4);
  std::memcpy(bytes.data() + central + 24, &claimed, 4);
  WriteFileAtomic(path, bytes);
  const NpzReader reader(path);
  try {
    reader.Read("x");
    FAIL() << "expected a ParseError";
  } catch (const ParseError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_NE(message.find("x.npy"), std::string::npos) << message;
    EXPECT_NE(message.find(fmt::format("byte offset {}", member.size())), std::string::npos)
        << message;
  }
}

TEST_F(NpzTest, MissingKeyAndBrokenFilesAreReported) {
  NpzWriter writer;
  writer.Add("present", NpyArray::FromDoubles({1}, std::vector<double>{1.0}));
  writer.Write(dir_ / "a.npz");
  const NpzReader reader(dir_ / "a.npz");
  EXPECT_TRUE(reader.Has("present"));
  EXPECT_FALSE(reader.Has("absent"));
  try {
    reader.Read("absent");
    FAIL();
  } catch (const NotFound& error) {
    EXPECT_NE(std::string(error.what()).find("'absent'"), std::string::npos);
    EXPECT_NE(std::string(error.what()).find("present"), std::string::npos);
  }
  EXPECT_THROW(NpzReader(dir_ / "does_not_exist.npz"), IoError);
  WriteFileAtomic(dir_ / "text.npz", "this is not a zip archive at all");
  EXPECT_THROW(NpzReader(dir_ / "text.npz"), ParseError);
  // A truncated archive: cut the valid file in half.
  const std::string whole = ReadFileToString(dir_ / "a.npz");
  WriteFileAtomic(dir_ / "cut.npz", whole.substr(0, whole.size() / 2));
  EXPECT_THROW(
      {
        const NpzReader cut(dir_ / "cut.npz");
        cut.Read("present");
      },
      ParseError);
}

// Every single-byte corruption of a small archive either still reads or throws a footscan
// Error; never a crash, an allocation failure or another exception type.
TEST_F(NpzTest, CorruptedBytesNeverCrash) {
  std::vector<double> values(12);
  std::iota(values.begin(), values.end(), 1.0);
  for (bool compress : {false, true}) {
    NpzWriter writer;
    writer.Add("a", NpyArray::FromDoubles({4, 3}, values));
    writer.Add("b", NpyArray::FromInt32s({2}, std::vector<int32_t>{7, 8}));
    writer.Write(dir_ / "good.npz", {.compress = compress});
    const std::string good = ReadFileToString(dir_ / "good.npz");
    // On tmpfs when there is one: rewriting a file hundreds of times on ext4 is slow.
    const fs::path bad_path = fs::is_directory("/dev/shm")
                                  ? fs::path("/dev/shm") / ("footscan_npz_test_" +
                                                            std::to_string(::getpid()) + ".npz")
                                  : dir_ / "bad.npz";
    int errors = 0, trials = 0;
    // About 200 offsets spread over the file (local headers, .npy headers, data, directory).
    for (size_t offset = 0; offset < good.size(); offset += 1 + good.size() / 200, ++trials) {
      std::string bad = good;
      bad[offset] = static_cast<char>(bad[offset] ^ 0x5a);
      std::ofstream(bad_path, std::ios::binary | std::ios::trunc) << bad;
      try {
        const NpzReader reader(bad_path);
        for (const std::string& key : reader.keys()) reader.Read(key);
      } catch (const Error&) {
        ++errors;
      }
    }
    // Most corruptions are detected (headers, CRCs, sizes); some hit unused bytes.
    fs::remove(bad_path);
    EXPECT_GT(errors, trials / 2) << "compress " << compress;
  }
}

}  // namespace
}  // namespace footscan
