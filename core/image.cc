#include "core/image.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstring>

#include "core/error.h"

namespace footscan {

namespace {
int CvType(const ImageFormat& format) {
  const int depth = format.sample == SampleType::kU8 ? CV_8U : CV_16U;
  return CV_MAKETYPE(depth, format.channels);
}
}  // namespace

ImageView::ImageView(const ImageFormat& format, uint8_t* data, size_t stride_bytes)
    : format_(format), data_(data), stride_(stride_bytes == 0 ? format.MinStride() : stride_bytes) {
  if (format.width < 0 || format.height < 0 || (format.channels != 1 && format.channels != 3)) {
    throw InvalidArgument("ImageView: width and height must be >= 0 and channels 1 or 3");
  }
  if (stride_ < format.MinStride()) {
    throw InvalidArgument("ImageView: stride " + std::to_string(stride_) +
                          " bytes is shorter than a row (" + std::to_string(format.MinStride()) +
                          " bytes)");
  }
}

size_t ImageView::SizeBytes() const {
  if (format_.height == 0) return 0;
  return stride_ * static_cast<size_t>(format_.height - 1) + format_.MinStride();
}

Image::Image(const ImageFormat& format, size_t stride_bytes) {
  const size_t stride = stride_bytes == 0 ? format.MinStride() : stride_bytes;
  storage_ = std::make_shared<std::vector<uint8_t>>(stride * static_cast<size_t>(format.height));
  view_ = ImageView(format, storage_->data(), stride);
}

Image Image::CopyOf(const ImageView& view) {
  Image image(view.format());
  for (int y = 0; y < view.height(); ++y) {
    std::memcpy(image.Row(y), view.Row(y), view.format().MinStride());
  }
  return image;
}

cv::Mat ToCvMat(const ImageView& view) {
  if (view.empty()) return cv::Mat();
  return cv::Mat(view.height(), view.width(), CvType(view.format()), view.data(), view.stride());
}

ImageView ViewOfCvMat(const cv::Mat& mat) {
  ImageFormat format;
  format.width = mat.cols;
  format.height = mat.rows;
  format.channels = mat.channels();
  switch (mat.depth()) {
    case CV_8U: format.sample = SampleType::kU8; break;
    case CV_16U: format.sample = SampleType::kU16; break;
    default: throw InvalidArgument("ViewOfCvMat: only 8- and 16-bit unsigned images are supported");
  }
  if (mat.dims != 2 || (format.channels != 1 && format.channels != 3)) {
    throw InvalidArgument("ViewOfCvMat: expected a 2-D matrix with 1 or 3 channels");
  }
  return ImageView(format, mat.data, mat.step[0]);
}

Image ReadImage(const std::filesystem::path& path) {
  cv::Mat mat = cv::imread(path.string(), cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  if (mat.empty()) {
    throw IoError("cannot read image " + path.string() +
                  ": missing, unreadable or not a PNG/TIFF/JPEG/PGM file");
  }
  if (mat.depth() != CV_8U && mat.depth() != CV_16U) mat.convertTo(mat, CV_16U);
  if (mat.channels() == 4) cv::cvtColor(mat, mat, cv::COLOR_BGRA2BGR);
  return Image::CopyOf(ViewOfCvMat(mat));
}

void WriteImage(const std::filesystem::path& path, const ImageView& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), ToCvMat(image));
  } catch (const cv::Exception& e) {
    throw IoError("cannot write image " + path.string() + ": " + e.what());
  }
  if (!ok) throw IoError("cannot write image " + path.string() + ": unsupported extension or I/O error");
}

}  // namespace footscan
