#include "capture/recorder.h"

#include "capture/frameset_admission.h"

#include <sys/statvfs.h>
#include <time.h>

#include <fmt/format.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

#include "capture/session_writer.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/logging.h"
#include "drivers/software_trigger.h"

namespace footscan {

namespace {

double ProcessCpuSeconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

uint64_t DiskFreeBytes(const std::filesystem::path& folder) {
  struct statvfs st {};
  if (::statvfs(folder.c_str(), &st) != 0) return 0;
  return static_cast<uint64_t>(st.f_bavail) * st.f_frsize;
}

// Bytes one frame of the validated configuration needs (MJPEG: at most 3 bytes per pixel).
uint64_t FrameCapacity(const CameraConfiguration& config, const CameraInfo& info) {
  const int width = config.roi.width > 0 ? config.roi.width : info.sensor_width;
  const int height = config.roi.height > 0 ? config.roi.height : info.sensor_height;
  const int bpp = PixelFormatBytesPerPixel(config.pixel_format);
  return static_cast<uint64_t>(width) * static_cast<uint64_t>(height) * (bpp > 0 ? bpp : 3);
}

}  // namespace

// One camera: its device, its record buffers and the queue between its two threads.
struct Recorder::Stream {
  size_t slot = 0;
  CaptureCamera camera;
  std::shared_ptr<Camera> device;
  SegmentWriter* segment = nullptr;
  std::vector<RecordBuffer> buffers;
  std::vector<RecordMeta> metas;  // metadata of the frame in buffers[i]

  std::mutex mutex;
  std::deque<size_t> free;     // buffers the acquisition thread may fill
  std::deque<size_t> pending;  // buffers waiting for the writer
  std::string error;           // guarded by mutex
  bool write_failed = false;   // writer thread only

  Writer* writer = nullptr;  // the writer thread that writes this camera

  std::atomic<bool> acquiring{true};
  std::atomic<bool> alive{true};
  std::atomic<uint64_t> received{0};
  std::atomic<uint64_t> queue_drops{0};     // every frame the recorder dropped
  std::atomic<uint64_t> frameset_drops{0};  // of them: frames of a frameset refused as a whole
  std::atomic<uint64_t> incomplete{0};
  std::thread acquire_thread;
  uint64_t last_frames = 0;  // for the live status rates
  uint64_t last_bytes = 0;

  void SetError(const std::string& message) {
    std::lock_guard<std::mutex> lock(mutex);
    if (error.empty()) error = message;
  }
};

// One writer thread and the cameras it writes; `seq` counts the frames they queued.
struct Recorder::Writer {
  std::vector<Stream*> streams;
  std::thread thread;
  std::mutex mutex;  // guards seq, finished
  std::condition_variable ready;
  uint64_t seq = 0;
  bool finished = false;  // the acquisition threads have ended

  void Notify() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++seq;
    }
    ready.notify_one();
  }
};

Recorder::Recorder(CameraManager& manager, CaptureConfig config)
    : manager_(manager), config_(std::move(config)) {}

Recorder::~Recorder() {
  for (auto& stream : streams_) {
    stream->acquiring.store(false);
    if (stream->acquire_thread.joinable()) stream->acquire_thread.join();
  }
  StopWriters();
}

// After the acquisition threads ended: the writers write what is queued and return.
void Recorder::StopWriters() {
  for (auto& w : writers_) {
    {
      std::lock_guard<std::mutex> lock(w->mutex);
      w->finished = true;
    }
    w->ready.notify_all();
  }
  for (auto& w : writers_) {
    if (w->thread.joinable()) w->thread.join();
  }
}

