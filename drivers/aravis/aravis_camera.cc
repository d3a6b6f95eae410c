// One Aravis camera: configuration through GenICam features (names resolved with fallbacks,
// see genicam_features.h), and acquisition into the camera's BufferPool without copies: every
// pool buffer is wrapped in an ArvBuffer over the same memory, queued to the stream, popped
// with a timeout in an acquisition thread (stream callbacks are broken for USB3 in Aravis
// 0.8.26) and queued back when the client releases its Frame.
#include <fmt/format.h>

#include <atomic>
#include <cmath>
#include <deque>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "core/logging.h"
#include "drivers/aravis/aravis_internal.h"
#include "drivers/aravis/frame_id_gap.h"
#include "drivers/aravis/genicam_features.h"
#include "drivers/internal/periodic_trigger.h"
#include "drivers/internal/validation.h"

namespace footscan {
namespace {

constexpr guint64 kPopTimeoutUs = 20000;  // acquisition loop wake-up period

FrameStatus FrameStatusOf(ArvBufferStatus status) {
  switch (status) {
    case ARV_BUFFER_STATUS_SUCCESS: return FrameStatus::kComplete;
    case ARV_BUFFER_STATUS_MISSING_PACKETS: return FrameStatus::kMissingPackets;
    case ARV_BUFFER_STATUS_TIMEOUT: return FrameStatus::kTimeout;
    case ARV_BUFFER_STATUS_ABORTED: return FrameStatus::kAborted;
    default: return FrameStatus::kError;
  }
}

// The ArvBuffers wrapping the pool, and which of them the client holds. Shared with the pool's
// recycler, so a Frame released after Stop() (or after the camera is gone) is safe.
struct BufferRing {
  std::mutex mutex;
  bool streaming = false;
  ArvStream* stream = nullptr;       // not owned
  std::vector<ArvBuffer*> buffers;   // by pool index
  std::vector<bool> lent;            // true while the client holds the frame
};

class AravisCameraDevice final : public CameraDevice {
 public:
  AravisCameraDevice(ArvCamera* camera, CameraInfo info)
      : camera_(camera), info_(std::move(info)) {
    ArvDevice* device = arv_camera_get_device(camera_);
    genicam_ = arv_device_get_genicam(device);
    exposure_ = ResolveFeature(genicam_, GenicamConcept::kExposure, true);
    gain_ = ResolveFeature(genicam_, GenicamConcept::kGain, true);
    frame_rate_ = ResolveFeature(genicam_, GenicamConcept::kFrameRate, true);
    frame_rate_enable_ = ResolveFeature(genicam_, GenicamConcept::kFrameRateEnable, true);
    control_lost_handler_ =
        g_signal_connect(device, "control-lost", G_CALLBACK(&AravisCameraDevice::OnControlLost),
                         this);
  }
  ~AravisCameraDevice() override {
    (void)Stop();
    Close();
  }

  const CameraInfo& info() const override { return info_; }

  ValidationResult Validate(CameraConfiguration& config) const override;
  Status Configure(const CameraConfiguration& config) override;
  size_t PayloadBytes() const override { return payload_bytes_; }
  Status Start(std::shared_ptr<BufferPool> pool, FrameSink& sink) override;
  Status Stop() override;
  Status Trigger(pulse_id_t pulse_id) override;
  Expected<PtpStatus> GetPtpStatus() override;
  void Close() override;

 private:
  static void OnControlLost(ArvDevice* /*device*/, gpointer self) {
    static_cast<AravisCameraDevice*>(self)->lost_ = true;
  }
  ArvDevice* device() const { return arv_camera_get_device(camera_); }
  void AdjustFeature(std::string_view field, const std::optional<ResolvedFeature>& feature,
                     double& api_value, ValidationResult& result) const;
  Status WriteFeature(const ResolvedFeature& feature, double api_value);
  Status ConfigureTrigger(const CameraConfiguration& config);
  void ConfigureChunks(const CameraConfiguration& config);
  void Run();
  void Deliver(ArvBuffer* buffer);

