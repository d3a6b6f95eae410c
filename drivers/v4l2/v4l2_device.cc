#include "drivers/v4l2/v4l2_device.h"

#include "core/logging.h"
#include "drivers/v4l2/v4l2_formats.h"

#include <errno.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

namespace footscan::v4l2 {
namespace {

constexpr double kExposureUnitS = 100e-6;  // V4L2_CID_EXPOSURE_ABSOLUTE counts 100 us

std::string Text(const uint8_t* bytes, size_t size) {
  return std::string(reinterpret_cast<const char*>(bytes),
                     strnlen(reinterpret_cast<const char*>(bytes), size));
}

}  // namespace

Expected<std::unique_ptr<V4l2Device>> V4l2Device::Open(std::shared_ptr<V4l2Syscalls> sys,
                                                       const std::string& path,
                                                       int device_buffers) {
  const int fd = sys->Open(path, O_RDWR | O_NONBLOCK);
  if (fd < 0) {
    const int error = errno;
    return Status(error == ENOENT ? StatusCode::kNotFound : StatusCode::kUnavailable,
                  fmt::format("v4l2:{}: cannot open: {}{}", path, std::strerror(error),
                              error == EACCES ? " (add the user to the 'video' group)" : ""));
  }
  std::unique_ptr<V4l2Device> device(new V4l2Device(std::move(sys), path, fd, device_buffers));
  if (Status s = device->ReadCapabilities(); !s.ok()) return s;
  return device;
}

V4l2Device::V4l2Device(std::shared_ptr<V4l2Syscalls> sys, std::string path, int fd,
                       int device_buffers)
    : sys_(std::move(sys)), path_(std::move(path)), fd_(fd), device_buffers_(device_buffers) {}

V4l2Device::~V4l2Device() { Close(); }

Status V4l2Device::Errno(std::string_view call) const {
  const int error = errno;
  const StatusCode code = error == ENODEV      ? StatusCode::kUnavailable
                          : error == EBUSY     ? StatusCode::kFailedPrecondition
                          : error == EINVAL    ? StatusCode::kInvalidArgument
                          : error == ETIMEDOUT ? StatusCode::kTimeout
                                               : StatusCode::kIoError;
  return Status(code, fmt::format("v4l2:{}: {} failed: {}{}", path_, call, std::strerror(error),
                                  error == ENODEV ? " (the camera was unplugged)" : ""));
}

Status V4l2Device::ReadCapabilities() {
  v4l2_capability cap{};
  if (sys_->Ioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0) return Errno("VIDIOC_QUERYCAP");
  const uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
    return Status(StatusCode::kUnimplemented,
                  fmt::format("v4l2:{} is not a streaming video capture node (a UVC metadata "
                              "node?)",
                              path_));
  }
  std::vector<uint32_t> fourccs;
  for (uint32_t i = 0;; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (sys_->Ioctl(fd_, VIDIOC_ENUM_FMT, &desc) < 0) break;
    fourccs.push_back(desc.pixelformat);
    for (uint32_t j = 0;; ++j) {
      v4l2_frmsizeenum size{};
      size.index = j;
      size.pixel_format = desc.pixelformat;
      if (sys_->Ioctl(fd_, VIDIOC_ENUM_FRAMESIZES, &size) < 0) break;
      if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        sizes_[desc.pixelformat].emplace_back(size.discrete.width, size.discrete.height);
      } else {  // stepwise/continuous: offer the largest
        sizes_[desc.pixelformat].emplace_back(size.stepwise.max_width, size.stepwise.max_height);
        break;
      }
    }
  }
  v4l2_queryctrl exposure{};
  exposure.id = V4L2_CID_EXPOSURE_ABSOLUTE;
  if (sys_->Ioctl(fd_, VIDIOC_QUERYCTRL, &exposure) == 0 &&
      !(exposure.flags & V4L2_CTRL_FLAG_DISABLED)) {
    exposure_ = exposure;
  }
  const std::string driver = Text(cap.driver, sizeof(cap.driver));
  info_.uri = "v4l2:" + path_;
  info_.backend = "v4l2";
  info_.transport = driver == "uvcvideo" ? "UVC" : "V4L2 (" + driver + ")";
  info_.model = Text(cap.card, sizeof(cap.card));
  info_.address = Text(cap.bus_info, sizeof(cap.bus_info));
  info_.pixel_formats = DeliverableFormats(fourccs);
  info_.trigger_modes = {TriggerMode::kFreeRun};
  for (const auto& [fourcc, sizes] : sizes_) {
    for (const auto& [w, h] : sizes) {
      if (w * h > info_.sensor_width * info_.sensor_height) {
        info_.sensor_width = w;
        info_.sensor_height = h;
      }
    }
  }
  return Status::Ok();
}

