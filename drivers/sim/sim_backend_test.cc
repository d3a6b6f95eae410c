// The camera API exercised through the sim backend: state machine, validation, the three
// trigger modes, pulse ids, buffer underruns and the test pattern.
#include "drivers/sim/sim_backend.h"

#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <thread>

#include "drivers/camera_manager.h"
#include "drivers/sim/sim_trigger.h"
#include "drivers/software_trigger.h"

namespace footscan {
namespace {

using std::chrono::milliseconds;

SimCameraSpec SmallSpec(const std::string& name, const std::string& wire = "rig") {
  SimCameraSpec spec;
  spec.name = name;
  spec.sensor_width = 64;
  spec.sensor_height = 48;
  spec.trigger_wire = wire;
  return spec;
}

CameraManager ManagerWith(std::vector<SimCameraSpec> specs) {
  DefaultBackendOptions options;
  options.aravis = false;
  options.sim_cameras = std::move(specs);
  options.sim_trigger_wires = {"rig", "other"};
  return CameraManager::CreateDefault(options);
}

std::shared_ptr<Camera> OpenConfigured(CameraManager& manager, const std::string& uri,
                                       CameraConfiguration config) {
  Expected<std::shared_ptr<Camera>> camera = manager.OpenCamera(uri);
  EXPECT_TRUE(camera) << camera.status().ToString();
  if (!camera) return nullptr;
  ValidationResult validation = (*camera)->Validate(config);
  EXPECT_NE(validation.status, ConfigurationStatus::kInvalid) << validation.ToString();
  Status configured = (*camera)->Configure(config);
  EXPECT_TRUE(configured.ok()) << configured.ToString();
  return *camera;
}

TEST(SimBackendTest, ListsCamerasAndTriggersAndOpensByUri) {
  CameraManager manager = ManagerWith({SmallSpec("cam0"), SmallSpec("cam1")});
  DeviceList devices = manager.ListDevices();
  EXPECT_TRUE(devices.errors.empty());
  ASSERT_EQ(devices.cameras.size(), 2u);
  EXPECT_EQ(devices.cameras[0].uri, "sim:cam0");
  EXPECT_EQ(devices.cameras[1].serial, "SIM-cam1");
  EXPECT_EQ(devices.cameras[0].sensor_width, 64);
  EXPECT_EQ(devices.cameras[0].trigger_modes.size(), 3u);
  ASSERT_EQ(devices.trigger_sources.size(), 2u);
  EXPECT_EQ(devices.trigger_sources[0].uri, "sim-trigger:rig");

  EXPECT_EQ(manager.OpenCamera("sim:nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(manager.OpenCamera("gige:cam0").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(manager.OpenCamera("cam0").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(manager.OpenTriggerSource("sim-trigger:nope").status().code(),
            StatusCode::kNotFound);
  EXPECT_EQ(manager.AddBackend(CreateSimBackend({})).code(), StatusCode::kAlreadyExists);
}

TEST(SimBackendTest, ValidateAnswersValidAdjustedInvalid) {
  CameraManager manager = ManagerWith({SmallSpec("cam0")});
  std::shared_ptr<Camera> camera = *manager.OpenCamera("sim:cam0");

  CameraConfiguration config;
  config.exposure_s = 0.002;
  ValidationResult valid = camera->Validate(config);
  EXPECT_EQ(valid.status, ConfigurationStatus::kValid) << valid.ToString();
  EXPECT_EQ(config.roi, (Roi{0, 0, 64, 48})) << "width 0 means the full sensor";

  config.roi = Roi{3, 5, 30, 1000};   // step 8: x 3 -> 0, width 30 -> 24, height -> 48
  config.exposure_s = 0.0020004;      // step 1 µs
  config.gain_db = 40.0;              // max 24 dB
  config.buffer_count = 1;            // min 2
  ValidationResult adjusted = camera->Validate(config);
  EXPECT_EQ(adjusted.status, ConfigurationStatus::kAdjusted);
  EXPECT_EQ(config.roi, (Roi{0, 0, 24, 48}));
  EXPECT_NEAR(config.exposure_s, 0.002, 1e-12);
  EXPECT_DOUBLE_EQ(config.gain_db, 24.0);
  EXPECT_EQ(config.buffer_count, 2);
  EXPECT_GE(adjusted.adjustments.size(), 5u) << adjusted.ToString();
  EXPECT_NE(adjusted.ToString().find("gain_db: 40 -> 24"), std::string::npos)
      << adjusted.ToString();
  EXPECT_EQ(camera->Validate(config).status, ConfigurationStatus::kValid)
      << "an adjusted configuration validates as valid";

  CameraConfiguration bad;
  bad.pixel_format = PixelFormat::kRgb8;
  bad.exposure_s = -1.0;
  ValidationResult invalid = camera->Validate(bad);
  EXPECT_EQ(invalid.status, ConfigurationStatus::kInvalid);
  EXPECT_EQ(invalid.problems.size(), 2u) << invalid.ToString();
  Status refused = camera->Configure(bad);
  EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(refused.message().find("pixel_format = RGB8"), std::string::npos) << refused.message();

  CameraConfiguration unvalidated;
  unvalidated.gain_db = 99.0;
  EXPECT_EQ(camera->Configure(unvalidated).code(), StatusCode::kInvalidArgument)
      << "an adjustable configuration must go through Validate() first";
  EXPECT_EQ(camera->state(), CameraState::kAcquired);
}

TEST(SimBackendTest, StateMachineRefusesCallsInTheWrongState) {
  CameraManager manager = ManagerWith({SmallSpec("cam0")});
  std::shared_ptr<Camera> camera = *manager.OpenCamera("sim:cam0");
  EXPECT_EQ(camera->Start().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(camera->Trigger().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(camera->WaitFrame(milliseconds(1)).status().code(), StatusCode::kFailedPrecondition);
  CameraConfiguration config;
  ASSERT_EQ(camera->Validate(config).status, ConfigurationStatus::kValid);
  ASSERT_TRUE(camera->Configure(config).ok());
  ASSERT_TRUE(camera->Start().ok());
  EXPECT_EQ(camera->state(), CameraState::kRunning);
  Status again = camera->Start();
  EXPECT_EQ(again.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(again.message().find("state 'running'"), std::string::npos) << again.message();
  EXPECT_EQ(camera->Configure(config).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(camera->Release().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(camera->Trigger().code(), StatusCode::kFailedPrecondition) << "free-run camera";
  EXPECT_EQ(camera->SetFrameCallback([](Frame) {}).code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(camera->Stop().ok());
  EXPECT_TRUE(camera->Stop().ok()) << "Stop is idempotent";
  ASSERT_TRUE(camera->Release().ok());
  EXPECT_EQ(camera->state(), CameraState::kReleased);
  EXPECT_EQ(camera->Configure(config).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(camera->Start().code(), StatusCode::kFailedPrecondition);
}

TEST(SimBackendTest, FreeRunDeliversAtTheFrameRateWithMetadata) {
  CameraManager manager = ManagerWith({SmallSpec("cam0")});
  CameraConfiguration config;
  config.camera_id = 7;
  config.frame_rate_hz = 100.0;
  config.exposure_s = 0.001;
  config.gain_db = 3.0;
  std::shared_ptr<Camera> camera = OpenConfigured(manager, "sim:cam0", config);
  ASSERT_TRUE(camera->Start().ok());
  std::vector<FrameMetadata> frames;
  for (int i = 0; i < 20; ++i) {
    Expected<Frame> frame = camera->WaitFrame(milliseconds(500));
    ASSERT_TRUE(frame) << frame.status().ToString();
    frames.push_back(frame->metadata());
    EXPECT_EQ(DecodeTestPatternSequence(frame->image()), frame->metadata().device_frame_id);
  }
  ASSERT_TRUE(camera->Stop().ok());
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].sequence, i);
    EXPECT_EQ(frames[i].camera_id, 7u);
    EXPECT_EQ(frames[i].camera_uri, "sim:cam0");
    EXPECT_EQ(frames[i].status, FrameStatus::kComplete);
    EXPECT_EQ(frames[i].timestamp_clock, TimestampClock::kSimulated);
    EXPECT_EQ(frames[i].pulse_id, kInvalidId<pulse_id_t>);
    EXPECT_DOUBLE_EQ(frames[i].exposure_s, 0.001);
    EXPECT_DOUBLE_EQ(frames[i].gain_db, 3.0);
    EXPECT_EQ(frames[i].width, 64);
    EXPECT_GT(frames[i].host_timestamp_ns, 0);
  }
  // 19 periods of 10 ms on an absolute schedule; ±20 ms allows for wake-up latency on a loaded
  // CI machine (a wrong rate, e.g. 50 or 200 Hz, is off by 95 ms or more).
  double span_s = (frames.back().device_timestamp_ns - frames.front().device_timestamp_ns) * 1e-9;
  EXPECT_NEAR(span_s, 0.19, 0.020);
}

TEST(SimBackendTest, SoftwareTriggerSourceStampsPulseIdsOnEveryCamera) {
  CameraManager manager = ManagerWith({SmallSpec("cam0"), SmallSpec("cam1")});
  CameraConfiguration config;
  config.trigger_mode = TriggerMode::kSoftware;
  config.pixel_format = PixelFormat::kMono16;
  std::vector<std::shared_ptr<Camera>> cameras = {OpenConfigured(manager, "sim:cam0", config),
                                                  OpenConfigured(manager, "sim:cam1", config)};
  for (auto& camera : cameras) ASSERT_TRUE(camera->Start().ok());
  std::unique_ptr<TriggerSource> trigger = CreateSoftwareTriggerSource(cameras);
  EXPECT_EQ(cameras[0]->WaitFrame(milliseconds(50)).status().code(), StatusCode::kTimeout)
      << "no frame without a trigger";
  for (pulse_id_t expected = 0; expected < 5; ++expected) {
    Expected<TriggerPulse> pulse = trigger->Fire();
    ASSERT_TRUE(pulse) << pulse.status().ToString();
    EXPECT_EQ(pulse->pulse_id, expected);
    for (auto& camera : cameras) {
      Expected<Frame> frame = camera->WaitFrame(milliseconds(500));
      ASSERT_TRUE(frame) << frame.status().ToString();
      EXPECT_EQ(frame->metadata().pulse_id, expected);
      EXPECT_EQ(frame->metadata().pixel_format, PixelFormat::kMono16);
      EXPECT_EQ(frame->image().format().sample, SampleType::kU16);
    }
    Expected<TriggerPulse> report = trigger->WaitPulse(milliseconds(10));
    ASSERT_TRUE(report);
    EXPECT_EQ(report->pulse_id, expected);
  }
  EXPECT_EQ(cameras[1]->Statistics().triggers_sent, 5u);
  EXPECT_EQ(cameras[1]->Statistics().frames_delivered, 5u);
}

TEST(SimBackendTest, SimTriggerDrivesHardwareTriggeredCamerasOnItsWireOnly) {
  CameraManager manager =
      ManagerWith({SmallSpec("a"), SmallSpec("b"), SmallSpec("c", /*wire=*/"other")});
  CameraConfiguration config;
  config.trigger_mode = TriggerMode::kHardware;
  config.buffer_count = 16;  // all 10 frames stay queued while the test collects the pulses
  std::vector<std::shared_ptr<Camera>> cameras = {OpenConfigured(manager, "sim:a", config),
                                                  OpenConfigured(manager, "sim:b", config),
                                                  OpenConfigured(manager, "sim:c", config)};
  EXPECT_EQ(cameras[0]->configuration().trigger_line, "rig");
  for (auto& camera : cameras) ASSERT_TRUE(camera->Start().ok());
  Expected<std::unique_ptr<TriggerSource>> trigger = manager.OpenTriggerSource("sim-trigger:rig");
  ASSERT_TRUE(trigger);
  TriggerConfiguration trigger_config;
  trigger_config.rate_hz = 200.0;
  trigger_config.pulse_count = 10;
  ASSERT_TRUE((*trigger)->Configure(trigger_config).ok());
  ASSERT_TRUE((*trigger)->Start().ok());
  std::vector<TriggerPulse> pulses;
  for (int i = 0; i < 10; ++i) {
    Expected<TriggerPulse> pulse = (*trigger)->WaitPulse(milliseconds(500));
    ASSERT_TRUE(pulse) << pulse.status().ToString();
    pulses.push_back(*pulse);
  }
  for (int cam = 0; cam < 2; ++cam) {
    for (int i = 0; i < 10; ++i) {
      Expected<Frame> frame = cameras[cam]->WaitFrame(milliseconds(500));
      ASSERT_TRUE(frame) << frame.status().ToString();
      EXPECT_EQ(frame->metadata().pulse_id, pulses[i].pulse_id);
      EXPECT_EQ(frame->metadata().device_timestamp_ns, pulses[i].device_time_ns)
          << "the frame carries the pulse time";
    }
  }
  EXPECT_EQ(cameras[2]->WaitFrame(milliseconds(20)).status().code(), StatusCode::kTimeout)
      << "a camera on another wire sees no pulse";
  EXPECT_EQ((*trigger)->pulses_fired(), 10u);
  // 9 periods of 5 ms on an absolute schedule (±15 ms of wake-up latency allowed).
  EXPECT_NEAR((pulses[9].device_time_ns - pulses[0].device_time_ns) * 1e-9, 0.045, 0.015);
  EXPECT_TRUE((*trigger)->Stop().ok());
  TriggerConfiguration bad;
  bad.rate_hz = 0.0;
  Status refused = (*trigger)->Configure(bad);
  EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(refused.message(), "TriggerConfiguration::rate_hz = 0: must be > 0");
}

TEST(SimBackendTest, HeldFramesStarveThePoolAndAreCountedAsUnderruns) {
  CameraManager manager = ManagerWith({SmallSpec("cam0")});
  CameraConfiguration config;
  config.trigger_mode = TriggerMode::kSoftware;
  config.buffer_count = 3;
  std::shared_ptr<Camera> camera = OpenConfigured(manager, "sim:cam0", config);
  ASSERT_TRUE(camera->Start().ok());
  std::vector<Frame> held;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(camera->Trigger(i).ok());
    Expected<Frame> frame = camera->WaitFrame(milliseconds(100));
    if (frame) held.push_back(std::move(*frame));
  }
  EXPECT_EQ(held.size(), 3u);
  CameraStatistics stats = camera->Statistics();
  EXPECT_EQ(stats.buffer_underruns, 2u);
  EXPECT_EQ(stats.frames_dropped, 2u);
  held.clear();  // back to the pool
  ASSERT_TRUE(camera->Trigger(9).ok());
  Expected<Frame> frame = camera->WaitFrame(milliseconds(100));
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->metadata().pulse_id, 9u);
  // A frame held past Stop() and Release() stays readable.
  ASSERT_TRUE(camera->Stop().ok());
  ASSERT_TRUE(camera->Release().ok());
  camera.reset();
  EXPECT_EQ(frame->image().width(), 64);
}

TEST(SimBackendTest, FrameCallbackReceivesFramesInsteadOfTheQueue) {
  CameraManager manager = ManagerWith({SmallSpec("cam0")});
  CameraConfiguration config;
  config.trigger_mode = TriggerMode::kSoftware;
  std::shared_ptr<Camera> camera = OpenConfigured(manager, "sim:cam0", config);
  std::mutex mutex;
  std::set<pulse_id_t> seen;
  ASSERT_TRUE(camera
                  ->SetFrameCallback([&](Frame frame) {
                    std::lock_guard lock(mutex);
                    seen.insert(frame.metadata().pulse_id);
                  })
                  .ok());
  ASSERT_TRUE(camera->Start().ok());
  for (pulse_id_t i = 0; i < 4; ++i) ASSERT_TRUE(camera->Trigger(i).ok());
  for (int wait = 0; wait < 100; ++wait) {
    {
      std::lock_guard lock(mutex);
      if (seen.size() == 4) break;
    }
    std::this_thread::sleep_for(milliseconds(5));
  }
  ASSERT_TRUE(camera->Stop().ok());
  EXPECT_EQ(seen, (std::set<pulse_id_t>{0, 1, 2, 3}));
}

}  // namespace
}  // namespace footscan
