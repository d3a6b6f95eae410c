// The USB trigger box driver against the emulated box (umockdev usbdevfs emulation running
// the firmware model): configuration, pulse reports at the set rate, listeners, malformed
// replies, a box that stops answering, and unplugging. The binary re-executes itself under
// umockdev-wrapper so libusb's system calls reach the emulation.
#include "drivers/usb_trigger/usb_trigger_box.h"

#include "drivers/usb_trigger/testing/umockdev_trigger_box.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace footscan {
namespace {

using usb_trigger::testing::EmulatedTriggerBox;
using usb_trigger::testing::ReplyFault;
using namespace std::chrono_literals;

class UsbTriggerBoxTest : public ::testing::Test {
 protected:
  std::unique_ptr<UsbTriggerBox> Open(UsbTriggerOptions options = {}) {
    Expected<std::unique_ptr<UsbTriggerBox>> box = OpenUsbTriggerBox("", options);
    EXPECT_TRUE(box) << box.status().ToString();
    return box ? std::move(*box) : nullptr;
  }
  EmulatedTriggerBox emulated_;
};

TEST_F(UsbTriggerBoxTest, OpensByFirstOrSerialAndEnumerates) {
  std::unique_ptr<UsbTriggerBox> box = Open();
  ASSERT_NE(box, nullptr);
  EXPECT_EQ(box->info().uri, "usb-trigger:FSTB-EMU-0001");
  EXPECT_EQ(box->info().backend, "usb-trigger");
  EXPECT_EQ(box->info().model, "trigger box (firmware 1.2)");
  EXPECT_EQ(box->info().outputs.size(), 12u);
  EXPECT_DOUBLE_EQ(box->info().max_rate_hz, 1000.0);
  EXPECT_EQ(box->state(), TriggerState::kIdle);
  box.reset();

  auto by_serial = OpenUsbTriggerBox("FSTB-EMU-0001");
  ASSERT_TRUE(by_serial) << by_serial.status().ToString();
  by_serial->reset();
  auto missing = OpenUsbTriggerBox("NO-SUCH-BOX");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("NO-SUCH-BOX"), std::string::npos);

  std::unique_ptr<TriggerBackend> backend = CreateUsbTriggerBackend();
  EXPECT_EQ(backend->scheme(), "usb-trigger");
  Expected<std::vector<TriggerSourceInfo>> infos = backend->Enumerate();
  ASSERT_TRUE(infos) << infos.status().ToString();
  ASSERT_EQ(infos->size(), 1u);
  EXPECT_EQ(infos->front().serial, "FSTB-EMU-0001");
  Expected<std::unique_ptr<TriggerSource>> source = backend->Open("FSTB-EMU-0001");
  ASSERT_TRUE(source) << source.status().ToString();
}

TEST_F(UsbTriggerBoxTest, ReportsEveryPulseAtTheConfiguredRate) {
  std::unique_ptr<UsbTriggerBox> box = Open();
  ASSERT_NE(box, nullptr);
  TriggerConfiguration config;
  config.rate_hz = 200.0;
  config.pulse_width_s = 0.001;
  ASSERT_TRUE(box->Configure(config).ok());
  ASSERT_TRUE(box->Start().ok());
  EXPECT_EQ(box->state(), TriggerState::kRunning);
  EXPECT_EQ(box->Configure(config).code(), StatusCode::kFailedPrecondition);
  int64_t previous_device_ns = 0;
  int64_t previous_host_ns = 0;
  for (pulse_id_t i = 0; i < 10; ++i) {
    Expected<TriggerPulse> pulse = box->WaitPulse(1s);
    ASSERT_TRUE(pulse) << pulse.status().ToString();
    EXPECT_EQ(pulse->pulse_id, i);
    EXPECT_EQ(pulse->clock, TimestampClock::kDeviceCounter);
    if (i > 0) {
      EXPECT_EQ(pulse->device_time_ns - previous_device_ns, 5'000'000);  // exactly 1/200 s
      EXPECT_GE(pulse->host_time_ns, previous_host_ns);
    }
    previous_device_ns = pulse->device_time_ns;
    previous_host_ns = pulse->host_time_ns;
  }
  Expected<usb_trigger::BoxStatus> status = box->QueryStatus();
  ASSERT_TRUE(status) << status.status().ToString();
  EXPECT_EQ(status->state, usb_trigger::BoxState::kRunning);
  EXPECT_EQ(status->period_ns, 5'000'000u);
  EXPECT_EQ(status->width_ns, 1'000'000u);
  ASSERT_TRUE(box->Stop().ok());
  EXPECT_TRUE(box->Stop().ok());  // idempotent
  EXPECT_GE(box->pulses_fired(), 10u);
  EXPECT_EQ(box->Statistics().pulses_dropped, 0u);
  EXPECT_EQ(box->Statistics().malformed_pulse_reports, 0u);
}