uint32_t V4l2Device::ChooseFourcc(PixelFormat format) const {
  for (uint32_t fourcc : SourcesFor(format)) {
    if (sizes_.count(fourcc) && !sizes_.at(fourcc).empty()) return fourcc;
  }
  return 0;
}

std::vector<double> V4l2Device::FrameRates(uint32_t fourcc, int width, int height) const {
  std::vector<double> rates;
  for (uint32_t i = 0;; ++i) {
    v4l2_frmivalenum interval{};
    interval.index = i;
    interval.pixel_format = fourcc;
    interval.width = width;
    interval.height = height;
    if (sys_->Ioctl(fd_, VIDIOC_ENUM_FRAMEINTERVALS, &interval) < 0) break;
    const v4l2_fract& f =
        interval.type == V4L2_FRMIVAL_TYPE_DISCRETE ? interval.discrete : interval.stepwise.min;
    if (f.numerator > 0) rates.push_back(double(f.denominator) / f.numerator);
    if (interval.type != V4L2_FRMIVAL_TYPE_DISCRETE) break;
  }
  return rates;
}

ValidationResult V4l2Device::Validate(CameraConfiguration& config) const {
  ValidationResult result;
  auto adjust = [&](std::string text) {
    result.adjustments.push_back(std::move(text));
    if (result.status == ConfigurationStatus::kValid)
      result.status = ConfigurationStatus::kAdjusted;
  };
  const uint32_t fourcc = ChooseFourcc(config.pixel_format);
  if (fourcc == 0) {
    std::string offered;
    for (PixelFormat f : info_.pixel_formats)
      offered += std::string(offered.empty() ? "" : ", ") + std::string(PixelFormatName(f));
    result.problems.push_back(fmt::format("pixel_format {} is not offered by {} (offers {})",
                                          PixelFormatName(config.pixel_format), info_.uri,
                                          offered));
  }
  if (config.trigger_mode != TriggerMode::kFreeRun) {
    result.problems.push_back(
        fmt::format("trigger_mode {}: {} free-runs only (UVC has no "
                    "trigger input)",
                    TriggerModeName(config.trigger_mode), info_.uri));
  }
  if (!result.problems.empty()) {
    result.status = ConfigurationStatus::kInvalid;
    return result;
  }
  if (config.roi.x != 0 || config.roi.y != 0) {
    adjust(fmt::format("roi offset: ({}, {}) -> (0, 0) (V4L2 capture has no ROI offset)",
                       config.roi.x, config.roi.y));
    config.roi.x = config.roi.y = 0;
  }
  const auto& sizes = sizes_.at(fourcc);
  std::pair<int, int> best = sizes.front();
  if (config.roi.width == 0 || config.roi.height == 0) {
    for (const auto& s : sizes) {
      if (s.first * s.second > best.first * best.second) best = s;
    }
  } else {
    auto distance = [&](const std::pair<int, int>& s) {
      return std::abs(s.first - config.roi.width) + std::abs(s.second - config.roi.height);
    };
    for (const auto& s : sizes) {
      if (distance(s) < distance(best)) best = s;
    }
    if (best.first != config.roi.width || best.second != config.roi.height) {
      adjust(fmt::format("roi size: {}x{} -> {}x{} (nearest frame size of {} {})", config.roi.width,
                         config.roi.height, best.first, best.second, info_.uri,
                         FourccName(fourcc)));
    }
  }
  config.roi.width = best.first;
  config.roi.height = best.second;
  if (exposure_) {
    const int step = std::max(exposure_->step, 1);
    long units = std::lround(config.exposure_s / kExposureUnitS / step) * step;
    units = std::clamp<long>(units, exposure_->minimum, exposure_->maximum);
    const double exposure_s = units * kExposureUnitS;
    if (std::abs(exposure_s - config.exposure_s) > 1e-9) {
      adjust(fmt::format("exposure_s: {} -> {} (V4L2 exposure range {}..{} s, step {} s)",
                         config.exposure_s, exposure_s, exposure_->minimum * kExposureUnitS,
                         exposure_->maximum * kExposureUnitS, step * kExposureUnitS));
      config.exposure_s = exposure_s;
    }
  }
  const std::vector<double> rates = FrameRates(fourcc, best.first, best.second);
  if (!rates.empty()) {
    const double wanted = config.frame_rate_hz;
    const double nearest = *std::min_element(rates.begin(), rates.end(), [&](double a, double b) {
      return std::abs(a - wanted) < std::abs(b - wanted);
    });
    if (std::abs(nearest - wanted) > 1e-6 * wanted) {
      adjust(fmt::format("frame_rate_hz: {} -> {} (nearest frame interval)", wanted, nearest));
      config.frame_rate_hz = nearest;
    }
  }
  return result;
}

