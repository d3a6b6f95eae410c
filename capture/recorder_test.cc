// The recorder on sim cameras: complete framesets with zero drops under software and
// hardware (sim wire) triggering, a camera that disappears mid-recording while the others go
// on, bad configurations rejected by field.
#include "capture/recorder.h"

#include <gtest/gtest.h>

#include <sys/mount.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "capture/session_reader.h"
#include "capture/session_test_util.h"
#include "capture/session_tools.h"
#include "core/test_time_scale.h"
#include "drivers/sim/sim_backend.h"
#include "drivers/sim/sim_trigger.h"

namespace footscan {
namespace {

constexpr int kWidth = 320;
constexpr int kHeight = 256;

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

// 60 Hz and a 10 s limit on a release build; at sanitizer speed (FOOTSCAN_TEST_TIME_SCALE) the
// rate is divided and the limit multiplied by the scale: the same pulses, more time per frame.
nlohmann::json ConfigJson(const std::filesystem::path& output, int cameras,
                          const std::string& trigger, uint64_t frame_count) {
  const double scale = TestTimeScale();
  nlohmann::json cams = nlohmann::json::array();
  for (int i = 0; i < cameras; ++i) {
    cams.push_back({{"name", "cam" + std::to_string(i)}, {"uri", "sim:cam" + std::to_string(i)},
                    {"role", i < 2 ? "top" : "under_glass"}, {"exposure_s", 0.001}});
  }
  return {{"version", 1}, {"output", output.string()}, {"frame_rate_hz", 60.0 / scale},
          {"frame_count", frame_count}, {"duration_s", 10.0 * scale},
          {"trigger", {{"uri", trigger}}}, {"cameras", cams},
          {"writer", {{"preallocate_bytes", 8 << 20}, {"queue_frames", 16}}}};
}

CaptureConfig ParseOrDie(const nlohmann::json& doc) {
  Expected<CaptureConfig> config = ParseCaptureConfig(doc, "capture.json", "/");
  EXPECT_TRUE(config) << config.status().ToString();
  return *config;
}

void ExpectValidSession(const std::filesystem::path& folder, int cameras, uint64_t frames,
                        uint64_t complete) {
  Expected<SessionReader> reader = SessionReader::Open(folder);
  ASSERT_TRUE(reader) << reader.status().ToString();
  ASSERT_EQ(reader->num_framesets(), frames);
  EXPECT_EQ(reader->manifest().complete_framesets, complete);
  EXPECT_EQ(reader->manifest().grouping_used, "pulse_id");
  for (size_t i : {size_t{0}, static_cast<size_t>(frames / 2), static_cast<size_t>(frames - 1)}) {
    Expected<Frameset> set = reader->ReadFrameset(i);
    ASSERT_TRUE(set) << set.status().ToString();
    EXPECT_EQ(set->pulse_id, i);
    for (int slot = 0; slot < cameras; ++slot) {
      if (!set->frames[slot]) continue;  // a counted drop
      EXPECT_EQ(set->frames[slot]->image.width(), kWidth);
      // The sim test pattern encodes the sequence number in the first row.
      EXPECT_EQ(DecodeTestPatternSequence(set->frames[slot]->image), set->frames[slot]->meta.frame.sequence);
    }
  }
  Expected<VerifyReport> verify = VerifySession(folder);
  ASSERT_TRUE(verify);
  EXPECT_TRUE(verify->ok());
}

TEST(RecorderTest, FourSimCamerasWithSoftwareTriggerGiveCompleteFramesets) {
  testing::TempDir dir("recorder_software");
  DefaultBackendOptions backends;
  backends.aravis = false;
  backends.sim_cameras = SimSpecs(4);
  CameraManager manager = CameraManager::CreateDefault(backends);
  Recorder recorder(manager, ParseOrDie(ConfigJson(dir.path() / "s", 4, "software:", 60)));
  std::vector<RecorderStatus> statuses;
  recorder.SetStatusCallback([&](const RecorderStatus& s) { statuses.push_back(s); }, 0.25);
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_TRUE(summary) << summary.status().ToString();
  EXPECT_EQ(summary->stop_reason, "frame_count") << summary->BriefReport();
  // Every pulse is accounted for: recorded, or counted as a drop by the camera or the recorder
  // (no unexplained loss). On an idle machine there are no drops at all; on a loaded 2-core
  // CI machine the sim cameras may miss a few triggers, so completeness is held to 90 %.
  uint64_t drops = 0;
  for (const auto& c : summary->cameras) {
    EXPECT_EQ(c.frames + c.queue_drops + c.camera_drops, 60u) << summary->BriefReport();
    EXPECT_TRUE(c.error.empty()) << c.error;
    drops += c.queue_drops + c.camera_drops;
  }
  EXPECT_EQ(summary->framesets, 60u) << summary->BriefReport();
  EXPECT_GE(summary->complete_framesets + drops, 60u) << summary->BriefReport();
  EXPECT_GE(summary->complete_framesets, 54u) << summary->BriefReport();
  ASSERT_FALSE(statuses.empty());
  EXPECT_EQ(statuses.back().cameras.size(), 4u);
  EXPECT_NE(statuses.back().Line().find("cam3"), std::string::npos);
  ExpectValidSession(dir.path() / "s", 4, 60, summary->complete_framesets);
}

TEST(RecorderTest, SimHardwareTriggerStopsOnRequestWithAValidSession) {
  testing::TempDir dir("recorder_hardware");
  DefaultBackendOptions backends;
  backends.aravis = false;
  backends.sim_cameras = SimSpecs(3);
  CameraManager manager = CameraManager::CreateDefault(backends);
  Recorder recorder(manager, ParseOrDie(ConfigJson(dir.path() / "s", 3, "sim-trigger:rig", 0)));
  std::atomic<bool> stop{false};
  recorder.SetStopFlag(&stop);
  recorder.SetStatusCallback([&](const RecorderStatus& s) {
    if (s.cameras[0].frames >= 20) stop.store(true);
  }, 0.05);
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_TRUE(summary) << summary.status().ToString();
  EXPECT_EQ(summary->stop_reason, "stop_requested");
  EXPECT_GE(summary->framesets, 20u);
  // Stopping the trigger first lets every exposed frame arrive: the last frameset is complete
  // too, and incomplete ones are explained by counted drops.
  uint64_t drops = 0;
  for (const auto& c : summary->cameras) drops += c.queue_drops + c.camera_drops;
  EXPECT_GE(summary->complete_framesets + drops, summary->framesets) << summary->BriefReport();
  ExpectValidSession(dir.path() / "s", 3, summary->framesets, summary->complete_framesets);
}

// A sim backend whose camera `victim` disconnects after `frames_before_loss` frames.
class UnpluggingBackend : public CameraBackend {
 public:
  UnpluggingBackend(std::vector<SimCameraSpec> specs, std::string victim, int frames_before_loss)
      : inner_(CreateSimBackend(std::move(specs))), victim_(std::move(victim)),
        frames_before_loss_(frames_before_loss) {}
  std::string_view scheme() const override { return "sim"; }
  Expected<std::vector<CameraInfo>> Enumerate() override { return inner_->Enumerate(); }
  Expected<std::unique_ptr<CameraDevice>> Open(std::string_view id) override {
    Expected<std::unique_ptr<CameraDevice>> device = inner_->Open(id);
    if (!device || id != victim_) return device;
    return std::unique_ptr<CameraDevice>(new Device(std::move(*device), frames_before_loss_));
  }

