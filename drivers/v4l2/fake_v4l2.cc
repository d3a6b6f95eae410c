#include "drivers/v4l2/fake_v4l2.h"

#include <errno.h>
#include <fcntl.h>
#include <opencv2/imgcodecs.hpp>
#include <sys/mman.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace footscan {
namespace {

constexpr size_t kPage = 4096;
constexpr uint32_t kMinBuffers = 2;
constexpr uint32_t kMaxBuffers = 32;

int Fail(int error) {
  errno = error;
  return -1;
}

void CopyString(uint8_t* out, size_t size, const std::string& value) {
  std::memset(out, 0, size);
  std::memcpy(out, value.data(), std::min(size - 1, value.size()));
}

size_t SizeImage(uint32_t fourcc, int width, int height) {
  if (fourcc == V4L2_PIX_FMT_YUYV || fourcc == V4L2_PIX_FMT_MJPEG) {
    return static_cast<size_t>(width) * height * 2;  // MJPG: the UVC worst-case frame size
  }
  return static_cast<size_t>(width) * height;
}

}  // namespace

void FakeV4l2::AddCamera(FakeV4l2CameraSpec spec) {
  std::lock_guard lock(mutex_);
  Device device;
  device.spec = std::move(spec);
  if (!device.spec.formats.empty()) {
    device.format.pixelformat = device.spec.formats[0].fourcc;
    device.format.width = device.spec.formats[0].sizes.at(0).first;
    device.format.height = device.spec.formats[0].sizes.at(0).second;
  }
  Adjust(device, device.format);
  device.rate_hz = device.spec.frame_rates_hz.empty() ? 30.0 : device.spec.frame_rates_hz[0];
  const std::string path = device.spec.path;
  devices_[path] = std::move(device);
}

void FakeV4l2::DropFrames(const std::string& path, int count) {
  std::lock_guard lock(mutex_);
  devices_.at(path).sequence += count;
}

void FakeV4l2::MarkNextFrameError(const std::string& path) {
  std::lock_guard lock(mutex_);
  devices_.at(path).next_error = true;
}

void FakeV4l2::Unplug(const std::string& path) {
  std::lock_guard lock(mutex_);
  devices_.at(path).unplugged = true;
  changed_.notify_all();
}

int FakeV4l2::open_fds() const {
  std::lock_guard lock(mutex_);
  return static_cast<int>(files_.size());
}

int FakeV4l2::mapped_buffers(const std::string& path) const {
  std::lock_guard lock(mutex_);
  int n = 0;
  for (const Buffer& b : devices_.at(path).buffers) n += b.mappings > 0 ? 1 : 0;
  return n;
}

std::pair<int, int> FakeV4l2::exposure(const std::string& path) const {
  std::lock_guard lock(mutex_);
  const Device& device = devices_.at(path);
  return {device.exposure_auto, device.exposure_absolute};
}

uint64_t FakeV4l2::frames_produced(const std::string& path) const {
  std::lock_guard lock(mutex_);
  return devices_.at(path).produced;
}

std::vector<std::string> FakeV4l2::ListDevices() {
  std::lock_guard lock(mutex_);
  std::vector<std::string> paths;
  for (const auto& [path, device] : devices_) {
    if (!device.unplugged) paths.push_back(path);
  }
  return paths;
}

int FakeV4l2::Open(const std::string& path, int flags) {
  std::lock_guard lock(mutex_);
  auto it = devices_.find(path);
  if (it == devices_.end() || it->second.unplugged) return Fail(ENOENT);
  if ((flags & O_ACCMODE) != O_RDWR) return Fail(EACCES);  // capture needs read-write
  const int fd = next_fd_++;
  files_[fd] = OpenFile{path, (flags & O_NONBLOCK) != 0};
  return fd;
}

int FakeV4l2::Close(int fd) {
  std::lock_guard lock(mutex_);
  auto it = files_.find(fd);
  if (it == files_.end()) return Fail(EBADF);
  Device& device = devices_.at(it->second.path);
  if (device.owner_fd == fd) {  // closing the owner releases the queue (mappings survive)
    device.streaming = false;
    device.queued.clear();
    device.done.clear();
    device.owner_fd = -1;
    for (Buffer& b : device.buffers) b.state = BufferState::kDequeued;
    std::erase_if(device.buffers, [](const Buffer& b) { return b.mappings == 0; });
  }
  files_.erase(it);
  changed_.notify_all();
  return 0;
}

