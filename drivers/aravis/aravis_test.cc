// The Aravis backend against Aravis' in-process fake GigE Vision cameras, one per loopback
// address (127.0.0.2 ...; tools/ci/setup-loopback.sh adds them): enumeration, adjusted
// configuration, software-triggered streaming with per-frame metadata, packet loss reported
// as incomplete frames, and a camera killed mid-stream while the others go on.
#include "drivers/aravis/aravis_backend.h"

#include <arv.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <arpa/inet.h>

#include <chrono>
#include <map>
#include <set>
#include <string>
#include <thread>

#include "drivers/camera_manager.h"
#include "drivers/software_trigger.h"

namespace footscan {
namespace {

using std::chrono::milliseconds;

constexpr int kCameras = 3;  // on 127.0.0.2 .. 127.0.0.4

std::string AddressOf(int i) { return "127.0.0." + std::to_string(i + 2); }
std::string SerialOf(int i) { return "FSK" + std::to_string(i + 2); }

std::set<std::string> LoopbackAddresses() {
  std::set<std::string> addresses;
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return addresses;
  for (ifaddrs* it = list; it != nullptr; it = it->ifa_next) {
    if (it->ifa_addr == nullptr || it->ifa_addr->sa_family != AF_INET) continue;
    char text[INET_ADDRSTRLEN] = {};
    inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(it->ifa_addr)->sin_addr, text,
              sizeof(text));
    addresses.insert(text);
  }
  freeifaddrs(list);
  return addresses;
}

class AravisFakeCameraTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::set<std::string> present = LoopbackAddresses();
    for (int i = 0; i < kCameras; ++i) {
      ASSERT_TRUE(present.count(AddressOf(i)))
          << "loopback address " << AddressOf(i) << " is missing: run "
          << "`sudo tools/ci/setup-loopback.sh` (adds 127.0.0.2-9 on lo) and rerun the test";
    }
    for (int i = 0; i < kCameras; ++i) {
      ArvGvFakeCamera* fake =
          arv_gv_fake_camera_new_full(AddressOf(i).c_str(), SerialOf(i).c_str(), nullptr);
      ASSERT_TRUE(arv_gv_fake_camera_is_running(fake))
          << "fake camera on " << AddressOf(i) << " did not start: is UDP port 3956 on that "
          << "address taken by another fake camera (another test running in parallel)?";
      fakes_.push_back(fake);
    }
    ASSERT_TRUE(manager_.AddBackend(CreateAravisBackend()).ok());
  }
  void TearDown() override {
    cameras_.clear();
    for (ArvGvFakeCamera* fake : fakes_) {
      if (fake != nullptr) g_object_unref(fake);
    }
  }

  std::shared_ptr<Camera> Open(int i, CameraConfiguration config) {
    Expected<std::shared_ptr<Camera>> camera = manager_.OpenCamera("aravis:" + AddressOf(i));
    EXPECT_TRUE(camera) << camera.status().ToString();
    if (!camera) return nullptr;
    ValidationResult validation = (*camera)->Validate(config);
    EXPECT_NE(validation.status, ConfigurationStatus::kInvalid) << validation.ToString();
    Status configured = (*camera)->Configure(config);
    EXPECT_TRUE(configured.ok()) << configured.ToString();
    cameras_.push_back(*camera);
    return *camera;
  }

  static CameraConfiguration SmallConfig(TriggerMode mode) {
    CameraConfiguration config;
    config.roi = Roi{0, 0, 256, 128};
    config.exposure_s = 0.001;
    config.trigger_mode = mode;
    config.frame_rate_hz = 50.0;
    config.buffer_count = 16;
    config.frame_timeout_s = 0.2;
    return config;
  }

  CameraManager manager_;
  std::vector<ArvGvFakeCamera*> fakes_;
  std::vector<std::shared_ptr<Camera>> cameras_;
};

TEST_F(AravisFakeCameraTest, EnumeratesEveryFakeCamera) {
  DeviceList devices = manager_.ListDevices();
  EXPECT_TRUE(devices.errors.empty());
  std::map<std::string, CameraInfo> ours;
  for (const CameraInfo& info : devices.cameras) ours[info.serial] = info;
  for (int i = 0; i < kCameras; ++i) {
    ASSERT_TRUE(ours.count(SerialOf(i))) << SerialOf(i) << " not enumerated";
    const CameraInfo& info = ours[SerialOf(i)];
    EXPECT_EQ(info.backend, "aravis");
    EXPECT_EQ(info.transport, "GigE Vision");
    EXPECT_EQ(info.vendor, "Aravis");
    EXPECT_EQ(info.model, "Fake");
    EXPECT_EQ(info.address, AddressOf(i));
    EXPECT_EQ(info.uri, "aravis:Aravis-Fake-" + SerialOf(i));
    EXPECT_GT(info.sensor_width, 0);
    EXPECT_GT(info.sensor_height, 0);
    EXPECT_NE(std::find(info.pixel_formats.begin(), info.pixel_formats.end(), PixelFormat::kMono8),
              info.pixel_formats.end());
    EXPECT_NE(std::find(info.trigger_modes.begin(), info.trigger_modes.end(),
                        TriggerMode::kSoftware),
              info.trigger_modes.end());
    EXPECT_EQ(info.trigger_lines, std::vector<std::string>{"Line0"});
  }
  // Both the device id and the IP address open the camera.
  Expected<std::shared_ptr<Camera>> by_id = manager_.OpenCamera(ours[SerialOf(0)].uri);
  ASSERT_TRUE(by_id) << by_id.status().ToString();
  EXPECT_EQ((*by_id)->info().serial, SerialOf(0));
  EXPECT_EQ(manager_.OpenCamera("aravis:127.0.0.250").status().code(), StatusCode::kNotFound);
}

