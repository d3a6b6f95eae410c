// Camera faults through the recorder (issue 13): a camera that delivers corrupt frames (an
// injected fault on the sim backend) and a fake GigE camera killed mid-recording. (Lost GVSP
// packets from an Aravis fake camera through the recorder are not tested here: under ASan the
// driver counted 65409 dropped frames after a lost packet and misnumbered the pulses, open
// finding F5 in docs/reliability.md.) Corrupt frames are counted per camera
// ("incomplete") and never stored, so no frameset holds one (their framesets lack that camera
// and are not complete); every pulse is accounted for per camera and per frameset, the session
// verifies, and the other cameras go on.
#include <arv.h>
#include <gtest/gtest.h>

#include <atomic>
#include <iostream>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "capture/recorder.h"
#include "capture/session_reader.h"
#include "capture/session_test_util.h"
#include "capture/session_tools.h"
#include "core/test_time_scale.h"
#include "drivers/aravis/aravis_backend.h"
#include "drivers/sim/sim_backend.h"
#include "drivers/sim/sim_trigger.h"

namespace footscan {
namespace {

constexpr int kWidth = 256;
constexpr int kHeight = 128;

std::vector<SimCameraSpec> SimSpecs(int n) {
  std::vector<SimCameraSpec> specs;
  for (int i = 0; i < n; ++i) {
    SimCameraSpec spec;
    spec.name = "cam" + std::to_string(i);
    spec.sensor_width = kWidth;
    spec.sensor_height = kHeight;
    specs.push_back(spec);
  }
  return specs;
}

// Every `period`-th frame of the camera `victim` (device frame ids 2, 2 + period, ...) arrives
// with lost packets: status kMissingPackets and rows 40..79 left as zeros (stale buffer
// content), as a GigE Vision driver delivers a frame whose packets never came.
class CorruptingBackend : public CameraBackend {
 public:
  CorruptingBackend(std::vector<SimCameraSpec> specs, std::string victim, uint64_t period)
      : inner_(CreateSimBackend(std::move(specs))), victim_(std::move(victim)), period_(period) {}
  std::string_view scheme() const override { return "sim"; }
  Expected<std::vector<CameraInfo>> Enumerate() override { return inner_->Enumerate(); }
  Expected<std::unique_ptr<CameraDevice>> Open(std::string_view id) override {
    Expected<std::unique_ptr<CameraDevice>> device = inner_->Open(id);
    if (!device || id != victim_) return device;
    return std::unique_ptr<CameraDevice>(new Device(std::move(*device), period_));
  }
  static bool Corrupted(uint64_t device_frame_id, uint64_t period) {
    return device_frame_id % period == 2;
  }

 private:
  class Device : public CameraDevice, public FrameSink {
   public:
    Device(std::unique_ptr<CameraDevice> inner, uint64_t period) : inner_(std::move(inner)), period_(period) {}
    const CameraInfo& info() const override { return inner_->info(); }
    ValidationResult Validate(CameraConfiguration& c) const override { return inner_->Validate(c); }
    Status Configure(const CameraConfiguration& c) override { return inner_->Configure(c); }
    size_t PayloadBytes() const override { return inner_->PayloadBytes(); }
    Status Start(std::shared_ptr<BufferPool> pool, FrameSink& sink) override {
      sink_ = &sink;
      return inner_->Start(std::move(pool), *this);
    }
    Status Stop() override { return inner_->Stop(); }
    Status Trigger(pulse_id_t pulse) override { return inner_->Trigger(pulse); }
    void Close() override { inner_->Close(); }
    void OnFrame(Frame frame) override {
      if (Corrupted(frame.metadata().device_frame_id, period_)) {
        frame.mutable_metadata().status = FrameStatus::kMissingPackets;
        frame.mutable_metadata().missing_packets = 4;
        const ImageView view = frame.image();
        for (int y = 40; y < 80; ++y) std::memset(view.Row(y), 0, static_cast<size_t>(view.width()));
      }
      sink_->OnFrame(std::move(frame));
    }
    void OnFrameDropped(bool underrun) override { sink_->OnFrameDropped(underrun); }
    void OnPacketStatistics(uint64_t m, uint64_t r) override { sink_->OnPacketStatistics(m, r); }
    void OnDisconnected(Status reason) override { sink_->OnDisconnected(reason); }

