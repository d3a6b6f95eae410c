// The emulated trigger box itself, driven with plain synchronous libusb calls: it must
// enumerate with the documented ids and endpoints and answer as docs/trigger-box.md says.
// Runs under umockdev-wrapper (the binary re-executes itself under it).
#include "drivers/usb_trigger/protocol.h"
#include "drivers/usb_trigger/testing/umockdev_trigger_box.h"

#include <gtest/gtest.h>
#include <libusb.h>

#include <thread>

namespace footscan::usb_trigger {
namespace {

class EmulatedBoxTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(libusb_init(&ctx_), 0);
    handle_ = libusb_open_device_with_vid_pid(ctx_, kUsbVendorId, kUsbProductId);
    ASSERT_NE(handle_, nullptr) << "the emulated box did not enumerate";
    ASSERT_EQ(libusb_claim_interface(handle_, kInterfaceNumber), 0);
  }
  void TearDown() override {
    if (handle_ != nullptr) {
      libusb_release_interface(handle_, kInterfaceNumber);
      libusb_close(handle_);
    }
    libusb_exit(ctx_);
  }

  Frame Transact(const Frame& command) {
    std::vector<uint8_t> out = *EncodeFrame(command);
    int sent = 0;
    EXPECT_EQ(libusb_bulk_transfer(handle_, kEndpointCommandOut, out.data(),
                                   static_cast<int>(out.size()), &sent, 1000),
              0);
    EXPECT_EQ(sent, static_cast<int>(out.size()));
    uint8_t in[kMaxFrameSize];
    int received = 0;
    EXPECT_EQ(libusb_bulk_transfer(handle_, kEndpointReplyIn, in, sizeof(in), &received, 1000), 0);
    Expected<Frame> reply = DecodeFrame({in, static_cast<size_t>(received)});
    EXPECT_TRUE(reply) << reply.status().ToString();
    return reply ? *reply : Frame{};
  }

  testing::EmulatedTriggerBox box_;
  libusb_context* ctx_ = nullptr;
  libusb_device_handle* handle_ = nullptr;
};

TEST_F(EmulatedBoxTest, EnumeratesWithTheDocumentedDescriptors) {
  libusb_device* device = libusb_get_device(handle_);
  libusb_device_descriptor desc{};
  ASSERT_EQ(libusb_get_device_descriptor(device, &desc), 0);
  EXPECT_EQ(desc.idVendor, kUsbVendorId);
  EXPECT_EQ(desc.idProduct, kUsbProductId);
  libusb_config_descriptor* config = nullptr;
  ASSERT_EQ(libusb_get_active_config_descriptor(device, &config), 0);
  ASSERT_EQ(config->bNumInterfaces, 1);
  const libusb_interface_descriptor& itf = config->interface[0].altsetting[0];
  ASSERT_EQ(itf.bNumEndpoints, 3);
  EXPECT_EQ(itf.endpoint[0].bEndpointAddress, kEndpointCommandOut);
  EXPECT_EQ(itf.endpoint[1].bEndpointAddress, kEndpointReplyIn);
  EXPECT_EQ(itf.endpoint[2].bEndpointAddress, kEndpointPulseIn);
  EXPECT_EQ(itf.endpoint[2].bmAttributes & 3, LIBUSB_TRANSFER_TYPE_INTERRUPT);
  libusb_free_config_descriptor(config);
}

TEST_F(EmulatedBoxTest, AnswersCommandsAndReportsPulses) {
  Frame info = Transact(MakeCommand(MessageType::kGetInfo, 11));
  EXPECT_EQ(info.sequence, 11);
  Expected<BoxInfo> decoded = DecodeInfo(info);
  ASSERT_TRUE(decoded) << decoded.status().ToString();
  EXPECT_EQ(decoded->serial, "FSTB-EMU-0001");

  EXPECT_EQ(Transact(MakeSetRate(12, 5'000'000)).type, MessageType::kAck);  // 200 Hz
  EXPECT_EQ(Transact(MakeCommand(MessageType::kArm, 13)).type, MessageType::kAck);
  EXPECT_EQ(Transact(MakeCommand(MessageType::kStart, 14)).type, MessageType::kAck);
  uint64_t previous_time = 0;
  for (uint64_t i = 0; i < 5; ++i) {
    uint8_t in[kMaxFrameSize];
    int received = 0;
    ASSERT_EQ(libusb_interrupt_transfer(handle_, kEndpointPulseIn, in, sizeof(in), &received, 1000),
              0);
    Expected<Frame> frame = DecodeFrame({in, static_cast<size_t>(received)});
    ASSERT_TRUE(frame) << frame.status().ToString();
    Expected<PulseReport> pulse = DecodePulseReport(*frame);
    ASSERT_TRUE(pulse);
    EXPECT_EQ(pulse->pulse_id, i);
    if (i > 0) {
      EXPECT_EQ(pulse->device_time_ns - previous_time, 5'000'000u);
    }
    previous_time = pulse->device_time_ns;
  }
  EXPECT_EQ(Transact(MakeCommand(MessageType::kStop, 15)).type, MessageType::kAck);
  EXPECT_EQ(box_.commands_received(), 5u);
}

}  // namespace
}  // namespace footscan::usb_trigger

int main(int argc, char** argv) {
  footscan::usb_trigger::testing::ReexecUnderUmockdevIfNeeded(argc, argv);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