TEST_F(AravisFakeCameraTest, ValidateReportsAdjustedValues) {
  Expected<std::shared_ptr<Camera>> camera = manager_.OpenCamera("aravis:" + AddressOf(0));
  ASSERT_TRUE(camera);
  CameraConfiguration config;
  config.exposure_s = 1000.0;  // far beyond the fake camera's maximum
  config.gain_db = 1.0;
  config.roi = Roi{0, 0, 64, 64};
  ValidationResult result = (*camera)->Validate(config);
  EXPECT_EQ(result.status, ConfigurationStatus::kAdjusted) << result.ToString();
  EXPECT_LT(config.exposure_s, 1000.0);
  EXPECT_GT(config.exposure_s, 0.0);
  EXPECT_NE(result.ToString().find("exposure_s: 1000 ->"), std::string::npos) << result.ToString();
  EXPECT_EQ((*camera)->Validate(config).status, ConfigurationStatus::kValid) << "stable";
  ASSERT_TRUE((*camera)->Configure(config).ok());

  CameraConfiguration bad;
  bad.pixel_format = PixelFormat::kYuyv;
  bad.trigger_mode = TriggerMode::kHardware;
  bad.trigger_line = "Line7";
  ValidationResult invalid = (*camera)->Validate(bad);
  EXPECT_EQ(invalid.status, ConfigurationStatus::kInvalid);
  EXPECT_NE(invalid.ToString().find("pixel_format = YUYV"), std::string::npos);
  EXPECT_NE(invalid.ToString().find("trigger_line = 'Line7'"), std::string::npos);
}

TEST_F(AravisFakeCameraTest, SoftwareTriggeredStreamingCarriesMetadata) {
  std::vector<std::shared_ptr<Camera>> cameras;
  for (int i = 0; i < kCameras; ++i) {
    CameraConfiguration config = SmallConfig(TriggerMode::kSoftware);
    config.camera_id = static_cast<camera_id_t>(10 + i);
    cameras.push_back(Open(i, config));
    ASSERT_NE(cameras.back(), nullptr);
  }
  for (auto& camera : cameras) ASSERT_TRUE(camera->Start().ok());
  std::unique_ptr<TriggerSource> trigger = CreateSoftwareTriggerSource(cameras);
  constexpr int kFrames = 12;
  for (int n = 0; n < kFrames; ++n) {
    ASSERT_TRUE(trigger->Fire());
    for (int i = 0; i < kCameras; ++i) {
      Expected<Frame> frame = cameras[i]->WaitFrame(milliseconds(2000));
      ASSERT_TRUE(frame) << frame.status().ToString();
      const FrameMetadata& m = frame->metadata();
      EXPECT_EQ(m.status, FrameStatus::kComplete);
      EXPECT_EQ(m.pulse_id, static_cast<pulse_id_t>(n));
      EXPECT_EQ(m.sequence, static_cast<frame_id_t>(n));
      EXPECT_EQ(m.camera_id, static_cast<camera_id_t>(10 + i));
      EXPECT_EQ(m.width, 256);
      EXPECT_EQ(m.height, 128);
      EXPECT_EQ(m.bytes_used, 256u * 128u);
      EXPECT_EQ(m.timestamp_clock, TimestampClock::kDeviceCounter);
      EXPECT_GT(m.device_timestamp_ns, 0);
      EXPECT_GT(m.host_timestamp_ns, 0);
      EXPECT_NEAR(m.exposure_s, 0.001, 1e-6);
      EXPECT_EQ(frame->image().width(), 256);
    }
  }
  for (auto& camera : cameras) {
    CameraStatistics stats = camera->Statistics();
    EXPECT_EQ(stats.frames_delivered, static_cast<uint64_t>(kFrames));
    EXPECT_EQ(stats.frames_incomplete, 0u);
    EXPECT_EQ(stats.triggers_sent, static_cast<uint64_t>(kFrames));
    EXPECT_TRUE(camera->Stop().ok());
  }
  EXPECT_EQ(cameras[0]->GetPtpStatus().status().code(), StatusCode::kUnimplemented);
}

