// The V4L2 backend against FakeV4l2: enumeration, validation, streaming in every format
// (pixels compared with the fake's pattern), drops from sequence gaps and from a starved
// pool, error-flagged frames, and unplugging.
#include "drivers/v4l2/v4l2_backend.h"

#include "drivers/camera.h"
#include "drivers/v4l2/fake_v4l2.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <thread>

namespace footscan {
namespace {

using namespace std::chrono_literals;

// The fake's pixel pattern (fake_v4l2.cc) for the frame with V4L2 sequence `seq`.
uint8_t Pattern(int x, int y, uint64_t seq) {
  return static_cast<uint8_t>((x + 2 * y + 3 * seq) & 0xFF);
}

class RecordingSink final : public FrameSink {
 public:
  void OnFrame(Frame frame) override {
    std::lock_guard lock(mutex_);
    metadata.push_back(frame.metadata());
    if (keep_frames) frames.push_back(std::move(frame));  // else the buffer goes back now
    changed_.notify_all();
  }
  void OnFrameDropped(bool buffer_underrun) override {
    std::lock_guard lock(mutex_);
    (buffer_underrun ? underruns : drops)++;
  }
  void OnPacketStatistics(uint64_t, uint64_t) override {}
  void OnDisconnected(Status reason) override {
    std::lock_guard lock(mutex_);
    disconnects++;
    disconnect_reason = reason;
    changed_.notify_all();
  }
  bool WaitFrames(size_t n, std::chrono::milliseconds timeout = 3000ms) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return metadata.size() >= n; });
  }
  bool WaitDisconnect() {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, 3s, [&] { return disconnects > 0; });
  }

  std::mutex mutex_;
  std::condition_variable changed_;
  bool keep_frames = true;
  std::vector<Frame> frames;
  std::vector<FrameMetadata> metadata;
  int drops = 0;
  int underruns = 0;
  int disconnects = 0;
  Status disconnect_reason;
};

class V4l2BackendTest : public ::testing::Test {
 protected:
  void SetUp() override {
    FakeV4l2CameraSpec cam0;
    cam0.frame_rates_hz = {30.0, 60.0, 120.0};
    fake_->AddCamera(cam0);
    FakeV4l2CameraSpec meta;
    meta.path = "/dev/video1";
    meta.capture = false;
    fake_->AddCamera(meta);
    FakeV4l2CameraSpec grey_only;
    grey_only.path = "/dev/video2";
    grey_only.card = "Mono Camera";
    grey_only.formats = {{V4L2_PIX_FMT_GREY, {{1280, 1024}}}};
    fake_->AddCamera(grey_only);
    V4l2BackendOptions options;
    options.syscalls = fake_;
    backend_ = CreateV4l2Backend(options);
  }

  std::unique_ptr<CameraDevice> OpenConfigured(PixelFormat format, int width, int height,
                                               double rate_hz) {
    Expected<std::unique_ptr<CameraDevice>> device = backend_->Open("/dev/video0");
    EXPECT_TRUE(device) << device.status().ToString();
    CameraConfiguration config;
    config.pixel_format = format;
    config.roi.width = width;
    config.roi.height = height;
    config.frame_rate_hz = rate_hz;
    ValidationResult result = (*device)->Validate(config);
    EXPECT_EQ(result.status, ConfigurationStatus::kValid) << result.ToString();
    Status configured = (*device)->Configure(config);
    EXPECT_TRUE(configured.ok()) << configured.ToString();
    return std::move(*device);
  }

  std::shared_ptr<FakeV4l2> fake_ = std::make_shared<FakeV4l2>();
  std::unique_ptr<CameraBackend> backend_;
};