Status V4l2Device::Configure(const CameraConfiguration& config) {
  v4l2_format format{};
  format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  format.fmt.pix.pixelformat = ChooseFourcc(config.pixel_format);
  format.fmt.pix.width = config.roi.width;
  format.fmt.pix.height = config.roi.height;
  format.fmt.pix.field = V4L2_FIELD_NONE;
  if (sys_->Ioctl(fd_, VIDIOC_S_FMT, &format) < 0) return Errno("VIDIOC_S_FMT");
  if (format.fmt.pix.pixelformat != ChooseFourcc(config.pixel_format) ||
      static_cast<int>(format.fmt.pix.width) != config.roi.width ||
      static_cast<int>(format.fmt.pix.height) != config.roi.height) {
    return Status(
        StatusCode::kInternal,
        fmt::format("{}: the driver set {} {}x{} instead of the validated {} {}x{}", info_.uri,
                    FourccName(format.fmt.pix.pixelformat), format.fmt.pix.width,
                    format.fmt.pix.height, FourccName(ChooseFourcc(config.pixel_format)),
                    config.roi.width, config.roi.height));
  }
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  parm.parm.capture.timeperframe = {
      1000, static_cast<uint32_t>(std::lround(config.frame_rate_hz * 1000))};
  if (sys_->Ioctl(fd_, VIDIOC_S_PARM, &parm) < 0 && errno != ENOTTY) return Errno("VIDIOC_S_PARM");
  if (exposure_) {
    if (Status s = SetExposure(config.exposure_s); !s.ok()) return s;
  }
  format_ = format.fmt.pix;
  config_ = config;
  configured_ = true;
  return Status::Ok();
}

Status V4l2Device::SetExposure(double exposure_s) {
  v4l2_control manual{V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL};
  if (sys_->Ioctl(fd_, VIDIOC_S_CTRL, &manual) < 0 && errno != EINVAL) {
    return Errno("VIDIOC_S_CTRL(EXPOSURE_AUTO = manual)");
  }
  v4l2_control absolute{V4L2_CID_EXPOSURE_ABSOLUTE,
                        static_cast<int32_t>(std::lround(exposure_s / kExposureUnitS))};
  if (sys_->Ioctl(fd_, VIDIOC_S_CTRL, &absolute) < 0)
    return Errno("VIDIOC_S_CTRL(EXPOSURE_ABSOLUTE)");
  return Status::Ok();
}

size_t V4l2Device::PayloadBytes() const {
  return DeliveredBytes(config_.pixel_format, static_cast<int>(format_.width),
                        static_cast<int>(format_.height), format_.sizeimage);
}

Status V4l2Device::Trigger(pulse_id_t) {
  return Status(StatusCode::kUnimplemented, info_.uri + " has no software trigger (free-run only)");
}

void V4l2Device::Close() {
  if (fd_ < 0) return;
  (void)Stop();
  sys_->Close(fd_);
  fd_ = -1;
}

}  // namespace footscan::v4l2
