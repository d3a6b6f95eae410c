#include "drivers/usb_trigger/protocol.h"

#include "drivers/usb_trigger/box_model.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

namespace footscan::usb_trigger {
namespace {

std::vector<uint8_t> Encode(const Frame& frame) {
  Expected<std::vector<uint8_t>> bytes = EncodeFrame(frame);
  EXPECT_TRUE(bytes) << bytes.status().ToString();
  return *bytes;
}

TEST(Crc16Test, MatchesTheStandardCheckValue) {
  const std::string check = "123456789";
  EXPECT_EQ(Crc16Ccitt({reinterpret_cast<const uint8_t*>(check.data()), check.size()}), 0x29B1);
  EXPECT_EQ(Crc16Ccitt({}), 0xFFFF);
}

TEST(FrameTest, LayoutIsAsDocumented) {
  // docs/trigger-box.md, example "SET_RATE 60 Hz, sequence 0x0102".
  const std::vector<uint8_t> bytes = Encode(MakeSetRate(0x0102, 16'666'667));
  ASSERT_EQ(bytes.size(), 13u);
  const std::vector<uint8_t> header = {0x46, 0x53, 0x01, 0x02, 0x02, 0x01, 0x04};
  EXPECT_EQ(std::vector<uint8_t>(bytes.begin(), bytes.begin() + 7), header);
  // 16'666'667 = 0x00FE502B, little-endian.
  EXPECT_EQ(bytes[7], 0x2B);
  EXPECT_EQ(bytes[8], 0x50);
  EXPECT_EQ(bytes[9], 0xFE);
  EXPECT_EQ(bytes[10], 0x00);
  const uint16_t crc = Crc16Ccitt(std::span<const uint8_t>(bytes).first(11));
  EXPECT_EQ(bytes[11], crc & 0xFF);
  EXPECT_EQ(bytes[12], crc >> 8);
}

TEST(FrameTest, EveryMessageRoundTrips) {
  BoxInfo info{0x0103, 1'000'000, 1'000'000'000, 10'000, 16, "FSTB-000123"};
  BoxStatus status{BoxState::kRunning, 16'666'667, 1'000'000, 500, 12345, 987654321012ull, 7};
  PulseReport pulse{0x1122334455667788ull, 0x0102030405060708ull};

  Expected<Frame> f = DecodeFrame(Encode(MakeInfo(9, info)));
  ASSERT_TRUE(f) << f.status().ToString();
  EXPECT_EQ(f->sequence, 9);
  Expected<BoxInfo> info2 = DecodeInfo(*f);
  ASSERT_TRUE(info2);
  EXPECT_EQ(info2->firmware_version, 0x0103);
  EXPECT_EQ(info2->min_period_ns, 1'000'000u);
  EXPECT_EQ(info2->max_period_ns, 1'000'000'000u);
  EXPECT_EQ(info2->min_width_ns, 10'000u);
  EXPECT_EQ(info2->num_outputs, 16);
  EXPECT_EQ(info2->serial, "FSTB-000123");

  Expected<BoxStatus> status2 = DecodeStatus(*DecodeFrame(Encode(MakeStatus(3, status))));
  ASSERT_TRUE(status2);
  EXPECT_EQ(status2->state, BoxState::kRunning);
  EXPECT_EQ(status2->period_ns, 16'666'667u);
  EXPECT_EQ(status2->width_ns, 1'000'000u);
  EXPECT_EQ(status2->pulse_count, 500u);
  EXPECT_EQ(status2->pulses_emitted, 12345u);
  EXPECT_EQ(status2->device_time_ns, 987654321012ull);
  EXPECT_EQ(status2->reports_dropped, 7u);

  Expected<PulseReport> pulse2 = DecodePulseReport(*DecodeFrame(Encode(MakePulseReport(pulse))));
  ASSERT_TRUE(pulse2);
  EXPECT_EQ(pulse2->pulse_id, pulse.pulse_id);
  EXPECT_EQ(pulse2->device_time_ns, pulse.device_time_ns);

  Expected<Nak> nak = DecodeNak(*DecodeFrame(Encode(MakeNak(4, 0x05, NakCode::kWrongState))));
  ASSERT_TRUE(nak);
  EXPECT_EQ(nak->rejected_type, 0x05);
  EXPECT_EQ(nak->code, static_cast<uint8_t>(NakCode::kWrongState));
  Expected<MessageType> ack = DecodeAck(*DecodeFrame(Encode(MakeAck(4, MessageType::kArm))));
  ASSERT_TRUE(ack);
  EXPECT_EQ(*ack, MessageType::kArm);
}

TEST(FrameTest, MalformedFramesGiveClearErrors) {
  const std::vector<uint8_t> good = Encode(MakeCommand(MessageType::kGetStatus, 1));

  auto short_frame = DecodeFrame(std::span<const uint8_t>(good).first(5));
  ASSERT_FALSE(short_frame);
  EXPECT_EQ(short_frame.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(short_frame.status().message().find("short frame of 5 bytes"), std::string::npos);

  std::vector<uint8_t> bad_crc = good;
  bad_crc.back() ^= 0x01;
  auto crc = DecodeFrame(bad_crc);
  ASSERT_FALSE(crc);
  EXPECT_EQ(crc.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(crc.status().message().find("bad checksum"), std::string::npos);

  std::vector<uint8_t> bad_magic = good;
  bad_magic[0] = 'X';
  EXPECT_NE(DecodeFrame(bad_magic).status().message().find("bad magic"), std::string::npos);

  Frame future = MakeCommand(MessageType::kGetStatus, 1);
  future.version = 2;
  auto version = DecodeFrame(Encode(future));
  ASSERT_FALSE(version);
  EXPECT_EQ(version.status().code(), StatusCode::kUnimplemented);
  EXPECT_NE(version.status().message().find("protocol version 2"), std::string::npos);

  Frame unknown = MakeCommand(static_cast<MessageType>(0x5A), 1);
  auto type = DecodeFrame(Encode(unknown));
  ASSERT_FALSE(type);
  EXPECT_EQ(type.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(type.status().message().find("unknown message type 0x5A"), std::string::npos);

  std::vector<uint8_t> trailing = good;
  trailing.push_back(0);
  EXPECT_NE(DecodeFrame(trailing).status().message().find("declares a payload of 0 bytes"),
            std::string::npos);

  // A well-formed frame whose payload does not fit its type.
  Frame short_status = MakeCommand(MessageType::kStatus, 1);
  short_status.payload = {1, 2, 3};
  auto status = DecodeStatus(*DecodeFrame(Encode(short_status)));
  ASSERT_FALSE(status);
  EXPECT_NE(status.status().message().find("payload of 3 bytes, expected 33"), std::string::npos);

  Frame too_big = MakeCommand(MessageType::kStatus, 1);
  too_big.payload.resize(kMaxPayload + 1);
  EXPECT_EQ(EncodeFrame(too_big).status().code(), StatusCode::kInvalidArgument);
}

// Random and mutated inputs must never crash or read out of bounds (run under ASan in
// `make asan`); each input is copied to a buffer of exactly its size.
TEST(FrameTest, DecoderSurvivesRandomAndMutatedInput) {
  std::mt19937 rng(42);
  const std::vector<uint8_t> seed = Encode(MakeStatus(7, BoxStatus{}));
  int decoded = 0;
  for (int i = 0; i < 20000; ++i) {
    std::vector<uint8_t> input;
    if (i % 2 == 0) {
      input.resize(rng() % 80);
      for (auto& b : input) b = static_cast<uint8_t>(rng());
    } else {
      input = seed;
      input[rng() % input.size()] ^= static_cast<uint8_t>(1 + rng() % 255);
      input.resize(rng() % (input.size() + 2));
    }
    auto copy = std::make_unique<uint8_t[]>(input.size());
    std::copy(input.begin(), input.end(), copy.get());
    Expected<Frame> frame = DecodeFrame({copy.get(), input.size()});
    if (frame) {
      ++decoded;
      (void)DecodeStatus(*frame);
    }
  }
  // CRC-16 detects every error burst of up to 16 bits, so no single-byte mutation decodes; a
  // random buffer passes magic, length and CRC with probability below 1e-9.
  EXPECT_EQ(decoded, 0);
}

TEST(BoxModelTest, AnswersCommandsAndEmitsPulsesAtTheSetRate) {
  TriggerBoxModel box(BoxInfo{0x0100, 1'000'000, 1'000'000'000, 10'000, 8, "EMU"});
  auto send = [&](const Frame& command, uint64_t now_ns) {
    Expected<Frame> reply = DecodeFrame(box.HandleCommand(Encode(command), now_ns));
    EXPECT_TRUE(reply) << reply.status().ToString();
    EXPECT_EQ(reply->sequence, command.sequence);
    return *reply;
  };
  EXPECT_EQ(send(MakeSetRate(1, 10'000'000), 0).type, MessageType::kAck);  // 100 Hz
  EXPECT_EQ(send(MakeSetPulseWidth(2, 500'000), 0).type, MessageType::kAck);
  // START before ARM is refused.
  Frame nak = send(MakeCommand(MessageType::kStart, 3), 0);
  ASSERT_EQ(nak.type, MessageType::kNak);
  EXPECT_EQ(DecodeNak(nak)->code, static_cast<uint8_t>(NakCode::kWrongState));
  EXPECT_EQ(send(MakeCommand(MessageType::kArm, 4), 0).type, MessageType::kAck);
  EXPECT_EQ(send(MakeCommand(MessageType::kStart, 5), 1'000'000'000).type, MessageType::kAck);

  // 100 ms after START at 100 Hz: pulses 0..10 (the first fires at START).
  std::vector<PulseReport> pulses = box.TakePulseReports(1'100'000'000, 100);
  ASSERT_EQ(pulses.size(), 11u);
  for (size_t i = 0; i < pulses.size(); ++i) {
    EXPECT_EQ(pulses[i].pulse_id, i);
    EXPECT_EQ(pulses[i].device_time_ns, 1'000'000'000 + i * 10'000'000);
  }
  Expected<BoxStatus> status =
      DecodeStatus(send(MakeCommand(MessageType::kGetStatus, 6), 1'105'000'000));
  ASSERT_TRUE(status);
  EXPECT_EQ(status->state, BoxState::kRunning);
  EXPECT_EQ(status->pulses_emitted, 11u);
  // Changing the rate while running is refused; STOP returns to idle.
  EXPECT_EQ(send(MakeSetRate(7, 20'000'000), 1'106'000'000).type, MessageType::kNak);
  EXPECT_EQ(send(MakeCommand(MessageType::kStop, 8), 1'107'000'000).type, MessageType::kAck);
  EXPECT_TRUE(box.TakePulseReports(2'000'000'000, 100).empty());
}

TEST(BoxModelTest, RejectsOutOfRangeValuesAndMalformedCommands) {
  TriggerBoxModel box(BoxInfo{0x0100, 1'000'000, 1'000'000'000, 10'000, 8, "EMU"});
  auto nak_code = [&](std::vector<uint8_t> bytes) {
    Expected<Frame> reply = DecodeFrame(box.HandleCommand(bytes, 0));
    EXPECT_TRUE(reply);
    EXPECT_EQ(reply->type, MessageType::kNak);
    return DecodeNak(*reply)->code;
  };
  EXPECT_EQ(nak_code(Encode(MakeSetRate(1, 999'999))), uint8_t(NakCode::kOutOfRange));
  std::vector<uint8_t> corrupt = Encode(MakeCommand(MessageType::kArm, 2));
  corrupt[7] ^= 0xFF;
  EXPECT_EQ(nak_code(corrupt), uint8_t(NakCode::kBadChecksum));
  EXPECT_EQ(nak_code(Encode(MakeCommand(static_cast<MessageType>(0x33), 3))),
            uint8_t(NakCode::kUnknownMessage));
  EXPECT_EQ(nak_code({0x46, 0x53}), uint8_t(NakCode::kBadLength));
}

TEST(BoxModelTest, StopsByItselfAfterThePulseCount) {
  TriggerBoxModel box(BoxInfo{0x0100, 1'000'000, 1'000'000'000, 10'000, 8, "EMU"});
  box.HandleCommand(Encode(MakeSetRate(1, 2'000'000)), 0);
  box.HandleCommand(Encode(MakeSetPulseCount(2, 3)), 0);
  box.HandleCommand(Encode(MakeCommand(MessageType::kArm, 3)), 0);
  box.HandleCommand(Encode(MakeCommand(MessageType::kStart, 4)), 10'000'000);
  std::vector<PulseReport> pulses = box.TakePulseReports(50'000'000, 100);
  ASSERT_EQ(pulses.size(), 3u);
  EXPECT_EQ(pulses.back().device_time_ns, 14'000'000u);
  BoxStatus status = box.StatusAt(50'000'000);
  EXPECT_EQ(status.state, BoxState::kIdle);
  EXPECT_EQ(status.pulses_emitted, 3u);
  EXPECT_EQ(status.pulse_count, 3u);
}

TEST(BoxModelTest, CountsReportsDroppedWhenTheHostDoesNotRead) {
  TriggerBoxModel box(BoxInfo{0x0100, 1'000'000, 1'000'000'000, 10'000, 8, "EMU"});
  box.HandleCommand(Encode(MakeSetRate(1, 1'000'000)), 0);
  box.HandleCommand(Encode(MakeSetPulseWidth(5, 100'000)), 0);
  box.HandleCommand(Encode(MakeCommand(MessageType::kArm, 2)), 0);
  box.HandleCommand(Encode(MakeCommand(MessageType::kStart, 3)), 0);
  // 100 pulses fall due (t = 0..99 ms) with room for 64 queued reports.
  BoxStatus status = box.StatusAt(99'500'000);
  EXPECT_EQ(status.pulses_emitted, 100u);
  EXPECT_EQ(status.reports_dropped, 100u - TriggerBoxModel::kReportQueueSize);
  std::vector<PulseReport> kept = box.TakePulseReports(99'500'000, 1000);
  ASSERT_EQ(kept.size(), TriggerBoxModel::kReportQueueSize);
  EXPECT_EQ(kept.front().pulse_id, 0u);
}

}  // namespace
}  // namespace footscan::usb_trigger
