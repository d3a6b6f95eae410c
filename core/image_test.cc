#include "core/image.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace footscan {
namespace {

TEST(Image, CvMatSharesPixels) {
  Image image(ImageFormat{.width = 64, .height = 32, .channels = 1, .sample = SampleType::kU8});
  cv::Mat mat = ToCvMat(image);
  ASSERT_EQ(mat.cols, 64);
  ASSERT_EQ(mat.rows, 32);
  mat.setTo(7);
  cv::circle(mat, cv::Point(10, 5), 2, cv::Scalar(200), -1);
  EXPECT_EQ(image.Row(5)[10], 200);  // written through OpenCV, read through footscan
  EXPECT_EQ(image.Row(31)[63], 7);
}

TEST(Image, ViewWithPaddedStride) {
  std::vector<uint8_t> buffer(100 * 10, 0);
  const ImageView view(ImageFormat{.width = 90, .height = 10, .channels = 1}, buffer.data(), 100);
  EXPECT_EQ(view.SizeBytes(), 100u * 9 + 90);
  cv::Mat mat = ToCvMat(view);
  EXPECT_EQ(mat.step[0], 100u);
  mat.at<uint8_t>(3, 89) = 5;
  EXPECT_EQ(buffer[3 * 100 + 89], 5);
  EXPECT_THROW(ImageView(ImageFormat{.width = 101, .height = 1}, buffer.data(), 100), InvalidArgument);
}

TEST(Image, SixteenBitPngRoundTrip) {
  Image image(ImageFormat{.width = 8, .height = 4, .channels = 1, .sample = SampleType::kU16});
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 8; ++x) image.RowAs<uint16_t>(y)[x] = static_cast<uint16_t>(1000 * y + x);
  const auto path =
      std::filesystem::temp_directory_path() / ("footscan_img_" + std::to_string(::getpid()) + ".png");
  WriteImage(path, image);
  const Image read = ReadImage(path);
  std::filesystem::remove(path);
  ASSERT_EQ(read.format(), image.format());
  EXPECT_EQ(read.RowAs<uint16_t>(3)[7], 3007);
}

TEST(Image, MissingFileIsAnIoError) {
  EXPECT_THROW(ReadImage("/nonexistent/footscan.png"), IoError);
}

}  // namespace
}  // namespace footscan
