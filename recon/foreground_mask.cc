#include "recon/foreground_mask.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <numeric>
#include <vector>

#include "core/error.h"
#include "core/options.h"

namespace footscan {

void ForegroundMaskOptions::Check() const {
  OptionChecker check("ForegroundMaskOptions");
  check.InRange("difference_threshold_dn", difference_threshold_dn, 1, 255);
  check.InRange("intensity_threshold_dn", intensity_threshold_dn, 1, 255);
  check.InRange("blur_radius_px", blur_radius_px, 0, 15);
  check.InRange("open_radius_px", open_radius_px, 0, 31);
  check.InRange("close_radius_px", close_radius_px, 0, 31);
  check.GreaterEqual("max_blobs", max_blobs, 1);
  check.That("min_blob_fraction", min_blob_fraction,
             min_blob_fraction >= 0.0 && min_blob_fraction < 1.0, "must be in [0, 1)");
  check.InRange("dilate_px", dilate_px, 0, 31);
}

namespace {

void Morph(cv::Mat& mask, int operation, int radius) {
  if (radius <= 0) return;
  const cv::Mat kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
  cv::morphologyEx(mask, mask, operation, kernel);
}

// Fills the background regions that do not reach the image border.
void FillHoles(cv::Mat& mask) {
  cv::Mat padded;
  cv::copyMakeBorder(mask, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(128));
  const cv::Mat inner = padded(cv::Rect(1, 1, mask.cols, mask.rows));
  mask.setTo(255, inner == 0);
}

}  // namespace

ForegroundMask ComputeForegroundMask(const ImageView& image, const ImageView& background,
                                     const ForegroundMaskOptions& options) {
  options.Check();
  if (image.empty() || image.channels() != 1 || image.format().sample != SampleType::kU8) {
    throw InvalidArgument(fmt::format(
        "ComputeForegroundMask: the image must be 8-bit mono and non-empty, got {}x{} with {} "
        "channel(s)", image.width(), image.height(), image.channels()));
  }
  if (!background.empty() && background.format() != image.format()) {
    throw InvalidArgument(fmt::format(
        "ComputeForegroundMask: the background is {}x{} with {} channel(s), the image {}x{} "
        "8-bit mono: use a background frame of the same camera", background.width(),
        background.height(), background.channels(), image.width(), image.height()));
  }
  ForegroundMask result;
  result.summary.used_background = !background.empty();
  cv::Mat signal;
  if (background.empty()) {
    signal = ToCvMat(image).clone();
  } else {
    cv::absdiff(ToCvMat(image), ToCvMat(background), signal);
  }
  if (options.blur_radius_px > 0) {
    const int side = 2 * options.blur_radius_px + 1;
    cv::blur(signal, signal, cv::Size(side, side));
  }
  const int threshold = background.empty() ? options.intensity_threshold_dn
                                           : options.difference_threshold_dn;
  cv::Mat mask;
  cv::threshold(signal, mask, threshold, 255, cv::THRESH_BINARY);
  Morph(mask, cv::MORPH_OPEN, options.open_radius_px);
  Morph(mask, cv::MORPH_CLOSE, options.close_radius_px);

  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  result.summary.blobs_found = count - 1;
  std::vector<int> order(static_cast<size_t>(std::max(0, count - 1)));
  std::iota(order.begin(), order.end(), 1);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return stats.at<int>(a, cv::CC_STAT_AREA) > stats.at<int>(b, cv::CC_STAT_AREA);
  });
  const double min_area = options.min_blob_fraction * image.width() * image.height();
  cv::Mat kept = cv::Mat::zeros(mask.size(), CV_8UC1);
  for (size_t i = 0; i < order.size() && static_cast<int>(i) < options.max_blobs; ++i) {
    if (stats.at<int>(order[i], cv::CC_STAT_AREA) < min_area) break;
    kept.setTo(255, labels == order[i]);
    ++result.summary.blobs_kept;
  }
  if (options.fill_holes) FillHoles(kept);
  if (options.dilate_px > 0) {
    const int side = 2 * options.dilate_px + 1;
    cv::dilate(kept, kept,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(side, side)));
  }
  result.summary.foreground_pixels = static_cast<size_t>(cv::countNonZero(kept));
  result.mask = Image(ImageFormat{image.width(), image.height(), 1, SampleType::kU8});
  kept.copyTo(ToCvMat(result.mask));
  return result;
}

}  // namespace footscan
