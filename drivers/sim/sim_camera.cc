// The sim backend and its camera device. A sim camera runs one acquisition thread that waits
// for work (a free-run tick, a software trigger, or a pulse on its sim trigger wire), takes a
// free pooled buffer, has the frame source render into it, and delivers it.
#include <fmt/format.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <set>
#include <thread>
#include <utility>

#include "drivers/internal/periodic_trigger.h"
#include "drivers/internal/validation.h"
#include "drivers/sim/sim_backend.h"
#include "drivers/sim/sim_trigger.h"
#include "drivers/sim/sim_trigger_bus.h"

namespace footscan {
namespace {

constexpr size_t kMaxPendingTriggers = 64;

CameraInfo SimCameraInfo(const SimCameraSpec& spec) {
  CameraInfo info;
  info.uri = "sim:" + spec.name;
  info.backend = "sim";
  info.transport = "sim";
  info.vendor = spec.vendor;
  info.model = spec.model;
  info.serial = spec.serial.empty() ? "SIM-" + spec.name : spec.serial;
  info.sensor_width = spec.sensor_width;
  info.sensor_height = spec.sensor_height;
  info.pixel_formats = spec.pixel_formats;
  info.trigger_modes = {TriggerMode::kFreeRun, TriggerMode::kSoftware, TriggerMode::kHardware};
  info.trigger_lines = {spec.trigger_wire};
  return info;
}

class SimCameraDevice final : public CameraDevice {
 public:
  explicit SimCameraDevice(SimCameraSpec spec)
      : spec_(std::move(spec)), info_(SimCameraInfo(spec_)) {
    if (!spec_.source) spec_.source = CreateTestPatternSource();
  }
  ~SimCameraDevice() override { (void)Stop(); }

  const CameraInfo& info() const override { return info_; }

  ValidationResult Validate(CameraConfiguration& config) const override {
    ValidationResult result;
    CheckPixelFormat(config.pixel_format, spec_.pixel_formats, result);
    for (PixelFormat f : spec_.pixel_formats) {
      if (f != PixelFormat::kMono8 && f != PixelFormat::kMono16) {
        result.problems.push_back("sim cameras render Mono8 and Mono16 only");
        break;
      }
    }
    AdjustRoi(config.roi, spec_.sensor_width, spec_.sensor_height, spec_.roi_step,
              spec_.roi_step, spec_.roi_step, result);
    if (!(config.exposure_s > 0.0)) {
      result.problems.push_back(fmt::format("exposure_s = {}: must be > 0", config.exposure_s));
    } else {
      AdjustDouble("exposure_s", config.exposure_s, spec_.exposure_min_s, spec_.exposure_max_s,
                   spec_.exposure_step_s, result);
    }
    AdjustDouble("gain_db", config.gain_db, 0.0, spec_.gain_max_db, 0.0, result);
    if (!(config.frame_rate_hz > 0.0)) {
      result.problems.push_back(
          fmt::format("frame_rate_hz = {}: must be > 0", config.frame_rate_hz));
    } else if (config.exposure_s > 0.0) {
      // A sensor cannot start frames faster than it exposes them.
      double max_rate = std::min(spec_.max_frame_rate_hz, 1.0 / config.exposure_s);
      AdjustDouble("frame_rate_hz", config.frame_rate_hz, 1e-3, max_rate, 0.0, result);
    }
    if (config.trigger_mode == TriggerMode::kHardware && config.trigger_line.empty()) {
      config.trigger_line = spec_.trigger_wire;  // the default line is not an adjustment
    }
    return result;
  }

  Status Configure(const CameraConfiguration& config) override {
    config_ = config;
    return Status::Ok();
  }

  size_t PayloadBytes() const override {
    return static_cast<size_t>(config_.roi.width) * config_.roi.height *
           PixelFormatBytesPerPixel(config_.pixel_format);
  }

  Status Start(std::shared_ptr<BufferPool> pool, FrameSink& sink) override {
    pool_ = std::move(pool);
    sink_ = &sink;
    {
      std::lock_guard lock(mutex_);
      stop_ = false;
      pending_.clear();
    }
    if (config_.trigger_mode == TriggerMode::kHardware) {
      subscription_ = SimTriggerBus::Instance().Subscribe(
          config_.trigger_line, [this](const TriggerPulse& pulse) {
            Enqueue(Request{pulse.pulse_id, pulse.device_time_ns});
          });
    }
    thread_ = std::thread([this] { Run(); });
    return Status::Ok();
  }

  Status Stop() override {
    if (subscription_ != 0) {
      SimTriggerBus::Instance().Unsubscribe(subscription_);
      subscription_ = 0;
    }
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
    return Status::Ok();
  }

  Status Trigger(pulse_id_t pulse_id) override {
    Enqueue(Request{pulse_id, SimClockNowNs()});
    return Status::Ok();
  }

  void Close() override { (void)Stop(); }

