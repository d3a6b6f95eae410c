#include "drivers/frame.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <utility>
#include <vector>

namespace footscan {
namespace {

TEST(PixelFormatTest, NamesRoundTripAndSizes) {
  for (PixelFormat format : {PixelFormat::kMono8, PixelFormat::kMono10, PixelFormat::kMono12,
                             PixelFormat::kMono16, PixelFormat::kBayerRG8, PixelFormat::kBayerGR8,
                             PixelFormat::kBayerGB8, PixelFormat::kBayerBG8, PixelFormat::kRgb8,
                             PixelFormat::kBgr8, PixelFormat::kYuyv, PixelFormat::kMjpeg}) {
    std::optional<PixelFormat> parsed = ParsePixelFormat(PixelFormatName(format));
    ASSERT_TRUE(parsed.has_value()) << PixelFormatName(format);
    EXPECT_EQ(*parsed, format);
  }
  EXPECT_FALSE(ParsePixelFormat("Mono9").has_value());
  EXPECT_EQ(PixelFormatBytesPerPixel(PixelFormat::kMono8), 1);
  EXPECT_EQ(PixelFormatBytesPerPixel(PixelFormat::kMono12), 2);
  EXPECT_EQ(PixelFormatBytesPerPixel(PixelFormat::kRgb8), 3);
  EXPECT_EQ(PixelFormatBytesPerPixel(PixelFormat::kMjpeg), 0);
  EXPECT_EQ(ImageFormatOf(PixelFormat::kMono16, 4, 2)->sample, SampleType::kU16);
  EXPECT_EQ(ImageFormatOf(PixelFormat::kBgr8, 4, 2)->channels, 3);
  EXPECT_FALSE(ImageFormatOf(PixelFormat::kYuyv, 4, 2).has_value());
}

TEST(BufferPoolTest, AcquireUntilEmptyThenReturn) {
  std::shared_ptr<BufferPool> pool = BufferPool::Create(3, 100);
  ASSERT_NE(pool, nullptr);
  EXPECT_EQ(BufferPool::Create(0, 100), nullptr);
  EXPECT_EQ(BufferPool::Create(2, 0), nullptr);
  std::vector<size_t> taken;
  while (std::optional<size_t> index = pool->Acquire()) taken.push_back(*index);
  ASSERT_EQ(taken.size(), 3u);
  EXPECT_EQ(pool->FreeCount(), 0u);
  for (size_t index : taken) {
    EXPECT_EQ(reinterpret_cast<uintptr_t>(pool->data(index)) % 64, 0u) << "64-byte aligned";
  }
  // Distinct, non-overlapping buffers.
  EXPECT_GE(pool->data(1) - pool->data(0), 100);
  pool->Return(taken[1]);
  EXPECT_EQ(pool->FreeCount(), 1u);
  EXPECT_EQ(pool->Acquire(), taken[1]);
}

TEST(BufferPoolTest, RecyclerReceivesReturnsUntilCleared) {
  std::shared_ptr<BufferPool> pool = BufferPool::Create(2, 16);
  std::vector<size_t> recycled;
  pool->SetRecycler([&](size_t index) { recycled.push_back(index); });
  size_t a = *pool->Acquire();
  size_t b = *pool->Acquire();
  pool->Return(a);
  EXPECT_EQ(recycled, std::vector<size_t>{a});
  EXPECT_EQ(pool->FreeCount(), 0u) << "a recycled buffer does not go to the free list";
  pool->ClearRecycler();
  pool->Return(b);
  EXPECT_EQ(recycled.size(), 1u);
  EXPECT_EQ(pool->FreeCount(), 1u);
}

TEST(FrameTest, ReturnsItsBufferOnceWhenMovedAndDestroyed) {
  std::shared_ptr<BufferPool> pool = BufferPool::Create(1, 12);
  size_t index = *pool->Acquire();
  for (int i = 0; i < 12; ++i) pool->data(index)[i] = static_cast<uint8_t>(i);
  FrameMetadata metadata;
  metadata.pixel_format = PixelFormat::kMono8;
  metadata.width = 4;
  metadata.height = 3;
  metadata.stride_bytes = 4;
  metadata.bytes_used = 12;
  {
    Frame frame(pool, index, metadata);
    Frame moved = std::move(frame);
    EXPECT_FALSE(frame.valid());  // NOLINT(bugprone-use-after-move): checking the moved-from
    ASSERT_TRUE(moved.valid());
    ImageView view = moved.image();
    EXPECT_EQ(view.width(), 4);
    EXPECT_EQ(view.Row(2)[3], 11);
    Image copy = moved.CopyImage();
    EXPECT_NE(copy.data(), view.data());
    EXPECT_EQ(copy.Row(1)[0], 4);
    EXPECT_EQ(pool->FreeCount(), 0u);
  }
  EXPECT_EQ(pool->FreeCount(), 1u) << "exactly one return after move + destroy";
}

TEST(FrameTest, FrameOutlivesPoolOwnerAndYuyvHasNoImage) {
  Frame frame;
  {
    std::shared_ptr<BufferPool> pool = BufferPool::Create(1, 8);
    FrameMetadata metadata;
    metadata.pixel_format = PixelFormat::kYuyv;
    metadata.width = 2;
    metadata.height = 2;
    frame = Frame(pool, *pool->Acquire(), metadata);
  }
  EXPECT_TRUE(frame.valid());
  EXPECT_NE(frame.data(), nullptr);
  EXPECT_TRUE(frame.image().empty());
  frame.Release();
  EXPECT_FALSE(frame.valid());
  EXPECT_EQ(frame.data(), nullptr);
}

}  // namespace
}  // namespace footscan
