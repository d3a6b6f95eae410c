// Recorder: records a session from the cameras and trigger of a CaptureConfig.
//
// It opens and configures every camera through the CameraManager (any backend: Aravis, V4L2,
// or sim, which the simulator renders through), arms the trigger, and runs an acquisition
// thread per camera, which copies each frame into a free record buffer (the one copy per frame,
// CRC-32C computed on the way) and releases the driver's buffer at once, and a few writer
// threads for the session (its folder is on one disk; two by default, each with every other
// camera), which go round their cameras and write all the records a camera has queued in one
// vectored O_DIRECT write, so the disk sees few large sequential writes and the batches grow
// by themselves when it falls behind; the segments' fdatasyncs run on helper threads meanwhile. Each camera's queue is bounded by
// queue_frames buffers, all allocated and touched before recording starts; when the disk falls
// behind, whole framesets are dropped (every camera's frame of a trigger pulse, decided once per
// pulse: frameset_admission.h) and counted; acquisition never waits for the disk. A camera
// that disappears is reported and the others go on; a full disk stops the recording cleanly. Stops on duration, frame count, RequestStop() or the stop flag (which the
// CLI sets from SIGINT/SIGTERM), then finalizes the session: framesets are assembled by
// trigger pulse id (or timestamp), drops counted per camera and per frameset.
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture/capture_config.h"
#include "core/status.h"
#include "drivers/camera_manager.h"

namespace footscan {

// A live snapshot, delivered every status_interval_s.
struct RecorderStatus {
  struct Camera {
    std::string name;
    uint64_t frames = 0;       // written to disk
    uint64_t drops = 0;        // dropped by the recorder (queue full) or the camera
    double fps = 0.0;          // over the last interval
    double mb_per_s = 0.0;     // MB (1e6 bytes) written per second over the last interval
    double queue_fill = 0.0;   // 0..1
    bool alive = true;
  };
  double elapsed_s = 0.0;
  uint64_t disk_free_bytes = 0;
  std::vector<Camera> cameras;

  std::string Line() const;  // "12.0s  cam0 60.0fps 78.6MB/s q 6% drop 0 | ...  free 71.2 GB"
};

struct RecorderCameraSummary {
  std::string name;
  std::string uri;
  uint64_t frames = 0;           // in the session
  uint64_t queue_drops = 0;      // dropped by the recorder (no free buffer), all reasons
  uint64_t frameset_drops = 0;   // of queue_drops: frames of framesets refused as a whole
  uint64_t camera_drops = 0;     // lost before delivery (CameraStatistics::frames_dropped)
  uint64_t incomplete = 0;       // delivered with status != complete (lost packets...):
                                 // counted, not stored
  std::string error;             // why it stopped early, if it did
};

struct RecorderSummary {
  std::string folder;
  std::string stop_reason;  // "duration", "frame_count", "stop_requested", "disk_full",
                            // "all_cameras_lost", "trigger_lost" (the trigger disconnected)
  std::string trigger_error;  // the trigger failed to start or stop (e.g. a box that stopped
                              // answering), or was lost; empty if it did not
  double duration_s = 0.0;
  uint64_t bytes_written = 0;
  uint64_t framesets = 0;
  uint64_t complete_framesets = 0;
  uint64_t missing_pulses = 0;
  uint64_t refused_framesets = 0;  // pulses dropped by every camera (the disk was behind)
  double cpu_s = 0.0;             // process CPU time during the recording
  std::vector<RecorderCameraSummary> cameras;

  std::string BriefReport() const;  // a few lines for people
  nlohmann::json ToJson() const;
};

class Recorder {
 public:
  Recorder(CameraManager& manager, CaptureConfig config);
  ~Recorder();

  // Records until a stop condition; always finalizes what it wrote. Fails (without a
  // session) only if a camera or the trigger cannot be set up, or the folder is unusable.
  Expected<RecorderSummary> Run();

  // Thread-safe; Run() stops within ~0.1 s.
  void RequestStop() { stop_requested_.store(true); }
  // An external flag polled by Run() (e.g. set from a signal handler).
  void SetStopFlag(const std::atomic<bool>* flag) { external_stop_ = flag; }
  void SetStatusCallback(std::function<void(const RecorderStatus&)> callback,
                         double interval_s = 1.0) {
    status_callback_ = std::move(callback);
    status_interval_s_ = interval_s;
  }
  // Writer threads (>= 1, at most one per camera; default kDefaultWriterThreads); call before
  // Run(). Each owns every n-th camera and writes its queued records in turn.
  void SetWriterThreads(size_t n) { writer_threads_ = std::max<size_t>(1, n); }
  // Two: while one writer waits for the CPU (a loaded machine) or prepares its next write,
  // the other can have its write in flight (docs/capture-throughput.md).
  static constexpr size_t kDefaultWriterThreads = 2;

 private:
  struct Stream;
  struct Writer;
  Status Setup();
  void AcquireLoop(Stream& stream);
  void WriteLoop(Writer& writer);
  void StopWriters();
  bool WriteQueued(Stream& stream);
  RecorderStatus Snapshot(double elapsed_s, double interval_s);
  std::string CheckStop(double elapsed_s) const;
  bool AllPulsesArrived() const;  // every live camera has a frame (or drop) per pulse fired

  CameraManager& manager_;
  CaptureConfig config_;
  std::vector<std::unique_ptr<Stream>> streams_;
  std::unique_ptr<TriggerSource> trigger_;
  std::unique_ptr<class FramesetAdmission> admission_;
  std::unique_ptr<class SessionWriter> writer_;
  std::atomic<bool> stop_requested_{false};
  std::atomic<bool> disk_full_{false};
  std::vector<std::unique_ptr<Writer>> writers_;
  size_t writer_threads_ = kDefaultWriterThreads;
  const std::atomic<bool>* external_stop_ = nullptr;
  std::function<void(const RecorderStatus&)> status_callback_;
  double status_interval_s_ = 1.0;
};

}  // namespace footscan
