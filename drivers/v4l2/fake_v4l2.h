// FakeV4l2: an in-memory V4L2 "kernel" behind the V4l2Syscalls seam, for testing the V4L2
// backend (and anything above it) where no video device exists. It keeps the semantics a
// UVC camera under videobuf2 shows, as far as a capture client can observe them:
//   - VIDIOC_QUERYCAP (capture + streaming; a metadata node has no VIDEO_CAPTURE),
//     ENUM_FMT, ENUM_FRAMESIZES / ENUM_FRAMEINTERVALS (discrete), G_FMT, TRY_FMT and S_FMT
//     that adjust an unsupported format or size to a supported one instead of failing,
//     G_PARM / S_PARM (frame interval, adjusted to the nearest supported rate);
//   - REQBUFS (MMAP only; count adjusted to [2, 32]; EBUSY while streaming, while buffers are
//     mapped, or when another fd owns the queue), QUERYBUF with mmap offsets, mmap/munmap;
//   - buffer states dequeued -> queued -> done -> dequeued: QBUF of a buffer that is already
//     queued or done is EINVAL, DQBUF on a non-blocking fd with nothing done is EAGAIN;
//   - STREAMON/STREAMOFF (STREAMOFF returns every buffer to the dequeued state);
//   - frames produced in real time at the frame rate into the oldest queued buffer, with
//     sequence numbers that keep counting when no buffer is queued (so drops show as gaps),
//     CLOCK_MONOTONIC timestamps flagged V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC, and pixels made
//     from the sequence number (GREY, YUYV, or a JPEG for MJPG);
//   - VIDIOC_QUERYCTRL / G_CTRL / S_CTRL for V4L2_CID_EXPOSURE_AUTO (manual = 1) and
//     V4L2_CID_EXPOSURE_ABSOLUTE (clamped to its range; EINVAL for other controls);
//   - poll(): POLLIN when a buffer is done, POLLERR when not streaming or unplugged;
//   - after Unplug(), every call on the device's fds fails with ENODEV.
// Thread-safe: the backend's acquisition thread and the test may call it concurrently.
#pragma once

#include "drivers/v4l2/v4l2_syscalls.h"

#include <linux/videodev2.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace footscan {

struct FakeV4l2Format {
  uint32_t fourcc = V4L2_PIX_FMT_GREY;
  std::vector<std::pair<int, int>> sizes;  // discrete width x height, pixels
};

struct FakeV4l2CameraSpec {
  std::string path = "/dev/video0";
  std::string driver = "uvcvideo";
  std::string card = "Fake UVC Camera";
  std::string bus_info = "usb-0000:00:14.0-3";
  std::vector<FakeV4l2Format> formats = {
      {V4L2_PIX_FMT_GREY, {{640, 480}, {320, 240}}},
      {V4L2_PIX_FMT_YUYV, {{640, 480}, {320, 240}}},
      {V4L2_PIX_FMT_MJPEG, {{640, 480}, {320, 240}}},
  };
  std::vector<double> frame_rates_hz = {30.0, 60.0, 120.0};  // discrete, any order
  bool capture = true;           // false: a UVC metadata node (no V4L2_CAP_VIDEO_CAPTURE)
  bool exposure_control = true;  // offers V4L2_CID_EXPOSURE_AUTO / _ABSOLUTE (100 us units)
  int exposure_min = 3;          // V4L2_CID_EXPOSURE_ABSOLUTE range, 100 us units
  int exposure_max = 2047;
};

class FakeV4l2 final : public V4l2Syscalls {
 public:
  void AddCamera(FakeV4l2CameraSpec spec);

  // Test hooks.
  void DropFrames(const std::string& path, int count);  // sensor frames lost: sequence jumps
  void MarkNextFrameError(const std::string& path);     // V4L2_BUF_FLAG_ERROR on the next frame
  void Unplug(const std::string& path);                 // ENODEV from now on
  int open_fds() const;
  int mapped_buffers(const std::string& path) const;
  // Current V4L2_CID_EXPOSURE_AUTO and V4L2_CID_EXPOSURE_ABSOLUTE values.
  std::pair<int, int> exposure(const std::string& path) const;
  uint64_t frames_produced(const std::string& path) const;

  int Open(const std::string& path, int flags) override;
  int Close(int fd) override;
  int Ioctl(int fd, unsigned long request, void* arg) override;
  void* Mmap(size_t length, int prot, int flags, int fd, off_t offset) override;
  int Munmap(void* address, size_t length) override;
  int Poll(pollfd* fds, nfds_t count, int timeout_ms) override;
  std::vector<std::string> ListDevices() override;

 private:
  using Clock = std::chrono::steady_clock;
  enum class BufferState { kDequeued, kQueued, kDone };
  struct Buffer {
    std::vector<uint8_t> memory;
    BufferState state = BufferState::kDequeued;
    int mappings = 0;
    v4l2_buffer info{};  // sequence, timestamp, bytesused, flags of the last frame
  };
  struct Device {
    FakeV4l2CameraSpec spec;
    v4l2_pix_format format{};
    double rate_hz = 30.0;
    int exposure_auto = 3;        // V4L2_EXPOSURE_APERTURE_PRIORITY, the UVC default
    int exposure_absolute = 156;  // 15.6 ms
    std::vector<Buffer> buffers;
    int owner_fd = -1;  // the fd whose REQBUFS allocated the buffers
    std::deque<int> queued;
    std::deque<int> done;
    bool streaming = false;
    bool unplugged = false;
    bool next_error = false;
    uint32_t sequence = 0;
    uint64_t produced = 0;
    Clock::time_point next_frame;
  };
  struct OpenFile {
    std::string path;
    bool nonblocking = false;
  };

  Device* DeviceOf(int fd);
  void Adjust(const Device& device, v4l2_pix_format& format) const;
  void Advance(Device& device, Clock::time_point now);
  void Produce(Device& device, Buffer& buffer, Clock::time_point when);
  int IoctlLocked(std::unique_lock<std::mutex>& lock, int fd, Device& device, unsigned long request,
                  void* arg);
  int BufferIoctl(std::unique_lock<std::mutex>& lock, int fd, Device& device, unsigned long request,
                  v4l2_buffer& buffer);
  int ReqBufs(int fd, Device& device, v4l2_requestbuffers& request);
  int FormatIoctl(Device& device, unsigned long request, void* arg);
  int ControlIoctl(Device& device, unsigned long request, void* arg);

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, Device> devices_;
  std::map<int, OpenFile> files_;
  int next_fd_ = 100;
};

}  // namespace footscan
