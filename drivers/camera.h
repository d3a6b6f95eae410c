// Camera: one opened camera of any backend, modelled on libcamera's Camera.
//
// A client gets a Camera from CameraManager::OpenCamera(uri), validates a CameraConfiguration
// (the camera answers valid / adjusted / invalid and adjusts the fields in place), configures
// it (which allocates the buffer pool), starts it, and takes frames with WaitFrame() (or a
// frame callback). The state machine below is enforced: a call in the wrong state returns
// kFailedPrecondition and changes nothing. Nothing here throws; every call returns a Status
// or an Expected.
//
//            OpenCamera()
//                 |
//                 v        Configure()
//           [kAcquired] ---------------> [kConfigured] <----+  Configure() again
//                 ^                        |      ^  ^------+
//                 |       Release()        | Start() | Stop()
//                 +------------------------+      v  |
//                                          |   [kRunning]
//   device lost (cable, power, kill) from  |      |
//   any state -> [kDisconnected]           |      | device lost
//   Release() from kAcquired, kConfigured, v      v
//   kDisconnected -> [kReleased] (final)  [kDisconnected]
//
// Validate() and info() work in every state; Trigger() only in kRunning with
// TriggerMode::kSoftware. Frames queued before a disconnect are still returned by WaitFrame();
// after them it returns kUnavailable. The destructor stops and releases as needed.
//
// Threading: the control calls (Configure, Start, Stop, Release) must come from one thread at
// a time; WaitFrame() and Trigger() may be called from other threads while running.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/status.h"
#include "core/types.h"
#include "drivers/frame.h"

namespace footscan {

class CameraDevice;  // drivers/camera_backend.h

enum class TriggerMode : uint8_t {
  kFreeRun,   // the camera exposes continuously at frame_rate_hz
  kSoftware,  // one frame per Camera::Trigger() (or SoftwareTriggerSource pulse)
  kHardware,  // one frame per pulse on trigger_line (a trigger box, or the sim trigger)
};
std::string_view TriggerModeName(TriggerMode mode);  // "free-run", "software", "hardware"

enum class CameraState : uint8_t {
  kAcquired, kConfigured, kRunning, kDisconnected, kReleased,
};
std::string_view CameraStateName(CameraState state);  // "acquired", ...

// A region of interest on the sensor, in pixels; width == 0 or height == 0 means the full
// sensor (after Validate() the fields hold the real ROI).
struct Roi {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
  bool operator==(const Roi&) const = default;
};

// What a client asks of a camera. Validate() adjusts fields to what the device can do.
struct CameraConfiguration {
  camera_id_t camera_id = kInvalidId<camera_id_t>;  // rig id stamped on every frame
  PixelFormat pixel_format = PixelFormat::kMono8;  // must be in CameraInfo::pixel_formats
  Roi roi;                        // pixels; adjusted to the device's offset/size increments
  double exposure_s = 0.005;      // seconds, > 0; clamped/rounded to the device's range/step
  double gain_db = 0.0;           // dB, >= 0; clamped to the device's range
  double frame_rate_hz = 30.0;    // free-run rate, > 0; clamped to the device's maximum
  TriggerMode trigger_mode = TriggerMode::kFreeRun;
  std::string trigger_line;       // kHardware: input line ("Line0"; sim: wire name); "" = default
  int buffer_count = 8;           // pre-allocated buffers, 2..256
  double frame_timeout_s = 1.0;   // a started frame not finished after this is kTimeout, > 0
  int packet_size_bytes = 0;      // GigE Vision packet size; 0 = negotiate automatically
  bool packet_resend = true;      // GigE Vision: ask the camera to resend lost packets
  bool use_chunk_timestamps = true;  // read the timestamp from chunk data where offered
};

enum class ConfigurationStatus : uint8_t { kValid, kAdjusted, kInvalid };
std::string_view ConfigurationStatusName(ConfigurationStatus status);

// What Validate() answered. For kAdjusted, `adjustments` says what changed
// ("exposure_s: 0.0050003 -> 0.005 (device step 1e-06 s)"); for kInvalid, `problems` says
// why (the configuration cannot be made to work, e.g. an unsupported pixel format).
struct ValidationResult {
  ConfigurationStatus status = ConfigurationStatus::kValid;
  std::vector<std::string> adjustments;
  std::vector<std::string> problems;
  std::string ToString() const;  // "adjusted: exposure_s: ...; roi.width: ..."
};

// Counters since the last Start().
struct CameraStatistics {
  uint64_t frames_delivered = 0;   // frames handed to the client (any status)
  uint64_t frames_incomplete = 0;  // of those, status != kComplete
  uint64_t frames_dropped = 0;     // frames lost before delivery (device frame id gaps,
                                   // no free buffer, client queue overflow)
  uint64_t buffer_underruns = 0;   // times the backend found no free buffer
  uint64_t missing_packets = 0;    // GigE Vision packets never received
  uint64_t resent_packets = 0;     // GigE Vision packets recovered by resend
  uint64_t triggers_sent = 0;      // software triggers sent
};

// Static description of a camera, as enumerated.
struct CameraInfo {
  std::string uri;         // "aravis:<device-id>", "v4l2:/dev/video0", "sim:cam0"
  std::string backend;     // "aravis", "v4l2", "sim"
  std::string transport;   // "GigE Vision", "USB3 Vision", "UVC", "sim"
  std::string vendor;
  std::string model;
  std::string serial;
  std::string address;     // IP address, USB path or device node; "" if none
  int sensor_width = 0;    // pixels
  int sensor_height = 0;   // pixels
  std::vector<PixelFormat> pixel_formats;
  std::vector<TriggerMode> trigger_modes;
  std::vector<std::string> trigger_lines;  // hardware trigger inputs ("Line0", ...)
  bool ptp_capable = false;                // the camera offers IEEE 1588
};

// PTP state of a camera (GenICam PtpStatus / GevIEEE1588Status).
struct PtpStatus {
  bool enabled = false;
  std::string state;  // "Master", "Slave", "Listening", "Disabled", ...
};

class Camera {
 public:
  using FrameCallback = std::function<void(Frame frame)>;