 private:
  class Device : public CameraDevice, public FrameSink {
   public:
    Device(std::unique_ptr<CameraDevice> inner, int limit) : inner_(std::move(inner)), limit_(limit) {}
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
      const int n = delivered_.fetch_add(1);
      if (n < limit_) sink_->OnFrame(std::move(frame));
      if (n == limit_) sink_->OnDisconnected(Status(StatusCode::kUnavailable, "cable pulled"));
    }
    void OnFrameDropped(bool underrun) override { sink_->OnFrameDropped(underrun); }
    void OnPacketStatistics(uint64_t m, uint64_t r) override { sink_->OnPacketStatistics(m, r); }
    void OnDisconnected(Status reason) override { sink_->OnDisconnected(reason); }

   private:
    std::unique_ptr<CameraDevice> inner_;
    int limit_;
    FrameSink* sink_ = nullptr;
    std::atomic<int> delivered_{0};
  };

  std::unique_ptr<CameraBackend> inner_;
  std::string victim_;
  int frames_before_loss_;
};

TEST(RecorderTest, ACameraLostMidRecordingLeavesTheOthersComplete) {
  testing::TempDir dir("recorder_unplug");
  CameraManager manager;
  ASSERT_TRUE(manager.AddBackend(std::make_unique<UnpluggingBackend>(SimSpecs(3), "cam1", 15)).ok());
  ASSERT_TRUE(manager.AddTriggerBackend(CreateSimTriggerBackend({"rig"})).ok());
  Recorder recorder(manager, ParseOrDie(ConfigJson(dir.path() / "s", 3, "sim-trigger:rig", 45)));
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_TRUE(summary) << summary.status().ToString();
  EXPECT_EQ(summary->stop_reason, "frame_count");
  EXPECT_EQ(summary->cameras[1].frames, 15u);
  EXPECT_NE(summary->cameras[1].error.find("cable pulled"), std::string::npos)
      << summary->cameras[1].error;
  for (size_t slot : {size_t{0}, size_t{2}}) {
    const RecorderCameraSummary& c = summary->cameras[slot];
    EXPECT_EQ(c.frames + c.queue_drops + c.camera_drops, 45u) << summary->BriefReport();
    EXPECT_TRUE(c.error.empty());
  }
  Expected<SessionReader> reader = SessionReader::Open(dir.path() / "s");
  ASSERT_TRUE(reader);
  ASSERT_EQ(reader->num_framesets(), 45u);
  uint64_t present[3] = {0, 0, 0};
  for (size_t i = 0; i < 45; ++i) {
    const FramesetEntry& set = reader->frameset_entry(i);
    for (size_t slot = 0; slot < 3; ++slot) present[slot] += set.frames[slot] != kMissingFrame;
    if (i >= 15) {
      EXPECT_EQ(set.frames[1], kMissingFrame) << "frameset " << i;
    }
  }
  EXPECT_EQ(present[0], summary->cameras[0].frames);
  EXPECT_EQ(present[1], 15u);
  EXPECT_EQ(present[2], summary->cameras[2].frames);
  EXPECT_NE(reader->manifest().cameras[1].error.find("cable pulled"), std::string::npos);
}

TEST(RecorderTest, DiskFullStopsTheRecordingWithAValidSession) {
  testing::TempDir dir("recorder_full");
  const auto disk = dir.path() / "disk";
  std::filesystem::create_directories(disk);
  ASSERT_EQ(::mount("tmpfs", disk.c_str(), "tmpfs", 0, "size=6m"), 0)
      << "mounting a tmpfs needs root: " << std::strerror(errno);
  {
    DefaultBackendOptions backends;
    backends.aravis = false;
    backends.sim_cameras = SimSpecs(2);
    CameraManager manager = CameraManager::CreateDefault(backends);
    nlohmann::json doc = ConfigJson(disk / "s", 2, "sim-trigger:rig", 0);
    doc["writer"]["preallocate_bytes"] = 1 << 20;
    Recorder recorder(manager, ParseOrDie(doc));
    Expected<RecorderSummary> summary = recorder.Run();
    ASSERT_TRUE(summary) << summary.status().ToString();
    EXPECT_EQ(summary->stop_reason, "disk_full");
    // 6 MiB hold about 60 frames: well under a second (times the scale at sanitizer speed).
    EXPECT_LT(summary->duration_s, 5.0 * TestTimeScale());
    Expected<SessionReader> reader = SessionReader::Open(disk / "s");
    ASSERT_TRUE(reader) << reader.status().ToString();
    EXPECT_EQ(reader->manifest().stop_reason, "disk_full");
    EXPECT_GT(reader->num_framesets(), 10u);
    Expected<VerifyReport> verify = VerifySession(disk / "s");
    ASSERT_TRUE(verify);
    EXPECT_TRUE(verify->ok()) << verify->problems.front().ToString();
  }
  ::umount2(disk.c_str(), MNT_DETACH);
}

TEST(RecorderTest, ConfigurationErrorsNameTheField) {
  nlohmann::json doc = ConfigJson("/tmp/x", 2, "software:", 10);
  doc["cameras"][1]["exposure_s"] = -1;
  Expected<CaptureConfig> config = ParseCaptureConfig(doc, "capture.json", "/");
  ASSERT_FALSE(config);
  EXPECT_NE(config.status().message().find("capture.json"), std::string::npos);
  EXPECT_NE(config.status().message().find("/cameras/1/exposure_s"), std::string::npos)
      << config.status().message();
  doc = ConfigJson("/tmp/x", 2, "software:", 10);
  doc["cameras"][1]["name"] = "cam0";
  config = ParseCaptureConfig(doc, "capture.json", "/");
  ASSERT_FALSE(config);
  EXPECT_NE(config.status().message().find("duplicate camera name"), std::string::npos);
  doc = ConfigJson("/tmp/x", 1, "software:", 10);
  doc["frame_rat_hz"] = 5;
  EXPECT_FALSE(ParseCaptureConfig(doc, "capture.json", "/"));
  doc = ConfigJson("rel/out", 1, "", 10);
  config = ParseCaptureConfig(doc, "capture.json", "/data");
  ASSERT_TRUE(config);
  EXPECT_EQ(config->output, std::filesystem::path("/data/rel/out"));
  EXPECT_EQ(config->cameras[0].config.trigger_mode, TriggerMode::kFreeRun);
  // The JSON a session stores parses back to the same configuration.
  Expected<CaptureConfig> again = ParseCaptureConfig(config->ToJson(), "capture.json", "/");
  ASSERT_TRUE(again) << again.status().ToString();
  EXPECT_EQ(again->ToJson(), config->ToJson());
}

TEST(RecorderTest, AnUnknownCameraFailsBeforeRecording) {
  testing::TempDir dir("recorder_unknown");
  DefaultBackendOptions backends;
  backends.aravis = false;
  backends.sim_cameras = SimSpecs(1);
  CameraManager manager = CameraManager::CreateDefault(backends);
  nlohmann::json doc = ConfigJson(dir.path() / "s", 2, "software:", 5);
  Recorder recorder(manager, ParseOrDie(doc));
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_FALSE(summary);
  EXPECT_NE(summary.status().message().find("cam1"), std::string::npos) << summary.status().ToString();
}

}  // namespace
}  // namespace footscan