Status Recorder::Setup() {
  std::vector<SessionCamera> session_cameras;
  std::vector<std::shared_ptr<Camera>> devices;
  for (size_t slot = 0; slot < config_.cameras.size(); ++slot) {
    auto stream = std::make_unique<Stream>();
    stream->slot = slot;
    stream->camera = config_.cameras[slot];
    const std::string who = fmt::format("camera {} ({})", stream->camera.name, stream->camera.uri);
    Expected<std::shared_ptr<Camera>> device = manager_.OpenCamera(stream->camera.uri);
    if (!device) return device.status().WithContext(who);
    CameraConfiguration& config = stream->camera.config;
    ValidationResult validation = (*device)->Validate(config);
    if (validation.status == ConfigurationStatus::kInvalid) {
      return Status(StatusCode::kInvalidArgument, who + ": " + validation.ToString());
    }
    for (const std::string& change : validation.adjustments) {
      FOOTSCAN_LOG_WARN("capture", "{}: adjusted {}", who, change);
    }
    if (validation.status == ConfigurationStatus::kAdjusted) (void)(*device)->Validate(config);
    if (Status s = (*device)->Configure(config); !s.ok()) return s.WithContext(who);
    const uint64_t capacity = FrameCapacity(config, (*device)->info());
    for (size_t i = 0; i < config_.queue_frames; ++i) {
      stream->buffers.emplace_back(capacity);
      // Touch every page now: first-touch page faults would otherwise land in the recording.
      std::memset(stream->buffers.back().data(), 0, RecordSizeFor(capacity));
      stream->free.push_back(i);
    }
    stream->metas.resize(config_.queue_frames);
    stream->device = *device;
    devices.push_back(*device);
    session_cameras.push_back({config.camera_id, stream->camera.name, stream->camera.uri,
                               stream->camera.role});
    streams_.push_back(std::move(stream));
  }
  std::vector<size_t> buffers(streams_.size(), config_.queue_frames);
  admission_ = std::make_unique<FramesetAdmission>(
      buffers, std::max<uint64_t>(16, config_.queue_frames));
  if (config_.trigger_uri.rfind("software:", 0) == 0) {
    trigger_ = CreateSoftwareTriggerSource(devices);
  } else if (!config_.trigger_uri.empty()) {
    Expected<std::unique_ptr<TriggerSource>> trigger = manager_.OpenTriggerSource(config_.trigger_uri);
    if (!trigger) return trigger.status().WithContext("trigger " + config_.trigger_uri);
    trigger_ = std::move(*trigger);
  }
  if (trigger_) {
    if (Status s = trigger_->Configure(config_.trigger); !s.ok()) {
      return s.WithContext("trigger " + config_.trigger_uri);
    }
  }
  std::string rig_json;
  try {
    if (!config_.rig_file.empty()) rig_json = ReadFileToString(config_.rig_file);
  } catch (const Error& e) {
    return Status(StatusCode::kNotFound, e.what());
  }
  SessionWriterOptions options;
  options.segment = config_.writer;
  options.grouping = config_.grouping;
  options.reserve_bytes = config_.reserve_bytes;
  Expected<std::unique_ptr<SessionWriter>> writer = SessionWriter::Create(
      config_.output, session_cameras, options, config_.ToJson(), rig_json);
  if (!writer) return writer.status();
  writer_ = std::move(*writer);
  for (auto& stream : streams_) stream->segment = &writer_->stream(stream->slot);
  const size_t n = std::min(writer_threads_, streams_.size());
  for (size_t i = 0; i < n; ++i) writers_.push_back(std::make_unique<Writer>());
  for (auto& stream : streams_) {
    stream->writer = writers_[stream->slot % n].get();
    stream->writer->streams.push_back(stream.get());
  }
  return Status::Ok();
}

void Recorder::AcquireLoop(Stream& s) {
  while (s.acquiring.load()) {
    if (config_.frame_count > 0 && s.received.load() >= config_.frame_count) break;
    Expected<Frame> frame = s.device->WaitFrame(std::chrono::milliseconds(100));
    if (!frame) {
      const StatusCode code = frame.status().code();
      if (code == StatusCode::kTimeout) continue;
      if (code == StatusCode::kUnavailable || s.device->state() == CameraState::kDisconnected) {
        s.SetError("camera lost: " + frame.status().ToString());
        FOOTSCAN_LOG_ERROR("capture", "camera {} lost: {}; the other cameras go on",
                           s.camera.name, frame.status().ToString());
        s.alive.store(false);
        admission_->OnCameraLost(s.slot);
        break;
      }
      if (code == StatusCode::kFailedPrecondition) break;  // stopped
      continue;
    }
    s.received.fetch_add(1);
    // A frame whose pixels are not whole (lost packets, timeout) is counted and not stored: its
    // record would be no good to anyone (and Aravis reports fewer bytes than its rows span, a
    // record the reader rejects). Its pulse's frameset lacks this camera, like a lost frame.
    if (frame->metadata().status != FrameStatus::kComplete) {
      s.incomplete.fetch_add(1);
      continue;
    }
    // The disk is behind: drop rather than stall the camera, whole framesets where the frame
    // has a pulse id (frameset_admission.h).
    const pulse_id_t pulse = frame->metadata().pulse_id;
    using Verdict = FramesetAdmission::Verdict;
    const Verdict verdict = pulse != kInvalidId<pulse_id_t> ? admission_->OnFrame(s.slot, pulse)
                            : admission_->TakeUncoordinated(s.slot) ? Verdict::kTake
                                                                    : Verdict::kDropFrame;
    if (verdict != Verdict::kTake) {
      s.queue_drops.fetch_add(1);
      if (verdict == Verdict::kDropFrameset) s.frameset_drops.fetch_add(1);
      continue;
    }
    std::optional<size_t> slot;
    {
      std::lock_guard<std::mutex> lock(s.mutex);
      if (!s.free.empty()) {
        slot = s.free.front();
        s.free.pop_front();
      }
    }
    if (!slot) {  // cannot happen while admission_ counts right; never stall the camera
      s.queue_drops.fetch_add(1);
      continue;
    }
    const FrameMetadata& metadata = frame->metadata();
    if (metadata.bytes_used > s.buffers[*slot].payload_capacity()) {
      s.buffers[*slot] = RecordBuffer(metadata.bytes_used);
    }
    // The one copy per frame; its CRC-32C is computed on the way, off the writer thread.
    s.buffers[*slot].CopyPayload(frame->data(), metadata.bytes_used);
    s.metas[*slot] = RecordMeta{metadata, 0};
    frame->Release();  // the driver's buffer goes back before the disk sees the frame
    {
      std::lock_guard<std::mutex> lock(s.mutex);
      s.pending.push_back(*slot);
    }
    s.writer->Notify();
  }
}