TEST_F(AravisFakeCameraTest, LostPacketsAreReportedAsIncompleteFrames) {
  g_object_set(fakes_[0], "gvsp-lost-ratio", 0.02, nullptr);  // 2 % of GVSP packets dropped
  CameraConfiguration config = SmallConfig(TriggerMode::kFreeRun);
  config.packet_size_bytes = 1500;  // ~23 packets per frame, so most frames lose one
  config.packet_resend = false;     // the fake camera does not answer resend requests
  std::shared_ptr<Camera> lossy = Open(0, config);
  std::shared_ptr<Camera> clean = Open(1, config);
  ASSERT_TRUE(lossy->Start().ok());
  ASSERT_TRUE(clean->Start().ok());
  int incomplete = 0, complete = 0, clean_complete = 0;
  uint64_t missing_in_frames = 0;
  const auto end = std::chrono::steady_clock::now() + milliseconds(1500);
  while (std::chrono::steady_clock::now() < end) {
    if (Expected<Frame> frame = lossy->WaitFrame(milliseconds(100))) {
      (frame->metadata().status == FrameStatus::kComplete ? complete : incomplete)++;
      // Aravis updates its stream statistics apart from the buffers, so a frame's missing
      // packets may be counted with a neighbour's: checked summed over the frames.
      if (frame->metadata().status == FrameStatus::kMissingPackets) {
        missing_in_frames += frame->metadata().missing_packets;
      }
    }
    while (Expected<Frame> frame = clean->WaitFrame(milliseconds(0))) {
      if (frame->metadata().status == FrameStatus::kComplete) ++clean_complete;
    }
  }
  CameraStatistics stats = lossy->Statistics();
  // The statistics count a frame when it is queued for the client: frames delivered after the
  // loop's last WaitFrame are counted there but were not taken here (one was, at load 20
  // under ASan). They are still in the queue, with any delivered after Statistics().
  int incomplete_queued = 0;
  while (Expected<Frame> frame = lossy->WaitFrame(milliseconds(0))) {
    if (frame->metadata().status != FrameStatus::kComplete) ++incomplete_queued;
  }
  EXPECT_TRUE(lossy->Stop().ok());
  EXPECT_TRUE(clean->Stop().ok());
  // 50 Hz for 1.5 s is ~75 frames; P(frame of 23 packets intact) = 0.98^23 = 0.63.
  EXPECT_GT(incomplete + static_cast<int>(stats.frames_dropped), 5)
      << "complete " << complete << ", incomplete " << incomplete;
  EXPECT_GT(complete, 5);
  EXPECT_GT(stats.missing_packets, 5u);
  EXPECT_GT(missing_in_frames, 0u);
  EXPECT_LE(missing_in_frames, stats.missing_packets);
  EXPECT_GE(stats.frames_incomplete, static_cast<uint64_t>(incomplete));
  EXPECT_LE(stats.frames_incomplete, static_cast<uint64_t>(incomplete + incomplete_queued));
  EXPECT_GT(clean_complete, 40) << "the camera without loss is unaffected";
}

TEST_F(AravisFakeCameraTest, KilledCameraIsReportedAndTheOthersGoOn) {
  CameraConfiguration config = SmallConfig(TriggerMode::kFreeRun);
  std::shared_ptr<Camera> victim = Open(0, config);
  std::shared_ptr<Camera> survivor = Open(1, config);
  ASSERT_TRUE(victim->Start().ok());
  ASSERT_TRUE(survivor->Start().ok());
  ASSERT_TRUE(victim->WaitFrame(milliseconds(1000)));
  ASSERT_TRUE(survivor->WaitFrame(milliseconds(1000)));

  g_object_unref(fakes_[0]);  // the camera dies: no more GVCP answers, no more frames
  fakes_[0] = nullptr;
  const auto killed = std::chrono::steady_clock::now();
  Status lost;
  while (std::chrono::steady_clock::now() - killed < std::chrono::seconds(20)) {
    Expected<Frame> frame = victim->WaitFrame(milliseconds(100));
    if (!frame && frame.status().code() != StatusCode::kTimeout) {
      lost = frame.status();
      break;
    }
  }
  const double detect_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  EXPECT_EQ(lost.code(), StatusCode::kUnavailable) << lost.ToString();
  EXPECT_NE(lost.message().find("control of the camera was lost"), std::string::npos);
  EXPECT_EQ(victim->state(), CameraState::kDisconnected);
  std::cerr << "[ info ] camera loss detected after " << detect_s << " s\n";

  int survivor_frames = 0;
  for (int i = 0; i < 10; ++i) {
    Expected<Frame> frame = survivor->WaitFrame(milliseconds(500));
    ASSERT_TRUE(frame) << "the surviving camera stopped: " << frame.status().ToString();
    ++survivor_frames;
  }
  EXPECT_EQ(survivor_frames, 10);
  EXPECT_EQ(victim->Start().code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(victim->Release().ok());
  EXPECT_TRUE(survivor->Stop().ok());
}

}  // namespace
}  // namespace footscan
