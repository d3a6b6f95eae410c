// The stereo matcher on real images: Middlebury's Aloe pair (tests/data/middlebury-aloe,
// README there), scored the Middlebury way: bad pixels are those off by more than 2 px among
// the pixels with a ground-truth disparity that the matcher reports; density is the share of
// the ground-truth pixels it reports.
#include "recon/stereo_match.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <string>

#include "core/error.h"

namespace footscan {
namespace {

const std::string kAloe = std::string(FOOTSCAN_SOURCE_DIR) + "/tests/data/middlebury-aloe/";
constexpr int kDisparities = 272;  // the ground truth's largest disparity is 255 (8-bit)

cv::Mat ReadGray(const std::string& name) {
  const cv::Mat color = cv::imread(kAloe + name, cv::IMREAD_COLOR);
  if (color.empty()) throw IoError("cannot read " + kAloe + name);
  cv::Mat gray;
  cv::cvtColor(color, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

struct Score {
  double bad_share = 0.0;  // of the reported ground-truth pixels, off by > 2 px
  double density = 0.0;    // reported share of the ground-truth pixels
};

// Matches the pair padded on the left by the disparity range (so that SGBM's unmatched first
// columns fall in the padding) and scores it against aloeGT.png (disparity = value in px,
// 0 = unknown).
Score MatchAloe(const StereoMatchOptions& options, double* seconds) {
  const cv::Mat left = ReadGray("aloeL.jpg"), right = ReadGray("aloeR.jpg");
  const cv::Mat truth = cv::imread(kAloe + "aloeGT.png", cv::IMREAD_UNCHANGED);
  EXPECT_EQ(truth.type(), CV_8UC1);
  EXPECT_EQ(truth.size(), left.size());
  cv::Mat padded_left, padded_right;
  cv::copyMakeBorder(left, padded_left, 0, 0, kDisparities, 0, cv::BORDER_CONSTANT, 0);
  cv::copyMakeBorder(right, padded_right, 0, 0, kDisparities, 0, cv::BORDER_CONSTANT, 0);
  const DisparityResult result =
      MatchRectifiedPair(padded_left, padded_right, cv::Mat(), kDisparities, options);
  *seconds = result.sgbm_seconds + result.refine_seconds;
  size_t known = 0, reported = 0, bad = 0;
  double ratio_sum = 0.0;
  for (int y = 0; y < truth.rows; ++y) {
    for (int x = 0; x < truth.cols; ++x) {
      const int gt = truth.at<uint8_t>(y, x);
      if (gt == 0) continue;
      ++known;
      const float d = result.disparity(y, x + kDisparities);
      if (std::isnan(d)) continue;
      ++reported;
      ratio_sum += d / gt;
      if (std::abs(d - gt) > 2.0) ++bad;
    }
  }
  std::printf("aloe: %zu ground-truth px, %zu reported, %zu bad, mean ratio to GT %.3f, %.2f s\n",
              known, reported, bad, ratio_sum / std::max<size_t>(reported, 1), *seconds);
  Score score;
  score.bad_share = static_cast<double>(bad) / std::max<size_t>(reported, 1);
  score.density = static_cast<double>(reported) / std::max<size_t>(known, 1);
  return score;
}

TEST(StereoMatchTest, AloeWithinMiddleburyBounds) {
  double seconds = 0.0;
  const Score score = MatchAloe(StereoMatchOptions{}, &seconds);
  std::printf("default options (half-resolution SGBM + full-resolution ZNCC): bad %.2f %%, "
              "density %.1f %%\n", 100 * score.bad_share, 100 * score.density);
  EXPECT_LE(score.bad_share, 0.05);
  EXPECT_GE(score.density, 0.70);
}

TEST(StereoMatchTest, AloeFullResolutionSgbm) {
  StereoMatchOptions options;
  options.match_scale = 1;
  options.refine_radius_px = 0;
  double seconds = 0.0;
  const Score score = MatchAloe(options, &seconds);
  std::printf("full-resolution SGBM, its own subpixel: bad %.2f %%, density %.1f %%\n",
              100 * score.bad_share, 100 * score.density);
  EXPECT_LE(score.bad_share, 0.05);
  EXPECT_GE(score.density, 0.70);
}

TEST(StereoMatchTest, BadInputGivesClearErrors) {
  const cv::Mat left(64, 64, CV_8UC1, cv::Scalar(0)), color(64, 64, CV_8UC3);
  EXPECT_THROW(MatchRectifiedPair(left, color, cv::Mat(), 16, StereoMatchOptions{}),
               InvalidArgument);
  EXPECT_THROW(MatchRectifiedPair(left, left, cv::Mat(), 0, StereoMatchOptions{}),
               InvalidArgument);
  StereoMatchOptions options;
  options.refine_radius_px = 0;
  try {
    MatchRectifiedPair(left, left, cv::Mat(), 16, options);
    ADD_FAILURE() << "refine_radius_px 0 at match_scale 2 was accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("StereoMatchOptions::refine_radius_px = 0"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace footscan