FakeV4l2::Device* FakeV4l2::DeviceOf(int fd) {
  auto it = files_.find(fd);
  return it == files_.end() ? nullptr : &devices_.at(it->second.path);
}

void FakeV4l2::Adjust(const Device& device, v4l2_pix_format& format) const {
  const FakeV4l2Format* match = &device.spec.formats.at(0);
  for (const FakeV4l2Format& f : device.spec.formats) {
    if (f.fourcc == format.pixelformat) match = &f;
  }
  auto distance = [&](const std::pair<int, int>& s) {
    return std::abs(s.first - static_cast<int>(format.width)) +
           std::abs(s.second - static_cast<int>(format.height));
  };
  const auto size = *std::min_element(match->sizes.begin(), match->sizes.end(),
                                      [&](auto& a, auto& b) { return distance(a) < distance(b); });
  format.pixelformat = match->fourcc;
  format.width = size.first;
  format.height = size.second;
  format.field = V4L2_FIELD_NONE;
  format.bytesperline = match->fourcc == V4L2_PIX_FMT_MJPEG  ? 0
                        : match->fourcc == V4L2_PIX_FMT_YUYV ? size.first * 2
                                                             : size.first;
  format.sizeimage = static_cast<uint32_t>(SizeImage(match->fourcc, size.first, size.second));
  format.colorspace = V4L2_COLORSPACE_SRGB;
}

int FakeV4l2::Ioctl(int fd, unsigned long request, void* arg) {
  std::unique_lock lock(mutex_);
  Device* device = DeviceOf(fd);
  if (device == nullptr) return Fail(EBADF);
  if (device->unplugged) return Fail(ENODEV);
  if (arg == nullptr) return Fail(EFAULT);
  return IoctlLocked(lock, fd, *device, request, arg);
}

int FakeV4l2::IoctlLocked(std::unique_lock<std::mutex>& lock, int fd, Device& device,
                          unsigned long request, void* arg) {
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto& cap = *static_cast<v4l2_capability*>(arg);
      std::memset(&cap, 0, sizeof(cap));
      CopyString(cap.driver, sizeof(cap.driver), device.spec.driver);
      CopyString(cap.card, sizeof(cap.card), device.spec.card);
      CopyString(cap.bus_info, sizeof(cap.bus_info), device.spec.bus_info);
      cap.version = 0x060100;
      cap.device_caps = device.spec.capture ? V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING
                                            : V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
      cap.capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING |
                         V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    case VIDIOC_REQBUFS:
      return ReqBufs(fd, device, *static_cast<v4l2_requestbuffers*>(arg));
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF:
    case VIDIOC_DQBUF:
      return BufferIoctl(lock, fd, device, request, *static_cast<v4l2_buffer*>(arg));
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: {
      if (*static_cast<int*>(arg) != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
      if (device.owner_fd != fd) return Fail(device.owner_fd < 0 ? EINVAL : EBUSY);
      if (request == VIDIOC_STREAMON) {
        if (device.buffers.empty()) return Fail(EINVAL);
        if (!device.streaming) {
          device.streaming = true;
          device.sequence = 0;
          device.next_frame =
              Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(1.0 / device.rate_hz));
        }
      } else {
        device.streaming = false;
        device.queued.clear();
        device.done.clear();
        for (Buffer& b : device.buffers) b.state = BufferState::kDequeued;
      }
      changed_.notify_all();
      return 0;
    }
    default:
      return FormatIoctl(device, request, arg);
  }
}