   private:
    std::unique_ptr<CameraDevice> inner_;
    uint64_t period_;
    FrameSink* sink_ = nullptr;
  };

  std::unique_ptr<CameraBackend> inner_;
  std::string victim_;
  uint64_t period_;
};

CaptureConfig ParseOrDie(const nlohmann::json& doc) {
  Expected<CaptureConfig> config = ParseCaptureConfig(doc, "capture.json", "/");
  EXPECT_TRUE(config) << config.status().ToString();
  return config ? *config : CaptureConfig{};
}

// 60 Hz, at most 10 s; at sanitizer speed the rate divided and the limit multiplied by
// FOOTSCAN_TEST_TIME_SCALE (the same pulses, more time for each).
nlohmann::json SimConfig(const std::filesystem::path& output, int cameras, uint64_t frames) {
  const double scale = TestTimeScale();
  nlohmann::json cams = nlohmann::json::array();
  for (int i = 0; i < cameras; ++i) {
    cams.push_back({{"name", "cam" + std::to_string(i)}, {"uri", "sim:cam" + std::to_string(i)},
                    {"exposure_s", 0.001}});
  }
  return {{"version", 1}, {"output", output.string()}, {"frame_rate_hz", 60.0 / scale},
          {"frame_count", frames}, {"duration_s", 10.0 * scale},
          {"trigger", {{"uri", "sim-trigger:rig"}}},
          {"cameras", cams}, {"writer", {{"preallocate_bytes", 4 << 20}}}};
}

TEST(RecorderFaultsTest, CorruptFramesAreFlaggedAndNeverPartOfAFrameset) {
  constexpr uint64_t kFrames = 40;
  constexpr uint64_t kPeriod = 5;  // frames 2, 7, ..., 37 of cam1: 8 corrupt frames
  testing::TempDir dir("recorder_corrupt");
  CameraManager manager;
  ASSERT_TRUE(manager.AddBackend(std::make_unique<CorruptingBackend>(SimSpecs(3), "cam1", kPeriod)).ok());
  ASSERT_TRUE(manager.AddTriggerBackend(CreateSimTriggerBackend({"rig"})).ok());
  Recorder recorder(manager, ParseOrDie(SimConfig(dir.path() / "s", 3, kFrames)));
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_TRUE(summary) << summary.status().ToString();
  EXPECT_EQ(summary->stop_reason, "frame_count") << summary->BriefReport();
  // Per camera: every pulse is a stored frame, a corrupt (counted, not stored) one, or a drop.
  uint64_t drops = 0;
  for (const RecorderCameraSummary& c : summary->cameras) {
    EXPECT_EQ(c.frames + c.incomplete + c.queue_drops + c.camera_drops, kFrames) << summary->BriefReport();
    EXPECT_TRUE(c.error.empty()) << c.error;
    drops += c.queue_drops + c.camera_drops;
  }
  const RecorderCameraSummary& victim = summary->cameras[1];
  EXPECT_EQ(summary->cameras[0].incomplete, 0u);
  EXPECT_EQ(summary->cameras[2].incomplete, 0u);
  EXPECT_LE(victim.incomplete, kFrames / kPeriod);
  EXPECT_GE(victim.incomplete + victim.camera_drops, kFrames / kPeriod) << summary->BriefReport();

  Expected<SessionReader> reader = SessionReader::Open(dir.path() / "s");
  ASSERT_TRUE(reader) << reader.status().ToString();
  // No corrupt frame is in the session.
  EXPECT_EQ(reader->frames(1).size(), victim.frames);
  for (const FrameLocation& frame : reader->frames(1)) {
    EXPECT_EQ(frame.meta.frame.status, FrameStatus::kComplete);
    EXPECT_FALSE(CorruptingBackend::Corrupted(frame.meta.frame.device_frame_id, kPeriod))
        << "corrupt frame " << frame.meta.frame.device_frame_id << " was stored";
  }
  // Every pulse has its frameset; a corrupt frame's frameset lacks camera 1.
  ASSERT_EQ(reader->num_framesets(), kFrames);
  uint64_t complete = 0, without_victim = 0;
  for (size_t i = 0; i < reader->num_framesets(); ++i) {
    Expected<Frameset> set = reader->ReadFrameset(i);
    ASSERT_TRUE(set) << set.status().ToString();
    EXPECT_EQ(set->pulse_id, i);
    for (size_t slot = 0; slot < 3; ++slot) {
      if (!set->frames[slot]) continue;
      // The sim test pattern encodes its frame number in the first row.
      EXPECT_EQ(DecodeTestPatternSequence(set->frames[slot]->image),
                set->frames[slot]->meta.frame.device_frame_id);
      EXPECT_NE(set->frames[slot]->image.Row(60)[100], 0) << "a zeroed (corrupt) row in a frameset";
    }
    without_victim += !set->frames[1];
    complete += set->frames[0] && set->frames[1] && set->frames[2];
  }
  EXPECT_EQ(complete, summary->complete_framesets);
  EXPECT_EQ(without_victim, kFrames - victim.frames);
  EXPECT_LE(summary->complete_framesets, kFrames - victim.incomplete);
  EXPECT_GE(summary->complete_framesets + drops + victim.incomplete, kFrames) << summary->BriefReport();
  Expected<VerifyReport> verify = VerifySession(dir.path() / "s");
  ASSERT_TRUE(verify);
  EXPECT_TRUE(verify->ok()) << verify->problems.front().ToString();
}

// Two Aravis fake GigE cameras on 127.0.0.8 and .9 (tools/ci/setup-loopback.sh), away from the
// addresses of the drivers' and recorder_aravis' rigs.
class FakeGigERig {
 public:
  FakeGigERig() {
    for (int i = 0; i < 2; ++i) {
      ArvGvFakeCamera* fake = arv_gv_fake_camera_new_full(Address(i).c_str(),
                                                          ("FSF" + std::to_string(i)).c_str(), nullptr);
      running_ = running_ && arv_gv_fake_camera_is_running(fake);
      fakes_.push_back(fake);
    }
  }
  ~FakeGigERig() {
    for (ArvGvFakeCamera* fake : fakes_) {
      if (fake != nullptr) g_object_unref(fake);
    }
  }
  static std::string Address(int i) { return "127.0.0." + std::to_string(8 + i); }
  bool running() const { return running_; }
  ArvGvFakeCamera* fake(int i) const { return fakes_[i]; }
  void Kill(int i) {
    g_object_unref(fakes_[i]);  // no more GVCP answers, no more frames
    fakes_[i] = nullptr;
  }