  ArvCamera* camera_;  // owned (one reference)
  ArvGc* genicam_ = nullptr;
  CameraInfo info_;
  CameraConfiguration config_;
  size_t payload_bytes_ = 0;
  std::optional<ResolvedFeature> exposure_, gain_, frame_rate_, frame_rate_enable_;
  gulong control_lost_handler_ = 0;
  std::atomic<bool> lost_{false};
  // Consecutive TriggerSoftware commands that got no answer; kMaxFailedTriggers make it lost.
  static constexpr int kMaxFailedTriggers = 1;
  std::atomic<int> failed_triggers_{0};

  // Acquisition.
  ArvStream* stream_ = nullptr;  // owned while running
  ArvChunkParser* chunk_parser_ = nullptr;
  double ticks_per_second_ = 1e9;
  TimestampClock clock_ = TimestampClock::kDeviceCounter;
  std::shared_ptr<BufferPool> pool_;
  std::shared_ptr<BufferRing> ring_;
  FrameSink* sink_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  bool have_last_frame_id_ = false;
  guint64 last_frame_id_ = 0;
  guint64 last_missing_ = 0;
  guint64 last_resent_ = 0;
  std::mutex pulses_mutex_;
  std::deque<pulse_id_t> pending_pulses_;  // software triggers awaiting their frame
};

void AravisCameraDevice::AdjustFeature(std::string_view field,
                                       const std::optional<ResolvedFeature>& feature,
                                       double& api_value, ValidationResult& result) const {
  if (!feature) {
    result.adjustments.push_back(fmt::format("{}: {} -> ignored (the camera has no such control)",
                                             field, api_value));
    return;
  }
  GError* error = nullptr;
  double min = 0, max = 0, step = 0;
  const char* name = feature->name.c_str();
  if (feature->type == FeatureType::kFloat) {
    arv_device_get_float_feature_bounds(device(), name, &min, &max, &error);
    g_clear_error(&error);
    step = arv_device_get_float_feature_increment(device(), name, &error);
    if (error != nullptr || !std::isfinite(step) || step >= max - min) step = 0;
  } else {
    gint64 imin = 0, imax = 0;
    arv_device_get_integer_feature_bounds(device(), name, &imin, &imax, &error);
    min = static_cast<double>(imin);
    max = static_cast<double>(imax);
    g_clear_error(&error);
    step = static_cast<double>(arv_device_get_integer_feature_increment(device(), name, &error));
    if (error != nullptr || step < 1) step = 1;
  }
  g_clear_error(&error);
  // Bounds in API units (a period feature swaps them).
  double api_min = FeatureToApi(*feature, feature->is_period ? max : min);
  double api_max = FeatureToApi(*feature, feature->is_period ? min : max);
  double api_step = feature->is_period ? 0.0 : step * feature->api_per_unit;
  AdjustDouble(field, api_value, api_min, api_max, api_step, result);
}

ValidationResult AravisCameraDevice::Validate(CameraConfiguration& config) const {
  ValidationResult result;
  CheckPixelFormat(config.pixel_format, info_.pixel_formats, result);
  CheckTriggerMode(config.trigger_mode, info_.trigger_modes, result);
  GError* error = nullptr;
  gint width_step = arv_camera_get_width_increment(camera_, &error);
  g_clear_error(&error);
  gint x_step = arv_camera_get_x_offset_increment(camera_, &error);
  g_clear_error(&error);
  gint min_width = 1, max_width = 0;
  arv_camera_get_width_bounds(camera_, &min_width, &max_width, &error);
  g_clear_error(&error);
  AdjustRoi(config.roi, info_.sensor_width, info_.sensor_height, std::max(x_step, 1),
            std::max(width_step, 1), std::max(min_width, 1), result);
  if (!(config.exposure_s > 0.0)) {
    result.problems.push_back(fmt::format("exposure_s = {}: must be > 0", config.exposure_s));
  } else {
    AdjustFeature("exposure_s", exposure_, config.exposure_s, result);
  }
  if (config.gain_db < 0.0 && !(gain_ && gain_->is_raw)) {
    result.problems.push_back(fmt::format("gain_db = {}: must be >= 0", config.gain_db));
  } else {
    AdjustFeature("gain_db", gain_, config.gain_db, result);
  }
  if (!(config.frame_rate_hz > 0.0)) {
    result.problems.push_back(
        fmt::format("frame_rate_hz = {}: must be > 0", config.frame_rate_hz));
  } else if (config.trigger_mode == TriggerMode::kFreeRun) {
    AdjustFeature("frame_rate_hz", frame_rate_, config.frame_rate_hz, result);
  }
  if (config.trigger_mode == TriggerMode::kHardware) {
    const std::vector<std::string>& lines = info_.trigger_lines;
    if (config.trigger_line.empty() && !lines.empty()) config.trigger_line = lines.front();
    if (std::find(lines.begin(), lines.end(), config.trigger_line) == lines.end()) {
      result.problems.push_back(fmt::format("trigger_line = '{}': not a trigger source of {} "
                                            "(sources: {})",
                                            config.trigger_line, info_.uri,
                                            fmt::join(lines, ", ")));
    }
  }
  if (config.packet_size_bytes != 0 && arv_camera_is_gv_device(camera_)) {
    gint64 min = 0, max = 0;
    arv_device_get_integer_feature_bounds(device(), "GevSCPSPacketSize", &min, &max, &error);
    g_clear_error(&error);
    if (max > 0) {
      AdjustInt("packet_size_bytes", config.packet_size_bytes, static_cast<int>(min),
                static_cast<int>(max), 4, result);
    }
  }
  return result;
}

Status AravisCameraDevice::WriteFeature(const ResolvedFeature& feature, double api_value) {
  GError* error = nullptr;
  double value = ApiToFeature(feature, api_value);
  if (feature.type == FeatureType::kFloat) {
    arv_device_set_float_feature_value(device(), feature.name.c_str(), value, &error);
  } else {
    arv_device_set_integer_feature_value(device(), feature.name.c_str(),
                                         static_cast<gint64>(std::llround(value)), &error);
  }
  return StatusFromGError(error, "writing " + feature.name);
}

Status AravisCameraDevice::ConfigureTrigger(const CameraConfiguration& config) {
  GError* error = nullptr;
  if (config.trigger_mode == TriggerMode::kFreeRun) {
    arv_camera_clear_triggers(camera_, &error);
    if (error != nullptr) return StatusFromGError(error, "clearing triggers");
    if (frame_rate_enable_) {
      arv_device_set_boolean_feature_value(device(), frame_rate_enable_->name.c_str(), TRUE,
                                           &error);
      g_clear_error(&error);  // optional on many cameras
    }
    if (frame_rate_) return WriteFeature(*frame_rate_, config.frame_rate_hz);
    return Status::Ok();
  }
  // arv_camera_set_trigger selects FrameStart, sets TriggerMode On and the source, and turns
  // other selectors off, with the vendor exceptions Aravis knows about.
  const std::string source =
      config.trigger_mode == TriggerMode::kSoftware ? "Software" : config.trigger_line;
  arv_camera_set_trigger(camera_, source.c_str(), &error);
  if (error != nullptr) return StatusFromGError(error, "setting trigger source " + source);
  return Status::Ok();
}

void AravisCameraDevice::ConfigureChunks(const CameraConfiguration& config) {
  g_clear_object(&chunk_parser_);
  GError* error = nullptr;
  if (!config.use_chunk_timestamps || !arv_camera_are_chunks_available(camera_, &error)) {
    g_clear_error(&error);
    return;
  }
  arv_camera_set_chunks(camera_, "Timestamp", &error);
  if (error != nullptr) {
    FOOTSCAN_LOG_DEBUG("drivers", "{}: no Timestamp chunk ({}); using the stream timestamp",
                       info_.uri, error->message);
    g_clear_error(&error);
    return;
  }
  chunk_parser_ = arv_camera_create_chunk_parser(camera_);
}

Status AravisCameraDevice::Configure(const CameraConfiguration& config) {
  GError* error = nullptr;
  arv_camera_set_pixel_format_from_string(camera_,
                                          std::string(PixelFormatName(config.pixel_format)).c_str(),
                                          &error);
  if (error != nullptr) return StatusFromGError(error, "setting PixelFormat");
  arv_camera_set_region(camera_, config.roi.x, config.roi.y, config.roi.width,
                        config.roi.height, &error);
  if (error != nullptr) return StatusFromGError(error, "setting the ROI");
  if (exposure_) {
    if (Status s = WriteFeature(*exposure_, config.exposure_s); !s.ok()) return s;
  }
  if (gain_) {
    if (Status s = WriteFeature(*gain_, config.gain_db); !s.ok()) return s;
  }
  if (Status s = ConfigureTrigger(config); !s.ok()) return s;
  if (arv_camera_is_gv_device(camera_)) {
    if (config.packet_size_bytes == 0) {
      arv_camera_gv_auto_packet_size(camera_, &error);
    } else {
      arv_camera_gv_set_packet_size(camera_, config.packet_size_bytes, &error);
    }
    if (error != nullptr) return StatusFromGError(error, "setting the packet size");
  }
  ConfigureChunks(config);
  payload_bytes_ = arv_camera_get_payload(camera_, &error);
  if (error != nullptr) return StatusFromGError(error, "reading PayloadSize");
  config_ = config;
  return Status::Ok();
}

Status AravisCameraDevice::Start(std::shared_ptr<BufferPool> pool, FrameSink& sink) {
  GError* error = nullptr;
  stream_ = arv_camera_create_stream(camera_, nullptr, nullptr, &error);
  if (stream_ == nullptr) return StatusFromGError(error, "creating the stream");
  if (ARV_IS_GV_STREAM(stream_)) {
    g_object_set(stream_, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, "packet-resend",
                 config_.packet_resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS
                                       : ARV_GV_STREAM_PACKET_RESEND_NEVER,
                 "frame-retention", static_cast<guint>(config_.frame_timeout_s * 1e6), nullptr);
    guint64 ticks = arv_gv_device_get_timestamp_tick_frequency(ARV_GV_DEVICE(device()), &error);
    g_clear_error(&error);
    ticks_per_second_ = ticks > 0 ? static_cast<double>(ticks) : 1e9;
  }
  clock_ = TimestampClock::kDeviceCounter;
  if (auto ptp = ResolveFeature(genicam_, GenicamConcept::kPtpEnable, true)) {
    if (arv_device_get_boolean_feature_value(device(), ptp->name.c_str(), &error)) {
      clock_ = TimestampClock::kPtp;
    }
    g_clear_error(&error);
  }
  pool_ = std::move(pool);
  sink_ = &sink;
  ring_ = std::make_shared<BufferRing>();
  ring_->stream = stream_;
  ring_->streaming = true;
  ring_->lent.assign(pool_->count(), false);
  while (std::optional<size_t> index = pool_->Acquire()) {
    ring_->buffers.resize(pool_->count(), nullptr);
    ArvBuffer* buffer = arv_buffer_new_full(pool_->buffer_bytes(), pool_->data(*index),
                                            GSIZE_TO_POINTER(*index + 1), nullptr);
    ring_->buffers[*index] = buffer;
    arv_stream_push_buffer(stream_, buffer);
  }
  BufferPool* raw_pool = pool_.get();  // the recycler is only ever called by this pool
  pool_->SetRecycler([ring = ring_, raw_pool](size_t index) {
    std::lock_guard lock(ring->mutex);
    if (!ring->streaming) {
      raw_pool->MarkFree(index);
      return;
    }
    ring->lent[index] = false;
    arv_stream_push_buffer(ring->stream, ring->buffers[index]);
  });
  have_last_frame_id_ = false;
  last_missing_ = last_resent_ = 0;
  failed_triggers_.store(0);
  {
    std::lock_guard lock(pulses_mutex_);
    pending_pulses_.clear();
  }
  stop_ = false;
  arv_camera_start_acquisition(camera_, &error);
  if (error != nullptr) return StatusFromGError(error, "AcquisitionStart");
  thread_ = std::thread([this] { Run(); });
  return Status::Ok();
}

void AravisCameraDevice::Run() {
  while (!stop_.load()) {
    if (lost_.load()) {
      sink_->OnDisconnected(Status(
          StatusCode::kUnavailable,
          fmt::format("{}: control of the camera was lost (heartbeat or commands unanswered): "
                      "check its power, cable and network",
                      info_.uri)));
      return;
    }
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream_, kPopTimeoutUs);
    if (buffer != nullptr) Deliver(buffer);
  }
}

void AravisCameraDevice::Deliver(ArvBuffer* buffer) {
  const size_t index = GPOINTER_TO_SIZE(arv_buffer_get_user_data(buffer)) - 1;
  FrameMetadata metadata;
  metadata.status = FrameStatusOf(arv_buffer_get_status(buffer));
  if (ARV_IS_GV_STREAM(stream_)) {
    guint64 resent = 0, missing = 0;
    arv_gv_stream_get_statistics(ARV_GV_STREAM(stream_), &resent, &missing);
    metadata.missing_packets = static_cast<uint32_t>(missing - last_missing_);
    sink_->OnPacketStatistics(missing - last_missing_, resent - last_resent_);
    last_missing_ = missing;
    last_resent_ = resent;
  }
  // Frames lost since the last buffer, from the frame ids (frame_id_gap.h): only a gap the
  // stream could have (software trigger: the triggers awaiting their frame; otherwise the
  // buffers in flight plus the frames of a stalled second), and only from a complete buffer:
  // an incomplete one may carry a bogus id (F5).
  const guint64 frame_id = arv_buffer_get_frame_id(buffer);
  uint64_t lost_frames = 0;
  if (metadata.status == FrameStatus::kComplete) {
    uint64_t max_gap = ring_->buffers.size() + 1000;
    if (config_.trigger_mode == TriggerMode::kSoftware) {
      std::lock_guard lock(pulses_mutex_);
      max_gap = pending_pulses_.empty() ? 0 : pending_pulses_.size() - 1;
    }
    if (have_last_frame_id_ && frame_id != last_frame_id_ + 1) {
      const std::optional<uint64_t> gap = aravis_internal::FrameIdGap(last_frame_id_, frame_id, max_gap);
      if (gap) {
        lost_frames = *gap;
      } else {
        FOOTSCAN_LOG_WARN("drivers", "{}: frame id jumped from {} to {} (more than the {} frames it "
                          "could have lost): not counted as lost", info_.uri, last_frame_id_,
                          frame_id, max_gap);
      }
    }
    have_last_frame_id_ = true;
    last_frame_id_ = frame_id;
  }
  for (uint64_t i = 0; i < lost_frames; ++i) sink_->OnFrameDropped(false);
  metadata.device_frame_id = frame_id;

  int64_t timestamp_ns = static_cast<int64_t>(arv_buffer_get_timestamp(buffer));
  if (chunk_parser_ != nullptr && metadata.status == FrameStatus::kComplete &&
      arv_buffer_has_chunks(buffer)) {
    GError* error = nullptr;
    gint64 ticks = arv_chunk_parser_get_integer_value(chunk_parser_, buffer, "ChunkTimestamp",
                                                      &error);
    if (error == nullptr) timestamp_ns = std::llround(ticks * (1e9 / ticks_per_second_));
    g_clear_error(&error);
  }
  metadata.device_timestamp_ns = timestamp_ns;
  metadata.timestamp_clock = timestamp_ns != 0 ? clock_ : TimestampClock::kNone;
  metadata.host_timestamp_ns = HostMonotonicNs();
  if (config_.trigger_mode == TriggerMode::kSoftware) {
    std::lock_guard lock(pulses_mutex_);
    for (uint64_t i = 0; i < lost_frames && !pending_pulses_.empty(); ++i) pending_pulses_.pop_front();
    if (!pending_pulses_.empty()) {
      metadata.pulse_id = pending_pulses_.front();
      pending_pulses_.pop_front();
    }
  }
  metadata.exposure_s = config_.exposure_s;
  metadata.gain_db = config_.gain_db;
  metadata.pixel_format = config_.pixel_format;
  metadata.width = config_.roi.width;
  metadata.height = config_.roi.height;
  metadata.stride_bytes = static_cast<size_t>(config_.roi.width) *
                          std::max(PixelFormatBytesPerPixel(config_.pixel_format), 1);
  size_t size = 0;
  arv_buffer_get_data(buffer, &size);
  metadata.bytes_used = size;
  {
    std::lock_guard lock(ring_->mutex);
    ring_->lent[index] = true;
  }
  sink_->OnFrame(Frame(pool_, index, std::move(metadata)));
}

Status AravisCameraDevice::Stop() {
  if (stream_ == nullptr) return Status::Ok();
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  GError* error = nullptr;
  Status status;
  if (!lost_.load()) {
    arv_camera_stop_acquisition(camera_, &error);
    status = StatusFromGError(error, "AcquisitionStop");
  }
  std::vector<size_t> queued;
  {
    std::lock_guard lock(ring_->mutex);
    ring_->streaming = false;
    pool_->ClearRecycler();
    for (size_t i = 0; i < ring_->buffers.size(); ++i) {
      if (ring_->buffers[i] == nullptr) continue;
      if (ring_->lent[i]) {
        g_object_unref(ring_->buffers[i]);  // the wrapper only; the client still reads the pool
      } else {
        queued.push_back(i);
      }
    }
    ring_->buffers.clear();
  }
  g_clear_object(&stream_);  // joins the stream thread and frees the queued wrappers
  for (size_t i : queued) pool_->MarkFree(i);
  ring_.reset();
  pool_.reset();
  return status;
}

Status AravisCameraDevice::Trigger(pulse_id_t pulse_id) {
  {
    std::lock_guard lock(pulses_mutex_);
    pending_pulses_.push_back(pulse_id);
  }
  GError* error = nullptr;
  arv_camera_software_trigger(camera_, &error);
  if (error != nullptr) {
    {
      std::lock_guard lock(pulses_mutex_);
      if (!pending_pulses_.empty()) pending_pulses_.pop_back();
    }
    Status status = StatusFromGError(error, info_.uri + ": TriggerSoftware");
    // A camera that did not answer a command through all of GVCP's retries (2.5-5 s) is gone,
    // even if the heartbeat has not said so yet (that may take longer than the recording): F4.
    if (status.code() == StatusCode::kUnavailable &&
        failed_triggers_.fetch_add(1) + 1 >= kMaxFailedTriggers) {
      lost_ = true;
    }
    return status;
  }
  failed_triggers_.store(0);
  return Status::Ok();
}

Expected<PtpStatus> AravisCameraDevice::GetPtpStatus() {
  auto enable = ResolveFeature(genicam_, GenicamConcept::kPtpEnable, true);
  if (!enable) return Status(StatusCode::kUnimplemented, info_.uri + " has no PTP");
  GError* error = nullptr;
  PtpStatus status;
  status.enabled = arv_device_get_boolean_feature_value(device(), enable->name.c_str(), &error);
  if (error != nullptr) return StatusFromGError(error, "reading " + enable->name);
  if (auto state = ResolveFeature(genicam_, GenicamConcept::kPtpStatus, true)) {
    const char* value = arv_device_get_string_feature_value(device(), state->name.c_str(), &error);
    if (error != nullptr) return StatusFromGError(error, "reading " + state->name);
    status.state = value != nullptr ? value : "";
  }
  return status;
}

void AravisCameraDevice::Close() {
  if (camera_ == nullptr) return;
  (void)Stop();
  g_clear_object(&chunk_parser_);
  if (control_lost_handler_ != 0) {
    g_signal_handler_disconnect(device(), control_lost_handler_);
    control_lost_handler_ = 0;
  }
  g_clear_object(&camera_);
}

}  // namespace

std::unique_ptr<CameraDevice> CreateAravisCameraDevice(ArvCamera* camera, CameraInfo info) {
  return std::make_unique<AravisCameraDevice>(camera, std::move(info));
}

}  // namespace footscan