TEST_F(V4l2BackendTest, EnumeratesCaptureNodesOnly) {
  EXPECT_EQ(backend_->scheme(), "v4l2");
  Expected<std::vector<CameraInfo>> cameras = backend_->Enumerate();
  ASSERT_TRUE(cameras) << cameras.status().ToString();
  ASSERT_EQ(cameras->size(), 2u);  // the metadata node is skipped
  const CameraInfo& cam0 = (*cameras)[0];
  EXPECT_EQ(cam0.uri, "v4l2:/dev/video0");
  EXPECT_EQ(cam0.transport, "UVC");
  EXPECT_EQ(cam0.model, "Fake UVC Camera");
  EXPECT_EQ(cam0.address, "usb-0000:00:14.0-3");
  EXPECT_EQ(cam0.sensor_width, 640);
  EXPECT_EQ(cam0.sensor_height, 480);
  EXPECT_EQ(cam0.pixel_formats,
            (std::vector<PixelFormat>{PixelFormat::kMono8, PixelFormat::kBgr8, PixelFormat::kYuyv,
                                      PixelFormat::kMjpeg}));
  EXPECT_EQ((*cameras)[1].pixel_formats, std::vector<PixelFormat>{PixelFormat::kMono8});
  EXPECT_EQ(backend_->Open("/dev/video9").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(backend_->Open("/dev/video1").status().code(), StatusCode::kUnimplemented);
  EXPECT_EQ(fake_->open_fds(), 0);
}

TEST_F(V4l2BackendTest, ValidateAdjustsToTheDevice) {
  Expected<std::unique_ptr<CameraDevice>> device = backend_->Open("/dev/video0");
  ASSERT_TRUE(device);
  CameraConfiguration config;
  config.roi = {8, 4, 600, 470};
  config.frame_rate_hz = 50.0;
  ValidationResult result = (*device)->Validate(config);
  EXPECT_EQ(result.status, ConfigurationStatus::kAdjusted);
  EXPECT_EQ(result.adjustments.size(), 3u) << result.ToString();
  EXPECT_EQ(config.roi, (Roi{0, 0, 640, 480}));
  EXPECT_DOUBLE_EQ(config.frame_rate_hz, 60.0);
  EXPECT_EQ((*device)->Validate(config).status, ConfigurationStatus::kValid);

  CameraConfiguration exposure;  // V4L2 exposure counts 100 us, range 3..2047
  exposure.exposure_s = 0.00503;
  ValidationResult rounded = (*device)->Validate(exposure);
  EXPECT_EQ(rounded.status, ConfigurationStatus::kAdjusted);
  EXPECT_NEAR(exposure.exposure_s, 0.0050, 1e-12);
  exposure.exposure_s = 1.0;
  (void)(*device)->Validate(exposure);
  EXPECT_NEAR(exposure.exposure_s, 0.2047, 1e-12);
  ASSERT_TRUE((*device)->Configure(exposure).ok());
  EXPECT_EQ(fake_->exposure("/dev/video0"), std::make_pair(int(V4L2_EXPOSURE_MANUAL), 2047));

  CameraConfiguration full;  // roi 0x0: the largest frame size
  (void)(*device)->Validate(full);
  EXPECT_EQ(full.roi.width, 640);

  CameraConfiguration mono16;
  mono16.pixel_format = PixelFormat::kMono16;
  ValidationResult bad = (*device)->Validate(mono16);
  EXPECT_EQ(bad.status, ConfigurationStatus::kInvalid);
  ASSERT_EQ(bad.problems.size(), 1u);
  EXPECT_NE(bad.problems[0].find("offers Mono8, BGR8"), std::string::npos) << bad.problems[0];
  CameraConfiguration triggered;
  triggered.trigger_mode = TriggerMode::kHardware;
  EXPECT_EQ((*device)->Validate(triggered).status, ConfigurationStatus::kInvalid);
}

TEST_F(V4l2BackendTest, StreamsGreyWithSequenceAndMonotonicTimestamps) {
  std::unique_ptr<CameraDevice> device = OpenConfigured(PixelFormat::kMono8, 320, 240, 120.0);
  ASSERT_NE(device, nullptr);
  EXPECT_EQ(device->PayloadBytes(), 320u * 240u);
  auto pool = BufferPool::Create(8, device->PayloadBytes());
  RecordingSink sink;
  ASSERT_TRUE(device->Start(pool, sink).ok());
  ASSERT_TRUE(sink.WaitFrames(6));
  ASSERT_TRUE(device->Stop().ok());
  std::lock_guard lock(sink.mutex_);
  const int64_t period_ns = 1'000'000'000 / 120;
  for (size_t i = 0; i < sink.frames.size(); ++i) {
    const FrameMetadata& m = sink.frames[i].metadata();
    EXPECT_EQ(m.sequence, i);
    EXPECT_EQ(m.status, FrameStatus::kComplete);
    EXPECT_EQ(m.timestamp_clock, TimestampClock::kHostMonotonic);
    EXPECT_EQ(m.width, 320);
    EXPECT_EQ(m.bytes_used, 320u * 240u);
    EXPECT_LE(m.device_timestamp_ns, m.host_timestamp_ns);  // stamped before delivery
    if (i > 0) {
      const FrameMetadata& prev = sink.frames[i - 1].metadata();
      const int64_t gaps = int64_t(m.device_frame_id - prev.device_frame_id);
      // Timestamps have microsecond resolution (struct timeval): 1 us per frame of slack.
      EXPECT_NEAR(m.device_timestamp_ns - prev.device_timestamp_ns, gaps * period_ns, 1000 * gaps);
    }
    const uint8_t* pixels = sink.frames[i].data();
    EXPECT_EQ(pixels[0], Pattern(0, 0, m.device_frame_id));
    EXPECT_EQ(pixels[240 * 320 - 1], Pattern(319, 239, m.device_frame_id));
  }
  EXPECT_EQ(fake_->mapped_buffers("/dev/video0"), 0);
}

// Runs `path` as `format` at 320x240 until two frames came; returns the last one.
Frame CaptureOne(CameraBackend& backend, const std::string& path, PixelFormat format) {
  Expected<std::unique_ptr<CameraDevice>> device = backend.Open(path);
  EXPECT_TRUE(device) << device.status().ToString();
  if (!device) return Frame();
  CameraConfiguration config;
  config.pixel_format = format;
  config.roi = {0, 0, 320, 240};
  config.frame_rate_hz = 120.0;
  EXPECT_NE((*device)->Validate(config).status, ConfigurationStatus::kInvalid);
  EXPECT_TRUE((*device)->Configure(config).ok());
  auto pool = BufferPool::Create(4, (*device)->PayloadBytes());
  RecordingSink sink;
  EXPECT_TRUE((*device)->Start(pool, sink).ok());
  EXPECT_TRUE(sink.WaitFrames(2));
  EXPECT_TRUE((*device)->Stop().ok());
  std::lock_guard lock(sink.mutex_);
  return sink.frames.empty() ? Frame() : std::move(sink.frames.back());
}

// Largest and mean absolute difference from the pattern (after `expected` maps it).
std::pair<int, double> Compare(const Frame& frame, int channels,
                               const std::function<int(int)>& expected) {
  int worst = 0;
  double sum = 0;
  const uint64_t seq = frame.metadata().device_frame_id;
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) {
      for (int ch = 0; ch < channels; ++ch) {
        const int error =
            std::abs(frame.data()[(y * 320 + x) * channels + ch] - expected(Pattern(x, y, seq)));
        worst = std::max(worst, error);
        sum += error;
      }
    }
  }
  return {worst, sum / (320.0 * 240.0 * channels)};
}

