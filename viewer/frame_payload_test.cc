#include "viewer/frame_payload.h"

#include <gtest/gtest.h>

#include <cstring>

#include "core/error.h"

namespace footscan {
namespace {

FramePayload Example() {
  FramePayload payload;
  payload.header = {{"index", 4}, {"frameset", 7}};
  payload.buffers.push_back({"scan.positions", 3, std::vector<float>{0.f, 1.f, 2.f, -3.5f, 4.f, 1e-3f}});
  payload.buffers.push_back({"truth.contact", 1, std::vector<uint8_t>{1, 0, 1}});  // 3 bytes: padded
  payload.buffers.push_back({"scan.triangles", 3, std::vector<uint32_t>{0, 1, 1, 4000000000u, 2, 0}});
  return payload;
}

TEST(FramePayload, RoundTripKeepsHeaderTypesAndValuesWithAlignedOffsets) {
  const std::string bytes = EncodeFramePayload(Example());
  EXPECT_EQ(bytes.substr(0, 4), "FSVF");
  EXPECT_EQ(bytes.size() % 4, 0u);
  const FramePayload back = DecodeFramePayload(bytes, "frame");
  EXPECT_EQ(back.header["index"], 4);
  EXPECT_EQ(back.header["format"], "footscan-viewer-frame");
  EXPECT_EQ(back.header["version"], 1);
  ASSERT_EQ(back.buffers.size(), 3u);
  EXPECT_EQ(std::get<std::vector<float>>(back.Find("scan.positions")->data),
            std::get<std::vector<float>>(Example().buffers[0].data));
  EXPECT_EQ(std::get<std::vector<uint8_t>>(back.Find("truth.contact")->data),
            (std::vector<uint8_t>{1, 0, 1}));
  EXPECT_EQ(std::get<std::vector<uint32_t>>(back.Find("scan.triangles")->data)[3], 4000000000u);
  EXPECT_EQ(back.Find("scan.positions")->components, 3);
  EXPECT_EQ(back.Find("nothing"), nullptr);
  // The page views the arrays in place: every buffer starts at a multiple of 4 bytes.
  uint32_t header_length;
  std::memcpy(&header_length, bytes.data() + 8, 4);
  EXPECT_EQ(header_length % 4, 0u);
  const nlohmann::json header = nlohmann::json::parse(bytes.substr(12, header_length));
  for (const auto& b : header["buffers"]) EXPECT_EQ(b["offset"].get<size_t>() % 4, 0u) << b;
  EXPECT_EQ(header["buffers"][2]["offset"], 24 + 4);  // after 24 bytes of floats and 3 (+1) bytes
}

TEST(FramePayload, BadBytesAreParseErrorsNamingTheFieldAndBadBuffersAreRejected) {
  const std::string good = EncodeFramePayload(Example());
  EXPECT_THROW(DecodeFramePayload("FSV", "f"), ParseError);
  std::string bad_magic = good;
  bad_magic[0] = 'X';
  EXPECT_THROW(DecodeFramePayload(bad_magic, "f"), ParseError);
  std::string bad_version = good;
  bad_version[4] = 9;
  try {
    DecodeFramePayload(bad_version, "frame.bin");
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("version"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("frame.bin"), std::string::npos) << e.what();
  }
  // Cut inside the last buffer: its extent is checked against the payload's size.
  EXPECT_THROW(DecodeFramePayload(good.substr(0, good.size() - 8), "f"), ParseError);

  FramePayload odd;
  odd.buffers.push_back({"x", 3, std::vector<float>{1.f, 2.f}});
  EXPECT_THROW(EncodeFramePayload(odd), InvalidArgument);
  FramePayload clash;
  clash.header["buffers"] = 1;
  EXPECT_THROW(EncodeFramePayload(clash), InvalidArgument);
}

}  // namespace
}  // namespace footscan
