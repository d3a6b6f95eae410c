#include "capture/frame_record.h"

#include <gtest/gtest.h>

#include "capture/session_test_util.h"

namespace footscan {
namespace {

TEST(FrameRecordTest, HeaderRoundTripsEveryField) {
  RecordMeta meta = testing::PatternMeta(3, 41, 64, 48, 80);
  meta.frame.status = FrameStatus::kMissingPackets;
  meta.frame.missing_packets = 5;
  meta.frame.timestamp_clock = TimestampClock::kPtp;
  meta.frame.pixel_format = PixelFormat::kBayerGB8;
  meta.payload_crc32c = 0xDEADBEEF;
  const RecordHeaderBytes bytes = EncodeRecordHeader(meta);
  Expected<RecordMeta> decoded = DecodeRecordHeader(bytes.data());
  ASSERT_TRUE(decoded) << decoded.status().ToString();
  EXPECT_TRUE(SameRecord(*decoded, meta));
  EXPECT_EQ(decoded->frame.sequence, 41u);
  EXPECT_EQ(decoded->frame.pulse_id, 41u);
  EXPECT_EQ(decoded->frame.missing_packets, 5u);
  EXPECT_EQ(decoded->frame.status, FrameStatus::kMissingPackets);
  EXPECT_EQ(decoded->frame.timestamp_clock, TimestampClock::kPtp);
  EXPECT_EQ(decoded->frame.pixel_format, PixelFormat::kBayerGB8);
  EXPECT_DOUBLE_EQ(decoded->frame.exposure_s, 0.002);
  EXPECT_EQ(decoded->payload_crc32c, 0xDEADBEEFu);
}

TEST(FrameRecordTest, AnyFlippedHeaderByteIsDetected) {
  const RecordMeta meta = testing::PatternMeta(1, 2, 16, 16, 16);
  for (size_t i = 0; i < kRecordHeaderSize; ++i) {
    RecordHeaderBytes bytes = EncodeRecordHeader(meta);
    bytes[i] ^= 0x01;
    Expected<RecordMeta> decoded = DecodeRecordHeader(bytes.data());
    ASSERT_FALSE(decoded) << "byte " << i;
    EXPECT_EQ(decoded.status().code(), StatusCode::kDataLoss);
  }
}

TEST(FrameRecordTest, RejectsAStrideThatDoesNotFitThePayload) {
  RecordMeta meta = testing::PatternMeta(1, 2, 16, 16, 16);
  meta.frame.stride_bytes = 8;  // shorter than a row
  Expected<RecordMeta> decoded = DecodeRecordHeader(EncodeRecordHeader(meta).data());
  ASSERT_FALSE(decoded);
  EXPECT_NE(decoded.status().message().find("stride 8"), std::string::npos);
}

TEST(FrameRecordTest, RecordsAreAlignedTo4096Bytes) {
  EXPECT_EQ(RecordSizeFor(0), 4096u);
  EXPECT_EQ(RecordSizeFor(4096 - 128), 4096u);
  EXPECT_EQ(RecordSizeFor(4096 - 127), 8192u);
  EXPECT_EQ(RecordSizeFor(1280 * 1024), 1280u * 1024u + 4096u);
}

TEST(FrameRecordTest, SegmentHeaderRoundTripsAndDetectsDamage) {
  std::vector<uint8_t> page(kSegmentHeaderSize);
  EncodeSegmentHeader({7, 2, 123456789, "under_heel_left"}, page.data());
  Expected<SegmentHeader> header = DecodeSegmentHeader(page.data());
  ASSERT_TRUE(header);
  EXPECT_EQ(header->camera_id, 7u);
  EXPECT_EQ(header->segment_number, 2u);
  EXPECT_EQ(header->created_ns, 123456789);
  EXPECT_EQ(header->camera_name, "under_heel_left");
  page[40] ^= 0xFF;
  EXPECT_FALSE(DecodeSegmentHeader(page.data()));
}

}  // namespace
}  // namespace footscan
