#include "sim/sim_record.h"

#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <thread>

#include "calib/board.h"
#include "calib/rig_io.h"
#include "core/error.h"
#include "core/image.h"
#include "core/logging.h"
#include "core/progress.h"
#include "drivers/camera_manager.h"
#include "drivers/sim/sim_backend.h"
#include "drivers/sim/sim_trigger_bus.h"
#include "sim/ground_truth.h"
#include "sim/sim_record_scene.h"

namespace footscan {

namespace {

constexpr const char* kTriggerScheme = "sim-render";

// Rendered framesets waiting for their cameras: frameset k is kept until every camera copied
// its image, and at most two are held.
class FramesetExchange {
 public:
  explicit FramesetExchange(size_t num_cameras) : num_cameras_(num_cameras) {}

  void Put(pulse_id_t pulse, std::shared_ptr<const FramesetRender> render) {
    std::unique_lock lock(mutex_);
    if (!changed_.wait_for(lock, std::chrono::seconds(30),
                           [&] { return entries_.size() < 2 || closed_; })) {
      // A camera lost a frame (counted by the recorder): its copy never comes.
      FOOTSCAN_LOG_WARN("sim", "frameset {} was not taken by every camera; dropped",
                        entries_.begin()->first);
      entries_.erase(entries_.begin());
    }
    entries_[pulse] = Entry{std::move(render), num_cameras_};
  }

  // Copies camera `name`'s image of frameset `pulse` into `out` (the ROI of the sensor).
  Status Copy(pulse_id_t pulse, const std::string& name, const Roi& roi, const ImageView& out) {
    std::unique_lock lock(mutex_);
    auto it = entries_.find(pulse);
    if (it == entries_.end()) {
      return Status(StatusCode::kNotFound, fmt::format("no rendered frameset for pulse {}", pulse));
    }
    const CameraRender* camera = nullptr;
    for (const CameraRender& c : it->second.render->cameras) {
      if (c.camera_name == name) camera = &c;
    }
    if (camera == nullptr) {
      return Status(StatusCode::kNotFound, fmt::format("camera {} was not rendered", name));
    }
    const Image& image = camera->image;
    if (roi.x + roi.width > image.width() || roi.y + roi.height > image.height() ||
        out.format().BytesPerPixel() != 1 || out.width() != roi.width) {
      return Status(StatusCode::kInvalidArgument, "sim-render serves Mono8 inside the sensor");
    }
    for (int y = 0; y < roi.height; ++y) {
      std::memcpy(out.Row(y), image.Row(y + roi.y) + roi.x, static_cast<size_t>(roi.width));
    }
    if (--it->second.remaining == 0) entries_.erase(it);
    lock.unlock();
    changed_.notify_all();
    return Status::Ok();
  }

  // Waits until every camera took frameset `pulse` (true) or `timeout` passed (false).
  bool WaitTaken(pulse_id_t pulse, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return !entries_.contains(pulse) || closed_; });
  }

  void Close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    changed_.notify_all();
  }

 private:
  struct Entry {
    std::shared_ptr<const FramesetRender> render;
    size_t remaining = 0;
  };
  size_t num_cameras_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<pulse_id_t, Entry> entries_;
  bool closed_ = false;
};

class ExchangeSource final : public SimFrameSource {
 public:
  explicit ExchangeSource(std::shared_ptr<FramesetExchange> exchange)
      : exchange_(std::move(exchange)) {}
  Status Render(const SimFrameRequest& request, const ImageView& out) override {
    return exchange_->Copy(request.pulse_id, request.camera_name, request.roi, out);
  }

 private:
  std::shared_ptr<FramesetExchange> exchange_;
};

// What the trigger thread hands to the recording: per frameset, its truth; the first error.
struct RenderLog {
  std::mutex mutex;
  std::vector<TruthFrameset> truth;
  double render_seconds = 0.0;
  int rendered = 0;
  std::string error;
};

