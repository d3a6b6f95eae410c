// A trigger box that fails during a recording, through the recorder: the USB trigger box
// driver talks to the emulated box of the drivers tests (umockdev usbdevfs emulation running
// the firmware model; the binary re-executes itself under umockdev-wrapper), and the box's
// pulses reach three sim cameras in hardware-trigger mode as its output cable would: each
// pulse report is published on the sim trigger wire "box". Two faults:
//   - the box is unplugged mid-recording: no more pulses will come, so the recorder stops at
//     once ("trigger_lost", the error in its summary) instead of waiting for frames that never
//     come, and leaves a valid session with every frame recorded until then;
//   - the box stops answering commands mid-recording (it keeps pulsing): the recording runs
//     to its end, the DISARM that gets no reply is reported, and the session is valid.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>

#include "capture/recorder.h"
#include "capture/session_reader.h"
#include "capture/session_test_util.h"
#include "capture/session_tools.h"
#include "core/test_time_scale.h"
#include "drivers/sim/sim_backend.h"
#include "drivers/sim/sim_trigger_bus.h"
#include "drivers/usb_trigger/testing/umockdev_trigger_box.h"
#include "drivers/usb_trigger/usb_trigger_box.h"

namespace footscan {
namespace {

using usb_trigger::testing::EmulatedTriggerBox;
using usb_trigger::testing::ReplyFault;

constexpr int kCameras = 3;
constexpr char kWire[] = "box";

// "usb-trigger:<serial>" opens the (emulated) box with a short command timeout and wires its
// pulses to the sim cameras.
class WiredBoxBackend : public TriggerBackend {
 public:
  std::string_view scheme() const override { return "usb-trigger"; }
  Expected<std::vector<TriggerSourceInfo>> Enumerate() override {
    return CreateUsbTriggerBackend()->Enumerate();
  }
  Expected<std::unique_ptr<TriggerSource>> Open(std::string_view id) override {
    UsbTriggerOptions options;
    options.command_timeout_ms = static_cast<int>(200 * TestTimeScale());
    Expected<std::unique_ptr<UsbTriggerBox>> box = OpenUsbTriggerBox(id, options);
    if (!box) return box.status();
    (*box)->SetPulseListener([](const TriggerPulse& pulse) {
      SimTriggerBus::Instance().Publish(kWire, pulse);
    });
    return std::unique_ptr<TriggerSource>(std::move(*box));
  }
};

CameraManager RigWithBox() {
  CameraManager manager;
  std::vector<SimCameraSpec> specs;
  for (int i = 0; i < kCameras; ++i) {
    SimCameraSpec spec;
    spec.name = "cam" + std::to_string(i);
    spec.sensor_width = 256;
    spec.sensor_height = 128;
    spec.trigger_wire = kWire;
    specs.push_back(spec);
  }
  EXPECT_TRUE(manager.AddBackend(CreateSimBackend(specs)).ok());
  EXPECT_TRUE(manager.AddTriggerBackend(std::make_unique<WiredBoxBackend>()).ok());
  return manager;
}

// The box pulses at 50 Hz; at sanitizer speed at 50 Hz / FOOTSCAN_TEST_TIME_SCALE, and the
// duration is multiplied by it (the same pulses, more time for each).
CaptureConfig BoxConfig(const std::filesystem::path& output, uint64_t frames, double duration_s) {
  const double scale = TestTimeScale();
  nlohmann::json cams = nlohmann::json::array();
  for (int i = 0; i < kCameras; ++i) {
    cams.push_back({{"name", "cam" + std::to_string(i)}, {"uri", "sim:cam" + std::to_string(i)},
                    {"exposure_s", 0.001}});
  }
  const nlohmann::json doc = {
      {"version", 1}, {"output", output.string()}, {"frame_rate_hz", 50.0 / scale},
      {"frame_count", frames}, {"duration_s", duration_s * scale},
      {"trigger", {{"uri", std::string("usb-trigger:") + EmulatedTriggerBox::DefaultInfo().serial}}},
      {"cameras", cams}, {"writer", {{"preallocate_bytes", 4 << 20}}}};
  Expected<CaptureConfig> config = ParseCaptureConfig(doc, "capture.json", "/");
  EXPECT_TRUE(config) << config.status().ToString();
  return config ? *config : CaptureConfig{};
}

// The session verifies and its framesets are the pulses recorded, complete unless a counted
// drop explains it.
void ExpectValidSession(const std::filesystem::path& folder, const RecorderSummary& summary) {
  Expected<SessionReader> reader = SessionReader::Open(folder);
  ASSERT_TRUE(reader) << reader.status().ToString();
  EXPECT_EQ(reader->manifest().stop_reason, summary.stop_reason);
  EXPECT_EQ(reader->num_framesets(), summary.framesets);
  uint64_t drops = 0;
  for (const RecorderCameraSummary& c : summary.cameras) drops += c.queue_drops + c.camera_drops;
  EXPECT_GE(summary.complete_framesets + drops, summary.framesets) << summary.BriefReport();
  for (size_t i = 0; i < reader->num_framesets(); ++i) {
    EXPECT_EQ(reader->frameset_entry(i).pulse_id, i);
  }
  Expected<VerifyReport> verify = VerifySession(folder);
  ASSERT_TRUE(verify);
  EXPECT_TRUE(verify->ok()) << verify->problems.front().ToString();
}

TEST(RecorderTriggerFaultsTest, ABoxUnpluggedMidRecordingStopsItWithAValidSession) {
  EmulatedTriggerBox emulated;
  testing::TempDir dir("recorder_box_unplugged");
  CameraManager manager = RigWithBox();
  // 200 frames at 50 Hz would take 4 s; without the box they never come.
  Recorder recorder(manager, BoxConfig(dir.path() / "s", 200, 30.0));
  std::atomic<bool> unplugged{false};
  recorder.SetStatusCallback([&](const RecorderStatus& s) {
    if (!unplugged.load() && s.cameras[0].frames >= 20) {
      emulated.Unplug();
      unplugged.store(true);
    }
  }, 0.05);
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_TRUE(summary) << summary.status().ToString();
  ASSERT_TRUE(unplugged.load());
  EXPECT_EQ(summary->stop_reason, "trigger_lost") << summary->BriefReport();
  EXPECT_LT(summary->duration_s, 3.5 * TestTimeScale()) << "the recorder must stop when the box is gone";
  EXPECT_NE(summary->trigger_error.find("lost mid-recording"), std::string::npos)
      << summary->trigger_error;
  EXPECT_NE(summary->BriefReport().find(summary->trigger_error), std::string::npos);
  EXPECT_GE(summary->framesets, 20u);
  EXPECT_LT(summary->framesets, 200u);
  ExpectValidSession(dir.path() / "s", *summary);
}

TEST(RecorderTriggerFaultsTest, ABoxThatStopsAnsweringIsReportedAndTheSessionIsValid) {
  EmulatedTriggerBox emulated;
  testing::TempDir dir("recorder_box_silent");
  CameraManager manager = RigWithBox();
  Recorder recorder(manager, BoxConfig(dir.path() / "s", 0, 1.5));
  std::atomic<bool> silent{false};
  recorder.SetStatusCallback([&](const RecorderStatus& s) {
    if (!silent.load() && s.cameras[0].frames >= 20) {
      emulated.SetReplyFault(ReplyFault::kSilent);
      silent.store(true);
    }
  }, 0.05);
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_TRUE(summary) << summary.status().ToString();
  ASSERT_TRUE(silent.load());
  EXPECT_EQ(summary->stop_reason, "duration") << summary->BriefReport();
  EXPECT_NE(summary->trigger_error.find("did not stop"), std::string::npos) << summary->trigger_error;
  EXPECT_NE(summary->trigger_error.find("no reply"), std::string::npos) << summary->trigger_error;
  EXPECT_EQ(summary->ToJson().at("trigger_error"), summary->trigger_error);
  // The box kept pulsing after it fell silent: 1.5 s at 50 Hz (both scaled alike).
  EXPECT_GE(summary->framesets, 60u) << summary->BriefReport();
  ExpectValidSession(dir.path() / "s", *summary);
}

}  // namespace
}  // namespace footscan

int main(int argc, char** argv) {
  footscan::usb_trigger::testing::ReexecUnderUmockdevIfNeeded(argc, argv);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