TEST_F(V4l2BackendTest, ConvertsYuyvAndDecodesMjpeg) {
  FakeV4l2CameraSpec yuyv;
  yuyv.path = "/dev/video3";
  yuyv.formats = {{V4L2_PIX_FMT_YUYV, {{320, 240}}}};
  fake_->AddCamera(yuyv);
  FakeV4l2CameraSpec mjpeg;
  mjpeg.path = "/dev/video4";
  mjpeg.formats = {{V4L2_PIX_FMT_MJPEG, {{320, 240}}}};
  fake_->AddCamera(mjpeg);
  const auto same = [](int v) { return v; };
  // BT.601 limited range with U = V = 128: R = G = B = 1.164 (Y - 16), clamped.
  const auto expand = [](int v) { return std::clamp(int(std::lround(1.164 * (v - 16))), 0, 255); };

  Frame grey = CaptureOne(*backend_, "/dev/video3", PixelFormat::kMono8);  // YUYV luma
  ASSERT_TRUE(grey.valid());
  EXPECT_EQ(Compare(grey, 1, same).first, 0);
  Frame bgr = CaptureOne(*backend_, "/dev/video3", PixelFormat::kBgr8);
  ASSERT_TRUE(bgr.valid());
  EXPECT_EQ(bgr.metadata().bytes_used, 320u * 240u * 3u);
  EXPECT_LE(Compare(bgr, 3, expand).first, 1);
  Frame raw = CaptureOne(*backend_, "/dev/video3", PixelFormat::kYuyv);
  ASSERT_TRUE(raw.valid());
  EXPECT_EQ(raw.data()[1], 128);  // U of the first pixel pair

  // JPEG at quality 95 of a ramp: mean error under 2 grey levels.
  Frame decoded = CaptureOne(*backend_, "/dev/video4", PixelFormat::kMono8);
  ASSERT_TRUE(decoded.valid());
  EXPECT_LT(Compare(decoded, 1, same).second, 2.0);
  Frame colour = CaptureOne(*backend_, "/dev/video4", PixelFormat::kBgr8);
  ASSERT_TRUE(colour.valid());
  EXPECT_LT(Compare(colour, 3, same).second, 2.0);
  Frame jpeg = CaptureOne(*backend_, "/dev/video4", PixelFormat::kMjpeg);
  ASSERT_TRUE(jpeg.valid());
  ASSERT_GT(jpeg.metadata().bytes_used, 2u);
  EXPECT_EQ(jpeg.data()[0], 0xFF);
  EXPECT_EQ(jpeg.data()[1], 0xD8);  // JPEG start of image
  EXPECT_EQ(fake_->open_fds(), 0);
}

