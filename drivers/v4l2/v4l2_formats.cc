#include "drivers/v4l2/v4l2_formats.h"

#include <fmt/format.h>
#include <linux/videodev2.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>

namespace footscan::v4l2 {

std::string FourccName(uint32_t fourcc) {
  std::string name;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xFF);
    name.push_back(c >= 32 && c < 127 ? c : '?');
  }
  return name;
}

std::vector<uint32_t> SourcesFor(PixelFormat format) {
  switch (format) {
    case PixelFormat::kMono8:
      return {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
    case PixelFormat::kBgr8:
      return {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
    case PixelFormat::kYuyv:
      return {V4L2_PIX_FMT_YUYV};
    case PixelFormat::kMjpeg:
      return {V4L2_PIX_FMT_MJPEG};
    default:
      return {};
  }
}

std::vector<PixelFormat> DeliverableFormats(const std::vector<uint32_t>& fourccs) {
  std::vector<PixelFormat> out;
  for (PixelFormat f :
       {PixelFormat::kMono8, PixelFormat::kBgr8, PixelFormat::kYuyv, PixelFormat::kMjpeg}) {
    for (uint32_t source : SourcesFor(f)) {
      if (std::find(fourccs.begin(), fourccs.end(), source) != fourccs.end()) {
        out.push_back(f);
        break;
      }
    }
  }
  return out;
}

size_t DeliveredBytes(PixelFormat format, int width, int height, size_t device_sizeimage) {
  const size_t pixels = static_cast<size_t>(width) * height;
  switch (format) {
    case PixelFormat::kBgr8:
      return pixels * 3;
    case PixelFormat::kYuyv:
      return pixels * 2;
    case PixelFormat::kMjpeg:
      return device_sizeimage;
    default:
      return pixels;
  }
}

namespace {

Expected<size_t> CopyRows(const SourceFrame& source, size_t row_bytes, uint8_t* out,
                          size_t out_size) {
  const size_t stride = source.bytes_per_line > 0 ? source.bytes_per_line : row_bytes;
  const size_t needed = stride * (source.height - 1) + row_bytes;
  if (source.bytes.size() < needed || out_size < row_bytes * source.height) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{} frame of {} bytes, expected {}", FourccName(source.fourcc),
                              source.bytes.size(), needed));
  }
  for (int y = 0; y < source.height; ++y) {
    std::memcpy(out + y * row_bytes, source.bytes.data() + y * stride, row_bytes);
  }
  return row_bytes * source.height;
}

Expected<size_t> DecodeJpeg(const SourceFrame& source, bool colour, uint8_t* out, size_t out_size) {
  const cv::Mat encoded(1, static_cast<int>(source.bytes.size()), CV_8UC1,
                        const_cast<uint8_t*>(source.bytes.data()));
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(encoded, colour ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    decoded.release();
  }
  if (decoded.empty() || decoded.cols != source.width || decoded.rows != source.height) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("MJPEG frame of {} bytes does not decode to {}x{}",
                              source.bytes.size(), source.width, source.height));
  }
  const size_t bytes = decoded.total() * decoded.elemSize();
  if (bytes > out_size || !decoded.isContinuous()) {
    return Status(StatusCode::kInternal, "decoded MJPEG frame does not fit the buffer");
  }
  std::memcpy(out, decoded.data, bytes);
  return bytes;
}

}  // namespace

Expected<size_t> ConvertFrame(const SourceFrame& source, PixelFormat format, uint8_t* out,
                              size_t out_size) {
  const size_t w = static_cast<size_t>(source.width);
  const uint32_t in = source.fourcc;
  if (in == V4L2_PIX_FMT_GREY && format == PixelFormat::kMono8) {
    return CopyRows(source, w, out, out_size);
  }
  if (in == V4L2_PIX_FMT_YUYV && format == PixelFormat::kYuyv) {
    return CopyRows(source, 2 * w, out, out_size);
  }
  if (in == V4L2_PIX_FMT_YUYV && (format == PixelFormat::kMono8 || format == PixelFormat::kBgr8)) {
    const size_t stride = source.bytes_per_line > 0 ? source.bytes_per_line : 2 * w;
    if (source.bytes.size() < stride * source.height) {
      return Status(StatusCode::kDataLoss,
                    fmt::format("YUYV frame of {} bytes, expected {}", source.bytes.size(),
                                stride * source.height));
    }
    const cv::Mat yuyv(source.height, source.width, CV_8UC2,
                       const_cast<uint8_t*>(source.bytes.data()), stride);
    const bool grey = format == PixelFormat::kMono8;
    if (out_size < w * source.height * (grey ? 1 : 3)) {
      return Status(StatusCode::kInternal, "YUYV conversion does not fit the buffer");
    }
    cv::Mat dst(source.height, source.width, grey ? CV_8UC1 : CV_8UC3, out);
    cv::cvtColor(yuyv, dst, grey ? cv::COLOR_YUV2GRAY_YUYV : cv::COLOR_YUV2BGR_YUYV);
    return dst.total() * dst.elemSize();
  }
  if (in == V4L2_PIX_FMT_MJPEG && format == PixelFormat::kMjpeg) {
    if (source.bytes.size() > out_size) {
      return Status(StatusCode::kDataLoss, "MJPEG frame larger than the device's sizeimage");
    }
    std::memcpy(out, source.bytes.data(), source.bytes.size());
    return source.bytes.size();
  }
  if (in == V4L2_PIX_FMT_MJPEG && (format == PixelFormat::kMono8 || format == PixelFormat::kBgr8)) {
    return DecodeJpeg(source, format == PixelFormat::kBgr8, out, out_size);
  }
  return Status(StatusCode::kInvalidArgument, fmt::format("no conversion from V4L2 {} to {}",
                                                          FourccName(in), PixelFormatName(format)));
}

}  // namespace footscan::v4l2