int FakeV4l2::FormatIoctl(Device& device, unsigned long request, void* arg) {
  switch (request) {
    case VIDIOC_ENUM_FMT: {
      auto& desc = *static_cast<v4l2_fmtdesc*>(arg);
      if (desc.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !device.spec.capture ||
          desc.index >= device.spec.formats.size()) {
        return Fail(EINVAL);
      }
      const uint32_t fourcc = device.spec.formats[desc.index].fourcc;
      desc.pixelformat = fourcc;
      desc.flags = fourcc == V4L2_PIX_FMT_MJPEG ? V4L2_FMT_FLAG_COMPRESSED : 0;
      CopyString(desc.description, sizeof(desc.description),
                 fourcc == V4L2_PIX_FMT_MJPEG  ? "Motion-JPEG"
                 : fourcc == V4L2_PIX_FMT_YUYV ? "YUYV 4:2:2"
                                               : "8-bit Greyscale");
      return 0;
    }
    case VIDIOC_ENUM_FRAMESIZES: {
      auto& size = *static_cast<v4l2_frmsizeenum*>(arg);
      for (const FakeV4l2Format& f : device.spec.formats) {
        if (f.fourcc != size.pixel_format || size.index >= f.sizes.size()) continue;
        size.type = V4L2_FRMSIZE_TYPE_DISCRETE;
        size.discrete.width = f.sizes[size.index].first;
        size.discrete.height = f.sizes[size.index].second;
        return 0;
      }
      return Fail(EINVAL);
    }
    case VIDIOC_ENUM_FRAMEINTERVALS: {
      auto& interval = *static_cast<v4l2_frmivalenum*>(arg);
      v4l2_pix_format probe{};
      probe.pixelformat = interval.pixel_format;
      probe.width = interval.width;
      probe.height = interval.height;
      Adjust(device, probe);
      if (probe.pixelformat != interval.pixel_format || probe.width != interval.width ||
          probe.height != interval.height || interval.index >= device.spec.frame_rates_hz.size()) {
        return Fail(EINVAL);
      }
      interval.type = V4L2_FRMIVAL_TYPE_DISCRETE;
      interval.discrete.numerator = 1000;
      interval.discrete.denominator =
          static_cast<uint32_t>(std::lround(device.spec.frame_rates_hz[interval.index] * 1000));
      return 0;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT: {
      auto& format = *static_cast<v4l2_format*>(arg);
      if (format.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !device.spec.capture) return Fail(EINVAL);
      if (request == VIDIOC_G_FMT) {
        format.fmt.pix = device.format;
        return 0;
      }
      if (request == VIDIOC_S_FMT && !device.buffers.empty()) return Fail(EBUSY);
      Adjust(device, format.fmt.pix);
      if (request == VIDIOC_S_FMT) device.format = format.fmt.pix;
      return 0;
    }
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM: {
      auto& parm = *static_cast<v4l2_streamparm*>(arg);
      if (parm.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
      v4l2_fract& tpf = parm.parm.capture.timeperframe;
      if (request == VIDIOC_S_PARM) {
        if (device.streaming) return Fail(EBUSY);
        const double wanted = tpf.numerator > 0 ? double(tpf.denominator) / tpf.numerator : 0.0;
        device.rate_hz = *std::min_element(
            device.spec.frame_rates_hz.begin(), device.spec.frame_rates_hz.end(),
            [&](double a, double b) { return std::abs(a - wanted) < std::abs(b - wanted); });
      }
      parm.parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
      tpf.numerator = 1000;
      tpf.denominator = static_cast<uint32_t>(std::lround(device.rate_hz * 1000));
      return 0;
    }
    case VIDIOC_QUERYCTRL:
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL:
      return ControlIoctl(device, request, arg);
    default:
      return Fail(ENOTTY);
  }
}

int FakeV4l2::ControlIoctl(Device& device, unsigned long request, void* arg) {
  if (!device.spec.exposure_control) return Fail(EINVAL);
  if (request == VIDIOC_QUERYCTRL) {
    auto& query = *static_cast<v4l2_queryctrl*>(arg);
    const uint32_t id = query.id;
    std::memset(&query, 0, sizeof(query));
    query.id = id;
    if (id == V4L2_CID_EXPOSURE_AUTO) {
      query.type = V4L2_CTRL_TYPE_MENU;
      CopyString(query.name, sizeof(query.name), "Auto Exposure");
      query.minimum = 0;
      query.maximum = 3;
      query.step = 1;
      query.default_value = 3;
    } else if (id == V4L2_CID_EXPOSURE_ABSOLUTE) {
      query.type = V4L2_CTRL_TYPE_INTEGER;
      CopyString(query.name, sizeof(query.name), "Exposure Time, Absolute");
      query.minimum = device.spec.exposure_min;
      query.maximum = device.spec.exposure_max;
      query.step = 1;
      query.default_value = 156;
    } else {
      return Fail(EINVAL);
    }
    return 0;
  }
  auto& control = *static_cast<v4l2_control*>(arg);
  int* value = control.id == V4L2_CID_EXPOSURE_AUTO       ? &device.exposure_auto
               : control.id == V4L2_CID_EXPOSURE_ABSOLUTE ? &device.exposure_absolute
                                                          : nullptr;
  if (value == nullptr) return Fail(EINVAL);
  if (request == VIDIOC_G_CTRL) {
    control.value = *value;
    return 0;
  }
  if (control.id == V4L2_CID_EXPOSURE_AUTO && (control.value < 0 || control.value > 3)) {
    return Fail(ERANGE);
  }
  if (control.id == V4L2_CID_EXPOSURE_ABSOLUTE) {
    control.value = std::clamp(control.value, device.spec.exposure_min, device.spec.exposure_max);
  }
  *value = control.value;
  return 0;
}

int FakeV4l2::ReqBufs(int fd, Device& device, v4l2_requestbuffers& request) {
  if (request.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || request.memory != V4L2_MEMORY_MMAP) {
    return Fail(EINVAL);
  }
  if (device.owner_fd >= 0 && device.owner_fd != fd) return Fail(EBUSY);
  if (device.streaming) return Fail(EBUSY);
  for (const Buffer& b : device.buffers) {
    if (b.mappings > 0) return Fail(EBUSY);  // videobuf2: "memory in use"
  }
  device.buffers.clear();
  device.queued.clear();
  device.done.clear();
  if (request.count == 0) {
    device.owner_fd = -1;
    return 0;
  }
  request.count = std::clamp(request.count, kMinBuffers, kMaxBuffers);
  const size_t length = (device.format.sizeimage + kPage - 1) / kPage * kPage;
  device.buffers.resize(request.count);
  for (uint32_t i = 0; i < request.count; ++i) {
    Buffer& b = device.buffers[i];
    b.memory.assign(length, 0);
    b.info.index = i;
    b.info.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.info.memory = V4L2_MEMORY_MMAP;
    b.info.length = static_cast<uint32_t>(length);
    b.info.m.offset = static_cast<uint32_t>(i * length);
  }
  device.owner_fd = fd;
  return 0;
}

int FakeV4l2::BufferIoctl(std::unique_lock<std::mutex>& lock, int fd, Device& device,
                          unsigned long request, v4l2_buffer& buffer) {
  if (buffer.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
  if (request != VIDIOC_QUERYBUF && device.owner_fd >= 0 && device.owner_fd != fd) {
    return Fail(EBUSY);  // videobuf2: another fd owns the queue
  }
  if (request == VIDIOC_DQBUF) {
    if (buffer.memory != V4L2_MEMORY_MMAP || !device.streaming) return Fail(EINVAL);
    const bool nonblocking = files_.at(fd).nonblocking;
    const auto give_up = Clock::now() + std::chrono::seconds(5);
    while (true) {
      Advance(device, Clock::now());
      if (!device.done.empty()) break;
      if (nonblocking) return Fail(EAGAIN);
      if (Clock::now() > give_up) return Fail(EIO);
      changed_.wait_until(lock, std::min(device.next_frame, give_up));
      if (device.unplugged) return Fail(ENODEV);
      if (!device.streaming) return Fail(EINVAL);
    }
    Buffer& b = device.buffers[device.done.front()];
    device.done.pop_front();
    b.state = BufferState::kDequeued;
    buffer = b.info;
    buffer.flags &= ~(V4L2_BUF_FLAG_QUEUED | V4L2_BUF_FLAG_DONE);
    return 0;
  }
  if (buffer.index >= device.buffers.size()) return Fail(EINVAL);
  Buffer& b = device.buffers[buffer.index];
  if (request == VIDIOC_QUERYBUF) {
    buffer = b.info;
    buffer.flags = (b.info.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) |
                   (b.state == BufferState::kQueued ? V4L2_BUF_FLAG_QUEUED : 0) |
                   (b.state == BufferState::kDone ? V4L2_BUF_FLAG_DONE : 0) |
                   (b.mappings > 0 ? V4L2_BUF_FLAG_MAPPED : 0);
    return 0;
  }
  // VIDIOC_QBUF
  if (buffer.memory != V4L2_MEMORY_MMAP) return Fail(EINVAL);
  if (b.state != BufferState::kDequeued) return Fail(EINVAL);  // queued twice
  b.state = BufferState::kQueued;
  device.queued.push_back(static_cast<int>(buffer.index));
  buffer.flags |= V4L2_BUF_FLAG_QUEUED;
  return 0;
}

void FakeV4l2::Advance(Device& device, Clock::time_point now) {
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / device.rate_hz));
  while (device.streaming && now >= device.next_frame) {
    if (!device.queued.empty()) {
      Buffer& b = device.buffers[device.queued.front()];
      device.queued.pop_front();
      Produce(device, b, device.next_frame);
      b.state = BufferState::kDone;
      device.done.push_back(static_cast<int>(b.info.index));
    }
    ++device.sequence;  // counts frames without a buffer too: drops show as gaps
    device.next_frame += period;
  }
}

void FakeV4l2::Produce(Device& device, Buffer& buffer, Clock::time_point when) {
  const int w = static_cast<int>(device.format.width);
  const int h = static_cast<int>(device.format.height);
  const uint32_t seq = device.sequence;
  auto pattern = [&](int x, int y) { return static_cast<uint8_t>((x + 2 * y + 3 * seq) & 0xFF); };
  size_t used = 0;
  if (device.format.pixelformat == V4L2_PIX_FMT_MJPEG) {
    cv::Mat grey(h, w, CV_8UC1);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) grey.at<uint8_t>(y, x) = pattern(x, y);
    }
    std::vector<uint8_t> jpeg;
    cv::imencode(".jpg", grey, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95});
    used = std::min(jpeg.size(), buffer.memory.size());
    std::memcpy(buffer.memory.data(), jpeg.data(), used);
  } else {
    const bool yuyv = device.format.pixelformat == V4L2_PIX_FMT_YUYV;
    uint8_t* out = buffer.memory.data();
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        if (yuyv) {
          *out++ = pattern(x, y);
          *out++ = 128;  // U or V: no colour
        } else {
          *out++ = pattern(x, y);
        }
      }
    }
    used = device.format.sizeimage;
  }
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(when.time_since_epoch());
  buffer.info.sequence = seq;
  buffer.info.timestamp.tv_sec = ns.count() / 1'000'000'000;
  buffer.info.timestamp.tv_usec = (ns.count() % 1'000'000'000) / 1000;
  buffer.info.bytesused = static_cast<uint32_t>(used);
  buffer.info.field = V4L2_FIELD_NONE;
  buffer.info.flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE |
                      (device.next_error ? V4L2_BUF_FLAG_ERROR : 0);
  device.next_error = false;
  ++device.produced;
}

