// V4l2Device's streaming half: buffer allocation and mapping, the acquisition thread, and
// the translation of dequeued V4L2 buffers into Frames (sequence gaps, timestamps, errors).
#include "core/logging.h"
#include "drivers/v4l2/v4l2_device.h"
#include "drivers/v4l2/v4l2_formats.h"

#include <errno.h>
#include <fmt/format.h>
#include <sys/mman.h>

#include <chrono>

namespace footscan::v4l2 {
namespace {

constexpr int kPollTimeoutMs = 100;

int64_t MonotonicNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

Status V4l2Device::MapBuffers() {
  v4l2_requestbuffers request{};
  request.count = static_cast<uint32_t>(device_buffers_);
  request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  request.memory = V4L2_MEMORY_MMAP;
  if (sys_->Ioctl(fd_, VIDIOC_REQBUFS, &request) < 0) return Errno("VIDIOC_REQBUFS");
  if (request.count < 2) {
    return Status(StatusCode::kResourceExhausted,
                  fmt::format("{}: the driver granted {} buffers, at least 2 are needed", info_.uri,
                              request.count));
  }
  for (uint32_t i = 0; i < request.count; ++i) {
    v4l2_buffer buffer{};
    buffer.index = i;
    buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buffer.memory = V4L2_MEMORY_MMAP;
    if (sys_->Ioctl(fd_, VIDIOC_QUERYBUF, &buffer) < 0) return Errno("VIDIOC_QUERYBUF");
    void* address =
        sys_->Mmap(buffer.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, buffer.m.offset);
    if (address == MAP_FAILED) return Errno("mmap");
    mappings_.push_back({address, buffer.length});
    if (sys_->Ioctl(fd_, VIDIOC_QBUF, &buffer) < 0) return Errno("VIDIOC_QBUF");
  }
  return Status::Ok();
}

void V4l2Device::UnmapBuffers() {
  for (const Mapping& m : mappings_) sys_->Munmap(m.address, m.length);
  const bool had_buffers = !mappings_.empty();
  mappings_.clear();
  if (!had_buffers || disconnected_) return;
  v4l2_requestbuffers request{};
  request.count = 0;
  request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  request.memory = V4L2_MEMORY_MMAP;
  if (sys_->Ioctl(fd_, VIDIOC_REQBUFS, &request) < 0) {
    FOOTSCAN_LOG_WARN("drivers", "{}", Errno("VIDIOC_REQBUFS(0)").ToString());
  }
}

Status V4l2Device::Start(std::shared_ptr<BufferPool> pool, FrameSink& sink) {
  if (!configured_)
    return Status(StatusCode::kFailedPrecondition, info_.uri + ": Start before Configure");
  if (Status s = MapBuffers(); !s.ok()) {
    UnmapBuffers();
    return s;
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (sys_->Ioctl(fd_, VIDIOC_STREAMON, &type) < 0) {
    Status s = Errno("VIDIOC_STREAMON");
    UnmapBuffers();
    return s;
  }
  streaming_ = true;
  pool_ = std::move(pool);
  sink_ = &sink;
  stop_ = false;
  have_sequence_ = false;
  delivered_ = 0;
  thread_ = std::thread([this] { AcquisitionLoop(); });
  return Status::Ok();
}

Status V4l2Device::Stop() {
  if (!streaming_) return Status::Ok();
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  streaming_ = false;
  Status result;
  if (!disconnected_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (sys_->Ioctl(fd_, VIDIOC_STREAMOFF, &type) < 0) result = Errno("VIDIOC_STREAMOFF");
  }
  UnmapBuffers();
  sink_ = nullptr;
  pool_.reset();
  return result;
}

void V4l2Device::AcquisitionLoop() {
  while (!stop_) {
    pollfd fds{fd_, POLLIN, 0};
    const int r = sys_->Poll(&fds, 1, kPollTimeoutMs);
    if (stop_) break;
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return Disconnect(Errno("poll"));
    if (r == 0) continue;
    if (!DeliverOne()) return;
  }
}

bool V4l2Device::DeliverOne() {
  v4l2_buffer buffer{};
  buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buffer.memory = V4L2_MEMORY_MMAP;
  if (sys_->Ioctl(fd_, VIDIOC_DQBUF, &buffer) < 0) {
    if (errno == EAGAIN) return true;
    Disconnect(Errno("VIDIOC_DQBUF"));
    return false;
  }
  const int64_t host_ns = MonotonicNowNs();
  if (have_sequence_ && buffer.sequence > last_sequence_ + 1) {
    for (uint32_t i = last_sequence_ + 1; i < buffer.sequence; ++i) sink_->OnFrameDropped(false);
  }
  have_sequence_ = true;
  last_sequence_ = buffer.sequence;

  std::optional<size_t> slot = pool_->Acquire();
  if (!slot) {
    sink_->OnFrameDropped(true);
  } else {
    FrameMetadata meta;
    meta.camera_uri = info_.uri;
    meta.camera_id = config_.camera_id;
    meta.sequence = delivered_++;
    meta.device_frame_id = buffer.sequence;
    const bool monotonic =
        (buffer.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
    meta.timestamp_clock = monotonic ? TimestampClock::kHostMonotonic : TimestampClock::kNone;
    meta.device_timestamp_ns = monotonic ? int64_t(buffer.timestamp.tv_sec) * 1'000'000'000 +
                                               int64_t(buffer.timestamp.tv_usec) * 1000
                                         : 0;
    meta.host_timestamp_ns = host_ns;
    meta.exposure_s = config_.exposure_s;
    meta.gain_db = config_.gain_db;
    meta.pixel_format = config_.pixel_format;
    meta.width = static_cast<int>(format_.width);
    meta.height = static_cast<int>(format_.height);
    const int bpp = PixelFormatBytesPerPixel(config_.pixel_format);
    meta.stride_bytes = static_cast<size_t>(meta.width) * (bpp > 0 ? bpp : 0);
    SourceFrame source;
    source.fourcc = format_.pixelformat;
    source.width = meta.width;
    source.height = meta.height;
    source.bytes_per_line = format_.bytesperline;
    const size_t used = std::min<size_t>(buffer.bytesused, mappings_.at(buffer.index).length);
    source.bytes = {static_cast<const uint8_t*>(mappings_.at(buffer.index).address), used};
    Expected<size_t> written =
        ConvertFrame(source, config_.pixel_format, pool_->data(*slot), pool_->buffer_bytes());
    meta.bytes_used = written ? *written : 0;
    meta.status = (written && !(buffer.flags & V4L2_BUF_FLAG_ERROR)) ? FrameStatus::kComplete
                                                                     : FrameStatus::kError;
    if (!written) {
      FOOTSCAN_LOG_WARN("drivers", "{}: frame {}: {}", info_.uri, buffer.sequence,
                        written.status().message());
    }
    sink_->OnFrame(Frame(pool_, *slot, std::move(meta)));
  }
  if (sys_->Ioctl(fd_, VIDIOC_QBUF, &buffer) < 0) {
    Disconnect(Errno("VIDIOC_QBUF"));
    return false;
  }
  return true;
}

void V4l2Device::Disconnect(Status reason) {
  if (stop_ && reason.code() != StatusCode::kUnavailable) return;  // stopping, not lost
  disconnected_ = true;
  FOOTSCAN_LOG_WARN("drivers", "{}", reason.ToString());
  sink_->OnDisconnected(Status(StatusCode::kUnavailable, reason.message()));
}

}  // namespace footscan::v4l2
