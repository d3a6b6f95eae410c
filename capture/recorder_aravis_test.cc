// The recorder on a 4-camera fake GigE Vision rig (Aravis' in-process fake cameras on
// 127.0.0.2..5, added by tools/ci/setup-loopback.sh), software-triggered: every frameset is
// complete and every frame is accounted for.
#include <arv.h>
#include <gtest/gtest.h>

#include "capture/recorder.h"
#include "capture/session_reader.h"
#include "capture/session_test_util.h"
#include "capture/session_tools.h"
#include "core/test_time_scale.h"
#include "drivers/aravis/aravis_backend.h"

namespace footscan {
namespace {

constexpr int kCameras = 4;
constexpr uint64_t kFrames = 20;

std::string AddressOf(int i) { return "127.0.0." + std::to_string(i + 2); }

TEST(RecorderAravisTest, FourFakeGigECamerasGiveCompleteFramesets) {
  std::vector<ArvGvFakeCamera*> fakes;
  for (int i = 0; i < kCameras; ++i) {
    const std::string serial = "FSR" + std::to_string(i + 2);
    ArvGvFakeCamera* fake = arv_gv_fake_camera_new_full(AddressOf(i).c_str(), serial.c_str(), nullptr);
    ASSERT_TRUE(arv_gv_fake_camera_is_running(fake))
        << "no fake camera on " << AddressOf(i)
        << ": run `sudo tools/ci/setup-loopback.sh` (adds 127.0.0.2-9 on lo)";
    fakes.push_back(fake);
  }
  testing::TempDir dir("recorder_aravis");
  {
    CameraManager manager;
    ASSERT_TRUE(manager.AddBackend(CreateAravisBackend()).ok());
    nlohmann::json cameras = nlohmann::json::array();
    for (int i = 0; i < kCameras; ++i) {
      cameras.push_back({{"name", "gige" + std::to_string(i)}, {"uri", "aravis:" + AddressOf(i)},
                         {"roi", {0, 0, 256, 128}}, {"exposure_s", 0.001}});
    }
    // The fake camera latches a software trigger and emits the frame on its next 25 Hz frame
    // clock tick; two triggers within one tick become one frame, uncounted. At 5 Hz a tick
    // would have to be late by 200 ms (a badly overloaded machine) to lose one. At sanitizer
    // speed the rate is divided and the limit multiplied by FOOTSCAN_TEST_TIME_SCALE.
    const double scale = TestTimeScale();
    const nlohmann::json doc = {{"version", 1}, {"output", (dir.path() / "s").string()},
                                {"frame_rate_hz", 5.0 / scale}, {"frame_count", kFrames},
                                {"duration_s", 15.0 * scale}, {"trigger", {{"uri", "software:"}}},
                                {"cameras", cameras},
                                {"writer", {{"preallocate_bytes", 4 << 20}}}};
    Expected<CaptureConfig> config = ParseCaptureConfig(doc, "capture.json", "/");
    ASSERT_TRUE(config) << config.status().ToString();
    Recorder recorder(manager, *config);
    Expected<RecorderSummary> summary = recorder.Run();
    ASSERT_TRUE(summary) << summary.status().ToString();
    EXPECT_EQ(summary->stop_reason, "frame_count") << summary->BriefReport();
    EXPECT_EQ(summary->framesets, kFrames) << summary->BriefReport();
    EXPECT_EQ(summary->complete_framesets, kFrames) << summary->BriefReport();
    for (const RecorderCameraSummary& c : summary->cameras) {
      EXPECT_EQ(c.frames, kFrames) << c.name;
      EXPECT_EQ(c.queue_drops + c.camera_drops + c.incomplete, 0u) << c.name;
    }
    Expected<SessionReader> reader = SessionReader::Open(dir.path() / "s");
    ASSERT_TRUE(reader) << reader.status().ToString();
    for (size_t i = 0; i < reader->num_framesets(); ++i) {
      const FramesetEntry& set = reader->frameset_entry(i);
      for (size_t slot = 0; slot < set.frames.size(); ++slot) {
        EXPECT_NE(set.frames[slot], kMissingFrame)
            << "pulse " << set.pulse_id << " missing from camera " << slot;
      }
    }
    Expected<Frameset> last = reader->ReadFrameset(kFrames - 1);
    ASSERT_TRUE(last) << last.status().ToString();
    EXPECT_EQ(last->pulse_id, kFrames - 1);
    for (const auto& frame : last->frames) {
      ASSERT_TRUE(frame);
      EXPECT_EQ(frame->image.width(), 256);
      EXPECT_EQ(frame->meta.frame.timestamp_clock, TimestampClock::kDeviceCounter);
    }
    Expected<VerifyReport> verify = VerifySession(dir.path() / "s");
    ASSERT_TRUE(verify);
    EXPECT_TRUE(verify->ok());
  }
  for (ArvGvFakeCamera* fake : fakes) g_object_unref(fake);
}

}  // namespace
}  // namespace footscan