// The render-paced trigger: renders frameset k, then publishes pulse k on the sim wire.
class RenderTrigger final : public TriggerSource {
 public:
  RenderTrigger(const SimSceneRenderer& renderer, std::string wire,
                std::shared_ptr<FramesetExchange> exchange, std::shared_ptr<RenderLog> log,
                std::filesystem::path mask_dir, ProgressReporter* progress,
                std::function<void()> on_failure)
      : renderer_(renderer), wire_(std::move(wire)), exchange_(std::move(exchange)),
        log_(std::move(log)), mask_dir_(std::move(mask_dir)), progress_(progress),
        on_failure_(std::move(on_failure)) {
    info_.uri = fmt::format("{}:{}", kTriggerScheme, wire_);
    info_.backend = kTriggerScheme;
    info_.vendor = "footscan";
    info_.model = "render-paced sim trigger";
    info_.outputs = {wire_};
    info_.max_rate_hz = 1e4;
  }
  ~RenderTrigger() override { (void)Stop(); }

  const TriggerSourceInfo& info() const override { return info_; }
  TriggerState state() const override {
    return thread_.joinable() ? TriggerState::kRunning : TriggerState::kIdle;
  }
  Status Configure(const TriggerConfiguration& config) override { return config.Check(); }
  Status Start() override {
    if (thread_.joinable()) return Status(StatusCode::kFailedPrecondition, "already running");
    stop_.store(false);
    thread_ = std::thread([this] { Run(); });
    return Status::Ok();
  }
  Status Stop() override {
    stop_.store(true);
    exchange_->Close();
    if (thread_.joinable()) thread_.join();
    return Status::Ok();
  }
  Expected<TriggerPulse> Fire() override {
    return Status(StatusCode::kUnimplemented, "sim-render pulses follow the rendering");
  }
  Expected<TriggerPulse> WaitPulse(std::chrono::microseconds timeout) override {
    std::unique_lock lock(pulse_mutex_);
    if (!pulse_ready_.wait_for(lock, timeout, [&] { return !pulses_.empty(); })) {
      return Status(StatusCode::kTimeout, "no pulse");
    }
    TriggerPulse pulse = pulses_.front();
    pulses_.pop_front();
    return pulse;
  }
  uint64_t pulses_fired() const override { return fired_.load(); }

 private:
  void Run() {
    const int n = renderer_.num_framesets();
    try {
      for (int k = 0; k < n && !stop_.load(); ++k) {
        RenderOne(k);
        // The recorder stops once pulses_fired() reaches its frame count and a grace period
        // passed; the last pulse counts only after its frames were taken.
        if (k + 1 < n) fired_.store(static_cast<uint64_t>(k + 1));
      }
      (void)exchange_->WaitTaken(static_cast<pulse_id_t>(n - 1), std::chrono::seconds(10));
      fired_.store(static_cast<uint64_t>(n));
    } catch (const std::exception& e) {
      {
        std::lock_guard lock(log_->mutex);
        log_->error = e.what();
      }
      FOOTSCAN_LOG_ERROR("sim", "rendering failed: {}", e.what());
      on_failure_();
    }
  }

  void RenderOne(int k) {
    const auto start = std::chrono::steady_clock::now();
    std::optional<TruthFrameset> truth;
    auto render = std::make_shared<FramesetRender>(renderer_.Render(k, &truth));
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!mask_dir_.empty()) {
      const std::filesystem::path dir = mask_dir_ / fmt::format("{:06d}", k);
      std::filesystem::create_directories(dir);
      for (const CameraRender& camera : render->cameras) {
        WriteImage(dir / (camera.camera_name + ".png"), camera.mask);
      }
    }
    {
      std::lock_guard lock(log_->mutex);
      if (truth) log_->truth.push_back(std::move(*truth));
      log_->render_seconds += seconds;
      ++log_->rendered;
    }
    exchange_->Put(static_cast<pulse_id_t>(k), std::move(render));
    TriggerPulse pulse;
    pulse.pulse_id = static_cast<pulse_id_t>(k);
    pulse.clock = TimestampClock::kSimulated;
    pulse.device_time_ns = std::llround(renderer_.TimeOf(k) * 1e9);
    pulse.host_time_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::steady_clock::now().time_since_epoch())
                             .count();
    SimTriggerBus::Instance().Publish(wire_, pulse);
    {
      std::lock_guard lock(pulse_mutex_);
      if (pulses_.size() >= 1024) pulses_.pop_front();
      pulses_.push_back(pulse);
    }
    pulse_ready_.notify_one();
    if (progress_ != nullptr) progress_->Advance();
  }

  const SimSceneRenderer& renderer_;
  std::string wire_;
  std::shared_ptr<FramesetExchange> exchange_;
  std::shared_ptr<RenderLog> log_;
  std::filesystem::path mask_dir_;
  ProgressReporter* progress_;
  std::function<void()> on_failure_;
  TriggerSourceInfo info_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> fired_{0};
  std::mutex pulse_mutex_;
  std::condition_variable pulse_ready_;
  std::deque<TriggerPulse> pulses_;
};

