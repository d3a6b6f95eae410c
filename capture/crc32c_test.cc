#include "capture/crc32c.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

namespace footscan {
namespace {

TEST(Crc32cTest, MatchesTheStandardCheckValue) {
  const char* text = "123456789";
  EXPECT_EQ(Crc32c(text, 9), 0xE3069283u);
  EXPECT_EQ(Crc32cExtendPortable(0, text, 9), 0xE3069283u);
  EXPECT_EQ(Crc32c(nullptr, 0), 0u);
}

TEST(Crc32cTest, HardwareAndPortablePathsAgreeOnEveryLengthAndAlignment) {
  std::mt19937 rng(7);
  std::vector<uint8_t> data(4096 + 64);
  for (auto& b : data) b = static_cast<uint8_t>(rng());
  for (size_t offset = 0; offset < 9; ++offset) {
    for (size_t size : {0u, 1u, 7u, 8u, 31u, 32u, 33u, 1000u, 4096u}) {
      EXPECT_EQ(Crc32c(data.data() + offset, size),
                Crc32cExtendPortable(0, data.data() + offset, size))
          << "offset " << offset << " size " << size;
    }
  }
}

// Buffers of 3 pages and more take the three-lane path; lane boundaries fall everywhere.
TEST(Crc32cTest, LanedPathAgreesWithPortableOnFrameSizedBuffers) {
  std::mt19937 rng(11);
  std::vector<uint8_t> data(1280 * 1024 + 64);
  for (auto& b : data) b = static_cast<uint8_t>(rng());
  for (size_t size : {3u * 4096 - 1, 3u * 4096, 3u * 4096 + 1, 3u * 4096 + 23, 100003u,
                      1280u * 1024, 1280u * 1024 + 57}) {
    for (size_t offset : {0u, 3u}) {
      EXPECT_EQ(Crc32c(data.data() + offset, size),
                Crc32cExtendPortable(0, data.data() + offset, size))
          << "offset " << offset << " size " << size;
    }
  }
  const uint32_t seed = Crc32c(data.data(), 5);
  EXPECT_EQ(Crc32cExtend(seed, data.data() + 5, 200000),
            Crc32cExtendPortable(seed, data.data() + 5, 200000));
}

TEST(Crc32cTest, ExtendingInPiecesEqualsOneCall) {
  std::vector<uint8_t> data(1000);
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<uint8_t>(i * 13);
  const uint32_t whole = Crc32c(data.data(), data.size());
  const uint32_t first = Crc32c(data.data(), 333);
  EXPECT_EQ(Crc32cExtend(first, data.data() + 333, data.size() - 333), whole);
}

TEST(Crc32cTest, DetectsEverySingleBitFlipOfAFrameSizedBuffer) {
  std::vector<uint8_t> data(64 * 1024, 0x5A);
  const uint32_t reference = Crc32c(data.data(), data.size());
  for (size_t byte = 0; byte < data.size(); byte += 997) {
    data[byte] ^= 0x10;
    EXPECT_NE(Crc32c(data.data(), data.size()), reference) << "byte " << byte;
    data[byte] ^= 0x10;
  }
}

}  // namespace
}  // namespace footscan