TEST_F(UsbTriggerBoxTest, ListenerSeesAFiniteRunAndTheBoxStopsByItself) {
  std::unique_ptr<UsbTriggerBox> box = Open();
  ASSERT_NE(box, nullptr);
  std::atomic<int> seen{0};
  std::atomic<bool> in_order{true};
  box->SetPulseListener([&](const TriggerPulse& pulse) {
    if (pulse.pulse_id != static_cast<pulse_id_t>(seen.load())) in_order = false;
    ++seen;
  });
  TriggerConfiguration config;
  config.rate_hz = 500.0;
  config.pulse_width_s = 0.0002;
  config.pulse_count = 20;
  ASSERT_TRUE(box->Configure(config).ok());
  ASSERT_TRUE(box->Start().ok());
  for (int i = 0; i < 200 && seen < 20; ++i) std::this_thread::sleep_for(10ms);
  std::this_thread::sleep_for(50ms);  // no 21st pulse may come
  EXPECT_EQ(seen.load(), 20);
  EXPECT_TRUE(in_order);
  Expected<usb_trigger::BoxStatus> status = box->QueryStatus();
  ASSERT_TRUE(status);
  EXPECT_EQ(status->state, usb_trigger::BoxState::kIdle);
  EXPECT_EQ(status->pulses_emitted, 20u);
  EXPECT_TRUE(box->Stop().ok());  // the box is already idle: still fine
  EXPECT_EQ(box->pulses_fired(), 20u);
}

TEST_F(UsbTriggerBoxTest, FiresASinglePulse) {
  std::unique_ptr<UsbTriggerBox> box = Open();
  ASSERT_NE(box, nullptr);
  Expected<TriggerPulse> pulse = box->Fire();
  ASSERT_TRUE(pulse) << pulse.status().ToString();
  EXPECT_EQ(pulse->pulse_id, 0u);
  EXPECT_EQ(box->state(), TriggerState::kIdle);
  EXPECT_EQ(box->WaitPulse(30ms).status().code(), StatusCode::kTimeout);
}

TEST_F(UsbTriggerBoxTest, RefusesRatesAndWidthsOutsideTheBox) {
  std::unique_ptr<UsbTriggerBox> box = Open();
  ASSERT_NE(box, nullptr);
  TriggerConfiguration config;
  config.rate_hz = 5000.0;  // the box's fastest is 1 kHz
  Status too_fast = box->Configure(config);
  EXPECT_EQ(too_fast.code(), StatusCode::kOutOfRange);
  EXPECT_NE(too_fast.message().find("outside the box's range"), std::string::npos);
  config.rate_hz = 100.0;
  config.pulse_width_s = 0.006;  // more than half of 10 ms
  EXPECT_EQ(box->Configure(config).code(), StatusCode::kOutOfRange);
  config.rate_hz = 0.0;
  EXPECT_EQ(box->Configure(config).code(), StatusCode::kInvalidArgument);
}

struct FaultCase {
  ReplyFault fault;
  StatusCode code;
  const char* message;
};