  // Built by backends (CameraBackend::Open); clients get Cameras from the CameraManager.
  explicit Camera(std::unique_ptr<CameraDevice> device);
  ~Camera();
  Camera(const Camera&) = delete;
  Camera& operator=(const Camera&) = delete;

  const CameraInfo& info() const;
  const std::string& uri() const { return info().uri; }
  CameraState state() const { return state_.load(); }

  // Adjusts `config` in place to what the device can do and says how (any state).
  ValidationResult Validate(CameraConfiguration& config) const;
  // Applies a configuration that Validate() answers kValid for (call Validate first: an
  // adjusted or invalid configuration is refused with kInvalidArgument listing why) and
  // allocates the buffer pool. States kAcquired, kConfigured.
  Status Configure(const CameraConfiguration& config);
  // The configuration in effect (valid after Configure()).
  const CameraConfiguration& configuration() const { return config_; }

  // Frames go to `callback` (on a backend thread; keep it short) instead of the WaitFrame()
  // queue. Only in kAcquired/kConfigured; an empty callback restores the queue.
  Status SetFrameCallback(FrameCallback callback);

  // kConfigured -> kRunning. Resets statistics and the sequence counter.
  Status Start();
  // kRunning -> kConfigured. Frames still queued are discarded; frames the client holds stay
  // valid. Idempotent in kConfigured.
  Status Stop();
  // kAcquired/kConfigured/kDisconnected -> kReleased: closes the device.
  Status Release();

  // Next frame, waiting up to `timeout`. kTimeout if none came, kUnavailable after the device
  // was lost, kFailedPrecondition when not running (and nothing is queued).
  Expected<Frame> WaitFrame(std::chrono::microseconds timeout);
  // Fires one software trigger (kRunning, TriggerMode::kSoftware). `pulse_id` is stamped on
  // the frame it produces where the backend can tell which frame that is.
  Status Trigger(pulse_id_t pulse_id = kInvalidId<pulse_id_t>);

  CameraStatistics Statistics() const;
  // kUnimplemented when the camera has no PTP.
  Expected<PtpStatus> GetPtpStatus();
  // The status that disconnected the camera (ok while connected).
  Status disconnect_reason() const;

 private:
  class Sink;
  Status CheckState(std::string_view call, std::initializer_list<CameraState> allowed) const;
  void Deliver(Frame frame);
  void Disconnect(Status reason);

  std::unique_ptr<CameraDevice> device_;
  std::unique_ptr<Sink> sink_;
  std::atomic<CameraState> state_{CameraState::kAcquired};
  CameraConfiguration config_;
  std::shared_ptr<BufferPool> pool_;
  FrameCallback callback_;

  mutable std::mutex mutex_;  // guards queue_, stats_, disconnect_reason_
  std::condition_variable frame_ready_;
  std::deque<Frame> queue_;
  CameraStatistics stats_;
  frame_id_t next_sequence_ = 0;
  Status disconnect_reason_;
};

}  // namespace footscan
