// The interface a camera backend implements (Aravis, V4L2, sim). A backend enumerates the
// cameras of one URI scheme and opens them as CameraDevices; the generic Camera wraps the
// device and enforces the state machine, so a device can assume its calls come in a legal
// order (Configure before Start, Start before Stop, nothing after Close) from one control
// thread. Vendor quirks (feature names, packet sizes, clocks) stay inside the backend.
//
// A running device delivers frames through the FrameSink it was started with, from any thread
// it likes: it takes a free buffer from the pool (BufferPool::Acquire), fills it (or lets the
// hardware fill it), and passes it on as a Frame. When the device is lost it calls
// FrameSink::OnDisconnected once and delivers nothing more. No call may throw.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "drivers/camera.h"
#include "drivers/frame.h"

namespace footscan {

// Where a running device sends what it produces. Implemented by Camera.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // A frame, complete or not (metadata().status says).
  virtual void OnFrame(Frame frame) = 0;
  // A frame that never reached a buffer (no free buffer, device-reported drop).
  virtual void OnFrameDropped(bool buffer_underrun) = 0;
  // Packet counters to add to the statistics (GigE Vision).
  virtual void OnPacketStatistics(uint64_t missing_packets, uint64_t resent_packets) = 0;
  // The device is gone (kUnavailable with the reason). Called at most once.
  virtual void OnDisconnected(Status reason) = 0;
};

// One opened camera of a backend.
class CameraDevice {
 public:
  virtual ~CameraDevice() = default;

  virtual const CameraInfo& info() const = 0;
  // Adjusts `config` to the device's ranges and increments; must not touch the hardware's
  // state (may read it). Generic checks (buffer_count, timeouts) are done by Camera.
  virtual ValidationResult Validate(CameraConfiguration& config) const = 0;
  // Writes a configuration Validate() accepted unchanged to the device.
  virtual Status Configure(const CameraConfiguration& config) = 0;
  // Bytes one frame needs at the configured format and ROI (buffer size for the pool).
  virtual size_t PayloadBytes() const = 0;
  // Begins acquisition into `pool`, delivering to `sink` until Stop().
  virtual Status Start(std::shared_ptr<BufferPool> pool, FrameSink& sink) = 0;
  // Ends acquisition; when it returns the sink is not called any more and every buffer not
  // lent to the client is back in the pool.
  virtual Status Stop() = 0;
  // Fires a software trigger; `pulse_id` goes on the frame it produces when known.
  virtual Status Trigger(pulse_id_t pulse_id) = 0;
  virtual Expected<PtpStatus> GetPtpStatus() {
    return Status(StatusCode::kUnimplemented, info().uri + " has no PTP");
  }
  // Closes the device (after Stop). The destructor closes too.
  virtual void Close() = 0;
};

// A camera backend: one URI scheme ("aravis", "v4l2", "sim").
class CameraBackend {
 public:
  virtual ~CameraBackend() = default;
  // The URI scheme, without the colon.
  virtual std::string_view scheme() const = 0;
  // Every camera the backend can see now (re-scans each call).
  virtual Expected<std::vector<CameraInfo>> Enumerate() = 0;
  // Opens the camera `id` (the URI after "<scheme>:"); kNotFound if there is none.
  virtual Expected<std::unique_ptr<CameraDevice>> Open(std::string_view id) = 0;
};

}  // namespace footscan