// Hands the one prepared trigger to the recorder when it opens "sim-render:<wire>".
class RenderTriggerBackend final : public TriggerBackend {
 public:
  RenderTriggerBackend(std::string wire, std::unique_ptr<TriggerSource> trigger)
      : wire_(std::move(wire)), trigger_(std::move(trigger)) {}
  std::string_view scheme() const override { return kTriggerScheme; }
  Expected<std::vector<TriggerSourceInfo>> Enumerate() override {
    if (!trigger_) return std::vector<TriggerSourceInfo>{};
    return std::vector<TriggerSourceInfo>{trigger_->info()};
  }
  Expected<std::unique_ptr<TriggerSource>> Open(std::string_view id) override {
    if (id != wire_ || !trigger_) {
      return Status(StatusCode::kNotFound, fmt::format("no sim-render trigger '{}'", id));
    }
    return std::move(trigger_);
  }

 private:
  std::string wire_;
  std::unique_ptr<TriggerSource> trigger_;
};

std::string UniqueWire() {
  static std::atomic<int> counter{0};
  return fmt::format("sim-record-{}-{}", ::getpid(), counter.fetch_add(1));
}

CaptureConfig MakeCaptureConfig(const SimSceneRenderer& renderer, const std::string& wire,
                                const std::filesystem::path& session,
                                const std::filesystem::path& rig_file, size_t queue_frames) {
  const Rig& rig = renderer.rig();
  CaptureConfig config;
  config.output = session;
  config.rig_file = rig_file;
  config.trigger_uri = fmt::format("{}:{}", kTriggerScheme, wire);
  config.frame_rate_hz = rig.trigger.frame_rate_hz;
  config.trigger.rate_hz = rig.trigger.frame_rate_hz;
  config.frame_count = static_cast<uint64_t>(renderer.num_framesets());
  config.trigger.pulse_count = config.frame_count;
  config.grouping.mode = FramesetGrouping::Mode::kPulseId;
  config.queue_frames = queue_frames;
  uint64_t frame_bytes = 0;
  for (const RigCamera& camera : rig.cameras) {
    CaptureCamera c;
    c.name = camera.name;
    c.uri = "sim:" + camera.name;
    c.role = std::string(CameraRoleName(camera.role));
    c.config.camera_id = camera.id;
    c.config.pixel_format = PixelFormat::kMono8;
    c.config.roi = Roi{0, 0, camera.width, camera.height};
    c.config.exposure_s = renderer.scene().exposure_s;
    c.config.frame_rate_hz = std::min(rig.trigger.frame_rate_hz, 0.5 / c.config.exposure_s);
    c.config.trigger_mode = TriggerMode::kHardware;
    c.config.trigger_line = wire;
    c.config.buffer_count = 4;
    config.cameras.push_back(c);
    frame_bytes = std::max<uint64_t>(frame_bytes, static_cast<uint64_t>(camera.width) * camera.height);
  }
  config.writer.preallocate_bytes =
      std::min<uint64_t>(256ull << 20, (frame_bytes + 8192) * config.frame_count + (1 << 20));
  return config;
}

}  // namespace

std::string SimRecordSummary::BriefReport() const {
  return fmt::format(
      "recorded {} scene \"{}\": {} framesets rendered in {:.1f} s ({:.2f} s each)\n{}\n"
      "  truth in {}/truth", kind, scene, framesets_rendered, render_seconds,
      framesets_rendered > 0 ? render_seconds / framesets_rendered : 0.0, recorder.BriefReport(),
      session.string());
}

nlohmann::json SimRecordSummary::ToJson() const {
  return {{"scene", scene}, {"kind", kind}, {"session", session.string()},
          {"truth", (session / "truth").string()}, {"framesets_rendered", framesets_rendered},
          {"render_seconds", render_seconds}, {"recorder", recorder.ToJson()}};
}