TEST_F(V4l2BackendTest, WorksThroughTheGenericCamera) {
  Expected<std::unique_ptr<CameraDevice>> device = backend_->Open("/dev/video2");
  ASSERT_TRUE(device);
  Camera camera(std::move(*device));
  CameraConfiguration config;
  config.camera_id = 7;
  config.buffer_count = 4;
  ASSERT_NE(camera.Validate(config).status, ConfigurationStatus::kInvalid);
  ASSERT_TRUE(camera.Configure(config).ok());
  ASSERT_TRUE(camera.Start().ok());
  for (int i = 0; i < 3; ++i) {
    Expected<Frame> frame = camera.WaitFrame(std::chrono::seconds(2));
    ASSERT_TRUE(frame) << frame.status().ToString();
    EXPECT_EQ(frame->metadata().camera_id, 7u);
    EXPECT_EQ(frame->metadata().width, 1280);
    ASSERT_FALSE(frame->image().empty());
  }
  ASSERT_TRUE(camera.Stop().ok());
  ASSERT_TRUE(camera.Release().ok());
  EXPECT_EQ(fake_->open_fds(), 0);
}

TEST_F(V4l2BackendTest, CountsSequenceGapsAsDrops) {
  std::unique_ptr<CameraDevice> device = OpenConfigured(PixelFormat::kMono8, 320, 240, 120.0);
  ASSERT_NE(device, nullptr);
  auto pool = BufferPool::Create(4, device->PayloadBytes());
  RecordingSink sink;
  sink.keep_frames = false;
  ASSERT_TRUE(device->Start(pool, sink).ok());
  ASSERT_TRUE(sink.WaitFrames(1));
  fake_->DropFrames("/dev/video0", 5);
  fake_->MarkNextFrameError("/dev/video0");
  const size_t before = sink.metadata.size();
  ASSERT_TRUE(sink.WaitFrames(before + 8));
  ASSERT_TRUE(device->Stop().ok());
  std::lock_guard lock(sink.mutex_);
  // Every gap in the delivered sequence numbers is reported as drops, exactly; the 5 lost
  // frames are among them (a loaded machine may add gaps when the thread falls behind).
  uint64_t gaps = 0;
  bool saw_error = false;
  for (size_t i = 0; i < sink.metadata.size(); ++i) {
    saw_error |= sink.metadata[i].status == FrameStatus::kError;
    if (i > 0) gaps += sink.metadata[i].device_frame_id - sink.metadata[i - 1].device_frame_id - 1;
  }
  EXPECT_EQ(static_cast<uint64_t>(sink.drops), gaps);
  EXPECT_GE(sink.drops, 5);
  EXPECT_TRUE(saw_error);
  EXPECT_EQ(sink.underruns, 0);
}

TEST_F(V4l2BackendTest, CountsAnEmptyPoolAsUnderruns) {
  std::unique_ptr<CameraDevice> device = OpenConfigured(PixelFormat::kMono8, 320, 240, 120.0);
  ASSERT_NE(device, nullptr);
  auto pool = BufferPool::Create(2, device->PayloadBytes());
  RecordingSink sink;  // keeps every frame: the pool of 2 runs dry
  ASSERT_TRUE(device->Start(pool, sink).ok());
  ASSERT_TRUE(sink.WaitFrames(2));
  std::this_thread::sleep_for(100ms);
  ASSERT_TRUE(device->Stop().ok());
  std::lock_guard lock(sink.mutex_);
  EXPECT_EQ(sink.frames.size(), 2u);
  EXPECT_GT(sink.underruns, 0);
  EXPECT_EQ(pool->FreeCount(), 0u);
}

TEST_F(V4l2BackendTest, UnplugDisconnects) {
  std::unique_ptr<CameraDevice> device = OpenConfigured(PixelFormat::kMono8, 640, 480, 60.0);
  ASSERT_NE(device, nullptr);
  auto pool = BufferPool::Create(4, device->PayloadBytes());
  RecordingSink sink;
  ASSERT_TRUE(device->Start(pool, sink).ok());
  ASSERT_TRUE(sink.WaitFrames(1));
  fake_->Unplug("/dev/video0");
  ASSERT_TRUE(sink.WaitDisconnect());
  EXPECT_EQ(sink.disconnect_reason.code(), StatusCode::kUnavailable);
  EXPECT_NE(sink.disconnect_reason.message().find("unplugged"), std::string::npos)
      << sink.disconnect_reason.ToString();
  (void)device->Stop();
  device->Close();
  EXPECT_EQ(fake_->open_fds(), 0);
  EXPECT_EQ(sink.disconnects, 1);
}

}  // namespace
}  // namespace footscan