// Passes over the cameras until a pass finds nothing queued after the acquisition threads
// ended; sleeps while no camera has queued a frame since the last look.
void Recorder::WriteLoop(Writer& w) {
  for (;;) {
    uint64_t seen;
    bool finished;
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      seen = w.seq;
      finished = w.finished;
    }
    bool wrote = false;
    for (Stream* s : w.streams) wrote |= WriteQueued(*s);
    if (wrote) continue;
    if (finished) break;  // every frame queued before `finished` was seen by this pass
    std::unique_lock<std::mutex> lock(w.mutex);
    w.ready.wait(lock, [&] { return w.seq != seen || w.finished; });
  }
}

// Writes everything the camera has queued (up to kMaxBatchBytes) in one batch; false if
// nothing was queued.
bool Recorder::WriteQueued(Stream& s) {
  constexpr uint64_t kMaxBatchBytes = 64ull << 20;
  std::vector<size_t> batch;
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    uint64_t bytes = 0;
    while (!s.pending.empty() && bytes < kMaxBatchBytes) {
      batch.push_back(s.pending.front());
      bytes += RecordSizeFor(s.metas[batch.back()].payload_size());
      s.pending.pop_front();
    }
  }
  if (batch.empty()) return false;
  if (s.write_failed) {
    s.queue_drops.fetch_add(batch.size());
  } else {
    std::vector<RecordMeta> metas;
    std::vector<RecordBuffer*> buffers;
    for (size_t slot : batch) {
      metas.push_back(s.metas[slot]);
      buffers.push_back(&s.buffers[slot]);
    }
    const uint64_t before = s.segment->frames_written();
    Status status = s.segment->WriteBatch(metas, buffers);
    if (!status.ok()) {
      s.write_failed = true;
      // The failing frame and the rest of the batch are not in the session: counted as drops.
      const uint64_t written = s.segment->frames_written() - std::min(before, s.segment->frames_written());
      s.queue_drops.fetch_add(batch.size() - std::min<uint64_t>(written, batch.size()));
      s.SetError(status.ToString());
      if (status.code() == StatusCode::kResourceExhausted) disk_full_.store(true);
    }
  }
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    for (size_t slot : batch) s.free.push_back(slot);
  }
  for (size_t i = 0; i < batch.size(); ++i) admission_->OnBufferFreed(s.slot);
  return true;
}

bool Recorder::AllPulsesArrived() const {
  const uint64_t fired = trigger_->pulses_fired();
  for (const auto& s : streams_) {
    if (!s->alive.load()) continue;
    if (config_.frame_count > 0 && s->received.load() >= config_.frame_count) continue;
    if (s->received.load() + s->device->Statistics().frames_dropped < fired) return false;
  }
  return true;
}