 private:
  std::vector<ArvGvFakeCamera*> fakes_;
  bool running_ = true;
};

CaptureConfig GigEConfig(const std::filesystem::path& output, uint64_t frames, double duration_s) {
  nlohmann::json cameras = nlohmann::json::array();
  for (int i = 0; i < 2; ++i) {
    cameras.push_back({{"name", "gige" + std::to_string(i)}, {"uri", "aravis:" + FakeGigERig::Address(i)},
                       {"roi", {0, 0, kWidth, kHeight}}, {"exposure_s", 0.001},
                       {"packet_size_bytes", 1500}});  // ~23 packets per frame
  }
  // 5 Hz: the fake camera emits a software-triggered frame on its next 25 Hz clock tick
  // (recorder_aravis_test), so a trigger is never merged with the next one. At sanitizer speed
  // the rate is divided and the limit multiplied by FOOTSCAN_TEST_TIME_SCALE.
  const double scale = TestTimeScale();
  const nlohmann::json doc = {{"version", 1}, {"output", output.string()},
                              {"frame_rate_hz", 5.0 / scale}, {"frame_count", frames},
                              {"duration_s", duration_s * scale},
                              {"trigger", {{"uri", "software:"}}}, {"cameras", cameras},
                              {"writer", {{"preallocate_bytes", 4 << 20}}}};
  CaptureConfig config = ParseOrDie(doc);
  for (CaptureCamera& camera : config.cameras) camera.config.packet_resend = false;
  return config;
}

// The killed camera is reported and the other one goes on recording every pulse; its frames
// are stored and the session verifies. Finding F4 (docs/reliability.md), fixed: the software
// trigger sent TriggerSoftware to the cameras one after the other, and each command to the
// dead camera waited for Aravis' GVCP timeouts (2.5-5 s), so the survivor was triggered only
// every few seconds (5 of the 20 pulses after the death). Now each camera has its own sender
// and a camera that is gone or still busy misses the pulse alone.
TEST(RecorderFaultsTest, AFakeGigECameraKilledMidRecordingIsReportedAndTheOtherGoesOn) {
  // 6 s at 5 Hz; camera 0 dies after ~1 s, and Aravis sees the loss of control (heartbeat)
  // some seconds later: the recording must last that long for the loss to be reported.
  constexpr uint64_t kFrames = 30;
  FakeGigERig rig;
  ASSERT_TRUE(rig.running()) << "no fake camera on 127.0.0.8/9: run `sudo tools/ci/setup-loopback.sh`";
  testing::TempDir dir("recorder_killed_camera");
  CameraManager manager;
  ASSERT_TRUE(manager.AddBackend(CreateAravisBackend()).ok());
  Recorder recorder(manager, GigEConfig(dir.path() / "s", kFrames, 12.0));
  std::atomic<bool> killed{false};
  recorder.SetStatusCallback([&](const RecorderStatus& s) {
    if (!killed.load() && s.cameras[0].frames >= 5) {
      rig.Kill(0);
      killed.store(true);
    }
  }, 0.05);
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_TRUE(summary) << summary.status().ToString();
  ASSERT_TRUE(killed.load());
  const RecorderCameraSummary& dead = summary->cameras[0];
  const RecorderCameraSummary& survivor = summary->cameras[1];
  EXPECT_NE(dead.error.find("control of the camera was lost"), std::string::npos) << dead.error;
  EXPECT_GE(dead.frames, 5u);
  EXPECT_LT(dead.frames, kFrames);
  EXPECT_TRUE(survivor.error.empty()) << survivor.error;
  EXPECT_EQ(survivor.incomplete + survivor.queue_drops, 0u) << summary->BriefReport();

  Expected<SessionReader> reader = SessionReader::Open(dir.path() / "s");
  ASSERT_TRUE(reader) << reader.status().ToString();
  EXPECT_NE(reader->manifest().cameras[0].error.find("control of the camera was lost"), std::string::npos);
  ASSERT_EQ(reader->frames(0).size(), dead.frames);
  ASSERT_EQ(reader->frames(1).size(), survivor.frames);
  // The survivor records on after the death, and the dead camera's slots stay missing.
  const pulse_id_t last_dead = reader->frames(0).back().meta.frame.pulse_id;
  uint64_t after = 0;
  for (const FrameLocation& f : reader->frames(1)) after += f.meta.frame.pulse_id > last_dead;
  // Every pulse reached the survivor: its frames are pulses 0, 1, 2, ... without a hole, and
  // the 30 pulses took about 6 s, not the seconds of GVCP timeouts per pulse.
  for (size_t i = 0; i < reader->frames(1).size(); ++i) {
    EXPECT_EQ(reader->frames(1)[i].meta.frame.pulse_id, i) << summary->BriefReport();
  }
  EXPECT_EQ(survivor.frames, kFrames) << summary->BriefReport();
  EXPECT_GE(after, kFrames - 1 - last_dead) << summary->BriefReport();
  EXPECT_LT(summary->duration_s, 10.0 * TestTimeScale()) << summary->BriefReport();
  for (size_t i = 0; i < reader->num_framesets(); ++i) {
    const FramesetEntry& set = reader->frameset_entry(i);
    EXPECT_NE(set.frames[1], kMissingFrame) << "pulse " << set.pulse_id;
    if (set.pulse_id > last_dead) {
      EXPECT_EQ(set.frames[0], kMissingFrame);
    }
  }
  std::cout << "[ info ] camera 0 killed after pulse " << last_dead << "; the survivor recorded "
            << after << " frames after it in " << summary->duration_s << " s (" << kFrames
            << " pulses planned at 5 Hz), at ms:";
  for (const FrameLocation& f : reader->frames(1)) {
    if (f.meta.frame.pulse_id > last_dead) {
      std::cout << " " << (f.meta.frame.host_timestamp_ns - reader->frames(1).front().meta.frame.host_timestamp_ns) / 1000000;
    }
  }
  std::cout << "\n";
  Expected<VerifyReport> verify = VerifySession(dir.path() / "s");
  ASSERT_TRUE(verify);
  EXPECT_TRUE(verify->ok()) << verify->problems.front().ToString();
}

// Lost GVSP packets (4 % of camera 0's packets dropped by the fake camera, no resend) through
// the recorder with the software trigger (finding F5, docs/reliability.md): frames with
// missing packets are counted incomplete and not stored; the frame-id gaps they leave do not
// count as thousands of drops nor shift the pulse ids of later frames, so each stored frame of
// the lossy camera belongs to the pulse it says (its host time is that of the clean camera's
// frame of the same pulse, 200 ms between pulses) and the clean camera has every pulse.
TEST(RecorderFaultsTest, LostPacketsGiveIncompleteFramesNotShiftedPulses) {
  constexpr uint64_t kFrames = 15;  // 3 s at 5 Hz
  FakeGigERig rig;
  ASSERT_TRUE(rig.running()) << "no fake camera on 127.0.0.8/9: run `sudo tools/ci/setup-loopback.sh`";
  g_object_set(rig.fake(0), "gvsp-lost-ratio", 0.04, nullptr);
  testing::TempDir dir("recorder_lost_packets");
  CameraManager manager;
  ASSERT_TRUE(manager.AddBackend(CreateAravisBackend()).ok());
  Recorder recorder(manager, GigEConfig(dir.path() / "s", kFrames, 12.0));
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_TRUE(summary) << summary.status().ToString();
  const RecorderCameraSummary& lossy = summary->cameras[0];
  const RecorderCameraSummary& clean = summary->cameras[1];
  std::cout << "[ info ] " << summary->BriefReport();
  EXPECT_EQ(clean.frames, kFrames) << summary->BriefReport();
  EXPECT_EQ(clean.incomplete, 0u);
  // At ~23 packets per frame and 4 % loss most frames lose a packet; none is stored.
  EXPECT_GE(lossy.incomplete, 1u) << summary->BriefReport();
  EXPECT_LE(lossy.frames + lossy.incomplete + lossy.camera_drops + lossy.queue_drops, kFrames + 1)
      << summary->BriefReport();
  EXPECT_LE(lossy.camera_drops, kFrames) << "frame-id gaps counted as drops: " << summary->BriefReport();

  Expected<SessionReader> reader = SessionReader::Open(dir.path() / "s");
  ASSERT_TRUE(reader) << reader.status().ToString();
  EXPECT_LE(reader->num_framesets(), kFrames);
  for (size_t i = 0; i < reader->num_framesets(); ++i) {
    const FramesetEntry& set = reader->frameset_entry(i);
    EXPECT_LT(set.pulse_id, kFrames);
    ASSERT_NE(set.frames[1], kMissingFrame) << "the clean camera lacks pulse " << set.pulse_id;
    if (set.frames[0] == kMissingFrame) continue;
    const int64_t t0 = reader->frames(0)[set.frames[0]].meta.frame.host_timestamp_ns;
    const int64_t t1 = reader->frames(1)[set.frames[1]].meta.frame.host_timestamp_ns;
    // Half the 200 ms between pulses (both times the scale at sanitizer speed).
    EXPECT_LT(static_cast<double>(std::abs(t0 - t1)), 100e6 * TestTimeScale()) << "pulse " << set.pulse_id << ": the cameras' frames "
                                              << (t0 - t1) / 1e6 << " ms apart (a shifted pulse id)";
  }
  Expected<VerifyReport> verify = VerifySession(dir.path() / "s");
  ASSERT_TRUE(verify);
  EXPECT_TRUE(verify->ok()) << verify->problems.front().ToString();
}

}  // namespace
}  // namespace footscan