TEST_F(UsbTriggerBoxTest, MalformedRepliesGiveClearErrorsAndTheBoxRecovers) {
  std::unique_ptr<UsbTriggerBox> box = Open();
  ASSERT_NE(box, nullptr);
  const FaultCase cases[] = {
      {ReplyFault::kBadChecksum, StatusCode::kDataLoss, "bad checksum"},
      {ReplyFault::kShortFrame, StatusCode::kDataLoss, "short frame of 5 bytes"},
      {ReplyFault::kUnknownType, StatusCode::kInvalidArgument, "unknown message type 0x77"},
      {ReplyFault::kWrongVersion, StatusCode::kUnimplemented, "protocol version 2"},
  };
  for (const FaultCase& c : cases) {
    emulated_.SetReplyFault(c.fault);
    Expected<usb_trigger::BoxStatus> status = box->QueryStatus();
    ASSERT_FALSE(status);
    EXPECT_EQ(status.status().code(), c.code) << status.status().ToString();
    EXPECT_NE(status.status().message().find(c.message), std::string::npos)
        << status.status().ToString();
    EXPECT_NE(status.status().message().find("reply to GET_STATUS"), std::string::npos);
    emulated_.SetReplyFault(ReplyFault::kNone);
    EXPECT_TRUE(box->QueryStatus()) << "the next command after a malformed reply must work";
  }
  EXPECT_EQ(box->Statistics().malformed_replies, 4u);
}

TEST_F(UsbTriggerBoxTest, ABoxThatStopsAnsweringTimesOut) {
  UsbTriggerOptions options;
  // Short, so that the silent box times out quickly, but not so short that the opening
  // GET_INFO misses it on a loaded machine (100 ms did once under ASan at load 20).
  options.command_timeout_ms = 300;
  std::unique_ptr<UsbTriggerBox> box = Open(options);
  ASSERT_NE(box, nullptr);
  emulated_.SetReplyFault(ReplyFault::kSilent);
  const auto start = std::chrono::steady_clock::now();
  Status started = box->Start();
  const auto elapsed = std::chrono::steady_clock::now() - start;
  EXPECT_EQ(started.code(), StatusCode::kTimeout);
  EXPECT_NE(started.message().find("no reply to ARM within 300 ms"), std::string::npos)
      << started.ToString();
  EXPECT_GE(elapsed, 300ms);
  EXPECT_LT(elapsed, 2s);
  EXPECT_EQ(box->state(), TriggerState::kIdle);
  EXPECT_EQ(box->Statistics().command_timeouts, 1u);
  emulated_.SetReplyFault(ReplyFault::kNone);
  EXPECT_TRUE(box->QueryStatus());
}

TEST_F(UsbTriggerBoxTest, UnpluggingDisconnectsTheSource) {
  std::unique_ptr<UsbTriggerBox> box = Open();
  ASSERT_NE(box, nullptr);
  TriggerConfiguration config;
  config.rate_hz = 100.0;
  ASSERT_TRUE(box->Configure(config).ok());
  ASSERT_TRUE(box->Start().ok());
  ASSERT_TRUE(box->WaitPulse(1s));
  emulated_.Unplug();
  Status last;
  for (int i = 0; i < 200; ++i) {  // drain the pulses reported before the unplug
    Expected<TriggerPulse> pulse = box->WaitPulse(1s);
    if (!pulse) {
      last = pulse.status();
      break;
    }
  }
  EXPECT_EQ(last.code(), StatusCode::kUnavailable) << last.ToString();
  EXPECT_NE(last.message().find("unplugged"), std::string::npos);
  EXPECT_EQ(box->state(), TriggerState::kDisconnected);
  EXPECT_EQ(box->Configure(config).code(), StatusCode::kUnavailable);
  EXPECT_EQ(box->QueryStatus().status().code(), StatusCode::kUnavailable);
}

}  // namespace
}  // namespace footscan

int main(int argc, char** argv) {
  footscan::usb_trigger::testing::ReexecUnderUmockdevIfNeeded(argc, argv);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