std::string Recorder::CheckStop(double elapsed_s) const {
  if (stop_requested_.load() || (external_stop_ != nullptr && external_stop_->load())) {
    return "stop_requested";
  }
  if (disk_full_.load()) return "disk_full";
  // A trigger that is gone fires no more pulses: every camera would wait for ever.
  if (trigger_ && trigger_->state() == TriggerState::kDisconnected) return "trigger_lost";
  bool any_alive = false;
  bool all_counted = config_.frame_count > 0;
  for (const auto& s : streams_) {
    any_alive |= s->alive.load();
    if (s->alive.load() && s->received.load() < config_.frame_count) all_counted = false;
  }
  if (!any_alive) return "all_cameras_lost";
  if (all_counted) return "frame_count";
  if (config_.duration_s > 0 && elapsed_s >= config_.duration_s) return "duration";
  // Triggered with a pulse count: once every pulse fired, frames still missing never come.
  if (config_.frame_count > 0 && trigger_ && trigger_->pulses_fired() >= config_.frame_count &&
      elapsed_s >= static_cast<double>(config_.frame_count) / config_.frame_rate_hz + 2.0) {
    return "frame_count";
  }
  return "";
}

RecorderStatus Recorder::Snapshot(double elapsed_s, double interval_s) {
  RecorderStatus status;
  status.elapsed_s = elapsed_s;
  status.disk_free_bytes = DiskFreeBytes(config_.output);
  for (auto& s : streams_) {
    RecorderStatus::Camera c;
    c.name = s->camera.name;
    c.frames = s->segment->frames_written();
    c.drops = s->queue_drops.load() + s->device->Statistics().frames_dropped;
    const uint64_t bytes = s->segment->bytes_written();
    if (interval_s > 0) {
      c.fps = static_cast<double>(c.frames - s->last_frames) / interval_s;
      c.mb_per_s = static_cast<double>(bytes - s->last_bytes) / interval_s / 1e6;
    }
    s->last_frames = c.frames;
    s->last_bytes = bytes;
    {
      std::lock_guard<std::mutex> lock(s->mutex);
      c.queue_fill = static_cast<double>(s->pending.size()) / static_cast<double>(s->buffers.size());
    }
    c.alive = s->alive.load();
    status.cameras.push_back(c);
  }
  return status;
}