SimRecordSummary RecordSimSession(const SimScene& scene, const std::filesystem::path& session,
                                  const SimRecordOptions& options) {
  const SimSceneRenderer renderer(scene);
  const std::string wire = UniqueWire();
  const std::filesystem::path rig_file =
      std::filesystem::temp_directory_path() / (wire + "-rig.json");
  WriteRigFile(rig_file, renderer.rig());

  std::unique_ptr<ProgressReporter> progress;
  if (options.progress != ProgressReporter::Mode::kNever) {
    progress = std::make_unique<ProgressReporter>(
        "sim record", static_cast<size_t>(renderer.num_framesets()), options.progress);
  }
  auto exchange = std::make_shared<FramesetExchange>(renderer.rig().cameras.size());
  auto log = std::make_shared<RenderLog>();
  std::vector<SimCameraSpec> specs;
  for (const RigCamera& camera : renderer.rig().cameras) {
    SimCameraSpec spec;
    spec.name = camera.name;
    spec.model = "SimCam (rendered)";
    spec.sensor_width = camera.width;
    spec.sensor_height = camera.height;
    spec.pixel_formats = {PixelFormat::kMono8};
    spec.roi_step = 1;
    spec.max_frame_rate_hz = 1e4;
    spec.trigger_wire = wire;
    spec.source = std::make_shared<ExchangeSource>(exchange);
    specs.push_back(spec);
  }
  CameraManager manager;
  Recorder* recorder_ptr = nullptr;
  auto trigger = std::make_unique<RenderTrigger>(
      renderer, wire, exchange, log,
      options.write_masks ? session / "truth" / "masks" : std::filesystem::path(),
      progress.get(), [&recorder_ptr] {
        if (recorder_ptr != nullptr) recorder_ptr->RequestStop();
      });
  if (Status s = manager.AddBackend(CreateSimBackend(std::move(specs))); !s.ok()) {
    throw IoError(s.ToString());
  }
  (void)manager.AddTriggerBackend(std::make_unique<RenderTriggerBackend>(wire, std::move(trigger)));

  Recorder recorder(manager, MakeCaptureConfig(renderer, wire, session, rig_file,
                                               options.queue_frames));
  recorder_ptr = &recorder;
  if (options.stop_flag != nullptr) recorder.SetStopFlag(options.stop_flag);
  Expected<RecorderSummary> recorded = recorder.Run();
  if (progress) progress->Finish();
  std::filesystem::remove(rig_file);
  if (!recorded) throw IoError(fmt::format("sim record {}: {}", session.string(),
                                           recorded.status().ToString()));
  std::lock_guard lock(log->mutex);
  if (!log->error.empty()) throw Error(fmt::format("sim record: rendering failed: {}", log->error));

  GroundTruth truth = renderer.TruthHeader();
  truth.framesets = std::move(log->truth);
  // Stopped early: the frameset rendered while the recorder stopped is not in the session.
  if (truth.framesets.size() > recorded->framesets) truth.framesets.resize(recorded->framesets);
  if (truth.calibration) {
    auto& poses = truth.calibration->poses;
    auto& sightings = truth.calibration->sightings;
    const auto recorded_framesets = static_cast<int>(recorded->framesets);
    std::erase_if(poses, [&](const CalibBoardPose& p) { return p.frameset >= recorded_framesets; });
    std::erase_if(sightings,
                  [&](const BoardSighting& s) { return s.frameset >= recorded_framesets; });
  }
  if (options.write_masks) truth.masks = std::string(kTruthMaskPattern);
  WriteGroundTruth(session / "truth", truth);
  // The boards of a calibration session, where `footscan calibrate SESSION` looks for them
  // (an operator puts the printed boards' file there; the truth keeps its own copy).
  if (truth.calibration) SaveBoardFile(session / "boards.json", truth.calibration->boards);
  WriteSimSceneFile(session / "truth" / "scene.json", scene);

  SimRecordSummary summary;
  summary.scene = scene.name;
  summary.kind = std::string(SimSceneKindName(scene.kind));
  summary.session = session;
  summary.framesets_rendered = log->rendered;
  summary.render_seconds = log->render_seconds;
  summary.recorder = std::move(*recorded);
  return summary;
}

}  // namespace footscan
