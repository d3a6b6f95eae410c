// The V4L2 backend ("v4l2:/dev/videoN"): UVC (and other V4L2 capture) cameras through
// memory-mapped streaming I/O. All kernel calls go through a V4l2Syscalls seam, so tests run
// the backend against FakeV4l2.
//
// Formats: frames are delivered as
//   Mono8 (from GREY as is, from YUYV's luma, or MJPEG decoded to grey),
//   Bgr8  (from YUYV converted or MJPEG decoded in colour; OpenCV),
//   YUYV  and MJPEG (the device's bytes as they are).
// Validate() picks the device format for the requested pixel format (preferring the one that
// needs least work: GREY, then YUYV, then MJPEG), adjusts the ROI to the nearest discrete
// frame size (UVC cameras have no offsets) and the rate to the nearest frame interval.
// Exposure and gain are left to the camera's own controls. Free-run only (UVC has no
// trigger input).
//
// Acquisition: a thread polls the device, dequeues each filled buffer, converts it into a
// buffer of the camera's BufferPool and queues the V4L2 buffer again. A gap in the V4L2
// sequence numbers is reported as dropped frames. Timestamps flagged
// V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC are CLOCK_MONOTONIC (TimestampClock::kHostMonotonic);
// other timestamp types are reported as TimestampClock::kNone. ENODEV (unplugged) ends
// acquisition with FrameSink::OnDisconnected.
#pragma once

#include "drivers/camera_backend.h"
#include "drivers/v4l2/v4l2_syscalls.h"

#include <memory>
#include <string>
#include <vector>

namespace footscan {

struct V4l2BackendOptions {
  std::shared_ptr<V4l2Syscalls> syscalls;  // null: the kernel (KernelV4l2Syscalls())
  std::vector<std::string> device_paths;   // nodes to consider; empty: all /dev/video*
  int device_buffers = 4;                  // V4L2 buffers requested (the driver may adjust)
};

std::unique_ptr<CameraBackend> CreateV4l2Backend(const V4l2BackendOptions& options = {});

}  // namespace footscan