void* FakeV4l2::Mmap(size_t length, int prot, int flags, int fd, off_t offset) {
  std::lock_guard lock(mutex_);
  Device* device = DeviceOf(fd);
  if (device == nullptr) return errno = EBADF, MAP_FAILED;
  if (device->unplugged) return errno = ENODEV, MAP_FAILED;
  if ((flags & MAP_SHARED) == 0 || (prot & PROT_READ) == 0) return errno = EINVAL, MAP_FAILED;
  for (Buffer& b : device->buffers) {
    if (b.info.m.offset == static_cast<uint32_t>(offset) && length <= b.memory.size()) {
      ++b.mappings;
      return b.memory.data();
    }
  }
  return errno = EINVAL, MAP_FAILED;
}

int FakeV4l2::Munmap(void* address, size_t) {
  std::lock_guard lock(mutex_);
  for (auto& [path, device] : devices_) {
    for (Buffer& b : device.buffers) {
      if (b.memory.data() == address && b.mappings > 0) {
        --b.mappings;
        if (device.owner_fd < 0 && b.mappings == 0) b.memory.clear();
        return 0;
      }
    }
  }
  return Fail(EINVAL);
}

int FakeV4l2::Poll(pollfd* fds, nfds_t count, int timeout_ms) {
  std::unique_lock lock(mutex_);
  const auto deadline = Clock::now() + std::chrono::milliseconds(std::max(timeout_ms, 0));
  while (true) {
    int ready = 0;
    auto wake = deadline;
    for (nfds_t i = 0; i < count; ++i) {
      fds[i].revents = 0;
      Device* device = DeviceOf(fds[i].fd);
      if (device == nullptr) {
        fds[i].revents = POLLNVAL;
      } else if (device->unplugged || !device->streaming) {
        fds[i].revents = POLLERR | (device->unplugged ? POLLHUP : 0);
      } else {
        Advance(*device, Clock::now());
        if (!device->done.empty()) fds[i].revents = fds[i].events & (POLLIN | POLLRDNORM);
        wake = std::min(wake, device->next_frame);
      }
      ready += fds[i].revents != 0 ? 1 : 0;
    }
    if (ready > 0 || Clock::now() >= deadline) return ready;
    changed_.wait_until(lock, wake);
  }
}

}  // namespace footscan