 private:
  struct Request {
    pulse_id_t pulse_id;
    int64_t time_ns;
  };

  void Enqueue(Request request) {
    bool dropped = false;
    {
      std::lock_guard lock(mutex_);
      if (pending_.size() >= kMaxPendingTriggers) {
        dropped = true;
      } else {
        pending_.push_back(request);
      }
    }
    if (dropped) {
      sink_->OnFrameDropped(false);
    } else {
      wake_.notify_one();
    }
  }

  void Run() {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    const std::chrono::duration<double> period(1.0 / config_.frame_rate_hz);
    uint64_t tick = 0;
    while (true) {
      Request request{kInvalidId<pulse_id_t>, 0};
      {
        std::unique_lock lock(mutex_);
        if (config_.trigger_mode == TriggerMode::kFreeRun) {
          auto due = start + std::chrono::duration_cast<Clock::duration>(
                                 period * static_cast<double>(tick++));
          if (wake_.wait_until(lock, due, [&] { return stop_; })) return;
          request.time_ns = SimClockNowNs();
        } else {
          wake_.wait(lock, [&] { return stop_ || !pending_.empty(); });
          if (stop_) return;
          request = pending_.front();
          pending_.pop_front();
        }
      }
      Produce(request);
    }
  }

  void Produce(const Request& request) {
    std::optional<size_t> index = pool_->Acquire();
    if (!index) {
      sink_->OnFrameDropped(true);
      return;
    }
    FrameMetadata metadata;
    metadata.device_frame_id = device_frame_id_++;
    metadata.device_timestamp_ns = request.time_ns;
    metadata.timestamp_clock = TimestampClock::kSimulated;
    metadata.pulse_id = request.pulse_id;
    metadata.exposure_s = config_.exposure_s;
    metadata.gain_db = config_.gain_db;
    metadata.pixel_format = config_.pixel_format;
    metadata.width = config_.roi.width;
    metadata.height = config_.roi.height;
    metadata.stride_bytes =
        static_cast<size_t>(config_.roi.width) * PixelFormatBytesPerPixel(config_.pixel_format);
    metadata.bytes_used = metadata.stride_bytes * config_.roi.height;

    SimFrameRequest render;
    render.camera_name = spec_.name;
    render.sequence = metadata.device_frame_id;
    render.pulse_id = request.pulse_id;
    render.time_ns = request.time_ns;
    render.exposure_s = config_.exposure_s;
    render.gain_db = config_.gain_db;
    render.pixel_format = config_.pixel_format;
    render.roi = config_.roi;
    ImageView view(*ImageFormatOf(config_.pixel_format, metadata.width, metadata.height),
                   pool_->data(*index), metadata.stride_bytes);
    if (Status s = spec_.source->Render(render, view); !s.ok()) metadata.status = FrameStatus::kError;
    metadata.host_timestamp_ns = HostMonotonicNs();
    sink_->OnFrame(Frame(pool_, *index, std::move(metadata)));
  }

  SimCameraSpec spec_;
  CameraInfo info_;
  CameraConfiguration config_;
  std::shared_ptr<BufferPool> pool_;
  FrameSink* sink_ = nullptr;
  uint64_t subscription_ = 0;
  uint64_t device_frame_id_ = 0;

  std::thread thread_;
  std::mutex mutex_;  // guards stop_, pending_
  std::condition_variable wake_;
  bool stop_ = false;
  std::deque<Request> pending_;
};

class SimBackend final : public CameraBackend {
 public:
  explicit SimBackend(std::vector<SimCameraSpec> cameras) : cameras_(std::move(cameras)) {}
  std::string_view scheme() const override { return "sim"; }

  Expected<std::vector<CameraInfo>> Enumerate() override {
    std::vector<CameraInfo> infos;
    for (const SimCameraSpec& spec : cameras_) infos.push_back(SimCameraInfo(spec));
    return infos;
  }

  Expected<std::unique_ptr<CameraDevice>> Open(std::string_view id) override {
    const SimCameraSpec* found = nullptr;
    std::set<std::string> names;
    for (const SimCameraSpec& spec : cameras_) {
      if (!names.insert(spec.name).second && spec.name == id) {
        return Status(StatusCode::kInvalidArgument,
                      fmt::format("sim camera name '{}' is used twice; names must be unique", id));
      }
      if (spec.name == id) found = &spec;
    }
    if (found == nullptr) {
      return Status(StatusCode::kNotFound,
                    fmt::format("no sim camera '{}' (sim cameras: {})", id, fmt::join(names, ", ")));
    }
    return std::unique_ptr<CameraDevice>(std::make_unique<SimCameraDevice>(*found));
  }

 private:
  std::vector<SimCameraSpec> cameras_;
};

}  // namespace

std::unique_ptr<CameraBackend> CreateSimBackend(std::vector<SimCameraSpec> cameras) {
  return std::make_unique<SimBackend>(std::move(cameras));
}

}  // namespace footscan
