// Image types: 8- or 16-bit samples, 1 or 3 channels, row-major with a row stride in bytes.
// Pixel centres are at integer coordinates (OpenCV's convention): pixel (0, 0) covers
// [-0.5, 0.5] x [-0.5, 0.5]. ImageView does not own its pixels; Image does. Both convert to
// cv::Mat without copying (ToCvMat), so OpenCV algorithms run on footscan buffers in place.
#pragma once

#include <opencv2/core/mat.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

namespace footscan {

enum class SampleType : uint8_t { kU8 = 1, kU16 = 2 };

inline int BytesPerSample(SampleType type) { return static_cast<int>(type); }

struct ImageFormat {
  int width = 0;
  int height = 0;
  int channels = 1;  // 1 (mono) or 3 (BGR, OpenCV's order)
  SampleType sample = SampleType::kU8;

  int BytesPerPixel() const { return channels * BytesPerSample(sample); }
  size_t MinStride() const { return static_cast<size_t>(width) * BytesPerPixel(); }
  bool operator==(const ImageFormat&) const = default;
};

class ImageView {
 public:
  ImageView() = default;
  ImageView(const ImageFormat& format, uint8_t* data, size_t stride_bytes);

  const ImageFormat& format() const { return format_; }
  int width() const { return format_.width; }
  int height() const { return format_.height; }
  int channels() const { return format_.channels; }
  size_t stride() const { return stride_; }
  bool empty() const { return data_ == nullptr || format_.width == 0 || format_.height == 0; }

  uint8_t* data() const { return data_; }
  uint8_t* Row(int y) const { return data_ + static_cast<size_t>(y) * stride_; }
  template <typename T>
  T* RowAs(int y) const { return reinterpret_cast<T*>(Row(y)); }
  // Total bytes spanned (stride * (height - 1) + row bytes).
  size_t SizeBytes() const;

 private:
  ImageFormat format_;
  uint8_t* data_ = nullptr;
  size_t stride_ = 0;
};

// An owning image with a contiguous buffer (stride = width * bytes per pixel unless given).
class Image {
 public:
  Image() = default;
  explicit Image(const ImageFormat& format, size_t stride_bytes = 0);

  const ImageFormat& format() const { return view_.format(); }
  int width() const { return view_.width(); }
  int height() const { return view_.height(); }
  int channels() const { return view_.channels(); }
  size_t stride() const { return view_.stride(); }
  bool empty() const { return view_.empty(); }
  uint8_t* data() const { return view_.data(); }
  uint8_t* Row(int y) const { return view_.Row(y); }
  template <typename T>
  T* RowAs(int y) const { return view_.RowAs<T>(y); }

  const ImageView& view() const { return view_; }
  operator const ImageView&() const { return view_; }  // NOLINT: an Image is a view

  // Deep copy of any view.
  static Image CopyOf(const ImageView& view);

 private:
  std::shared_ptr<std::vector<uint8_t>> storage_;
  ImageView view_;
};

// Zero-copy wrappers. The cv::Mat shares the view's pixels and must not outlive them.
cv::Mat ToCvMat(const ImageView& view);
// Wraps a cv::Mat of type CV_8UC1/3 or CV_16UC1/3; throws InvalidArgument for others.
ImageView ViewOfCvMat(const cv::Mat& mat);

// PNG/TIFF/PGM IO through OpenCV's codecs; throws IoError naming the file.
Image ReadImage(const std::filesystem::path& path);
void WriteImage(const std::filesystem::path& path, const ImageView& image);

}  // namespace footscan