Expected<RecorderSummary> Recorder::Run() {
  if (Status s = Setup(); !s.ok()) return s;
  for (auto& s : streams_) {
    if (Status status = s->device->Start(); !status.ok()) {
      return status.WithContext("starting camera " + s->camera.name);
    }
  }
  for (auto& w : writers_) w->thread = std::thread([this, writer = w.get()] { WriteLoop(*writer); });
  for (auto& s : streams_) {
    s->acquire_thread = std::thread([this, stream = s.get()] { AcquireLoop(*stream); });
  }
  std::string trigger_error;
  if (trigger_) {
    if (Status s = trigger_->Start(); !s.ok()) {
      trigger_error = "trigger " + config_.trigger_uri + " did not start: " + s.ToString();
      FOOTSCAN_LOG_ERROR("capture", "{}", trigger_error);
      RequestStop();
    }
  }
  const double cpu_start = ProcessCpuSeconds();
  const auto start = std::chrono::steady_clock::now();
  double last_status = 0.0;
  std::string reason;
  double elapsed = 0.0;
  while (reason.empty()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    reason = CheckStop(elapsed);
    if (status_callback_ && elapsed - last_status >= status_interval_s_) {
      status_callback_(Snapshot(elapsed, elapsed - last_status));
      last_status = elapsed;
    }
  }
  if (trigger_ && trigger_error.empty()) {
    // A box that stopped answering (or is gone) fails here: say so, the session stays valid.
    if (Status s = trigger_->Stop(); !s.ok()) {
      trigger_error = fmt::format("trigger {} {}: {}", config_.trigger_uri,
                                  reason == "trigger_lost" ? "lost mid-recording" : "did not stop",
                                  s.ToString());
      FOOTSCAN_LOG_ERROR("capture", "{}", trigger_error);
    }
  }
  // Frames exposed by the last pulses are still on their way: wait for them (every pulse
  // fired has its frame, or was counted dropped, at every live camera), at least two frame
  // periods and at most one second more (a slow machine, e.g. under a sanitizer, delivers late).
  if (reason == "duration" || reason == "stop_requested") {
    const auto min_wait = std::chrono::duration<double>(2.0 / config_.frame_rate_hz);
    const auto deadline = std::chrono::steady_clock::now() + min_wait + std::chrono::seconds(1);
    std::this_thread::sleep_for(min_wait);
    while (trigger_ && !AllPulsesArrived() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  for (auto& s : streams_) s->acquiring.store(false);
  for (auto& s : streams_) s->acquire_thread.join();
  for (auto& s : streams_) (void)s->device->Stop();
  StopWriters();
  const double cpu_s = ProcessCpuSeconds() - cpu_start;

  FinalizeInput input;
  input.stop_reason = reason;
  RecorderSummary summary;
  summary.folder = config_.output.string();
  summary.stop_reason = reason;
  summary.trigger_error = trigger_error;
  summary.duration_s = elapsed;
  summary.cpu_s = cpu_s;
  summary.refused_framesets = admission_->framesets_refused();
  for (auto& s : streams_) {
    RecorderCameraSummary c;
    c.name = s->camera.name;
    c.uri = s->camera.uri;
    c.queue_drops = s->queue_drops.load();
    c.frameset_drops = s->frameset_drops.load();
    c.camera_drops = s->device->Statistics().frames_dropped;
    c.incomplete = s->incomplete.load();
    {
      std::lock_guard<std::mutex> lock(s->mutex);
      c.error = s->error;
    }
    input.queue_drops.push_back(c.queue_drops);
    input.camera_errors.push_back(c.error);
    summary.bytes_written += s->segment->bytes_written();
    summary.cameras.push_back(c);
  }
  input.recorder = summary.ToJson();
  Expected<SessionManifest> manifest = writer_->Finalize(input);
  if (!manifest) return manifest.status();
  summary.framesets = manifest->framesets;
  summary.complete_framesets = manifest->complete_framesets;
  summary.missing_pulses = manifest->missing_pulses;
  for (size_t i = 0; i < summary.cameras.size(); ++i) {
    summary.cameras[i].frames = manifest->cameras[i].frames;
    if (summary.cameras[i].error.empty()) summary.cameras[i].error = manifest->cameras[i].error;
  }
  return summary;
}

std::string RecorderStatus::Line() const {
  std::string line = fmt::format("{:6.1f}s ", elapsed_s);
  for (const Camera& c : cameras) {
    line += fmt::format(" {} {}{:.1f}fps {:.1f}MB/s q{:.0f}% drop {} |", c.name, c.alive ? "" : "LOST ",
                        c.fps, c.mb_per_s, c.queue_fill * 100.0, c.drops);
  }
  return line + fmt::format(" free {:.1f} GB", static_cast<double>(disk_free_bytes) / 1e9);
}

std::string RecorderSummary::BriefReport() const {
  uint64_t frames = 0, drops = 0;
  for (const auto& c : cameras) {
    frames += c.frames;
    drops += c.queue_drops + c.camera_drops;
  }
  std::string report = fmt::format(
      "session {}: stopped by {} after {:.1f} s; {} frames from {} cameras ({:.1f} MB), {} drops; "
      "{} framesets, {} complete, {} dropped whole (disk behind); CPU {:.2f} ms per frame\n",
      folder, stop_reason, duration_s, frames, cameras.size(),
      static_cast<double>(bytes_written) / 1e6, drops, framesets, complete_framesets,
      refused_framesets,
      frames > 0 ? cpu_s * 1e3 / static_cast<double>(frames) : 0.0);
  for (const auto& c : cameras) {
    report += fmt::format("  {:<12} {:>7} frames  queue drops {}  camera drops {}  incomplete {}{}\n",
                          c.name, c.frames, c.queue_drops, c.camera_drops, c.incomplete,
                          c.error.empty() ? "" : "  ERROR: " + c.error);
  }
  if (!trigger_error.empty()) report += "  ERROR: " + trigger_error + "\n";
  return report;
}

nlohmann::json RecorderSummary::ToJson() const {
  nlohmann::json cams = nlohmann::json::array();
  for (const auto& c : cameras) {
    cams.push_back({{"name", c.name}, {"uri", c.uri}, {"frames", c.frames},
                    {"queue_drops", c.queue_drops}, {"frameset_drops", c.frameset_drops},
                    {"camera_drops", c.camera_drops},
                    {"incomplete", c.incomplete}, {"error", c.error}});
  }
  return {{"folder", folder}, {"stop_reason", stop_reason}, {"duration_s", duration_s},
          {"bytes_written", bytes_written}, {"framesets", framesets},
          {"complete_framesets", complete_framesets}, {"refused_framesets", refused_framesets},
          {"missing_pulses", missing_pulses}, {"trigger_error", trigger_error},
          {"cpu_s", cpu_s}, {"cameras", cams}};
}

}  // namespace footscan
