// Foreground masks on synthetic frames with a known silhouette: a speckle-lit ellipse (with
// dark speckle gaps) on a dark room with bright specks on the glass, with and without a
// background frame.
#include "recon/foreground_mask.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace footscan {
namespace {

struct Synthetic {
  cv::Mat background, image, truth;
};

Synthetic MakeFrames() {
  Synthetic s;
  cv::RNG rng(5);
  s.background = cv::Mat(480, 640, CV_8UC1);
  rng.fill(s.background, cv::RNG::UNIFORM, 2, 10);
  for (int i = 0; i < 40; ++i) {  // specks of dust and speckle on the glass
    cv::circle(s.background, cv::Point(rng.uniform(0, 640), rng.uniform(0, 480)), 1,
               cv::Scalar(rng.uniform(40, 120)), cv::FILLED);
  }
  s.truth = cv::Mat::zeros(s.background.size(), CV_8UC1);
  cv::ellipse(s.truth, cv::Point(320, 240), cv::Size(200, 90), 15, 0, 360, cv::Scalar(255),
              cv::FILLED);
  cv::Mat skin(s.background.size(), CV_8UC1);
  rng.fill(skin, cv::RNG::UNIFORM, 60, 200);
  for (int i = 0; i < 300; ++i) {  // dark gaps between speckle dots
    cv::circle(skin, cv::Point(rng.uniform(0, 640), rng.uniform(0, 480)), 2, cv::Scalar(8),
               cv::FILLED);
  }
  s.image = s.background.clone();
  skin.copyTo(s.image, s.truth);
  return s;
}

double IntersectionOverUnion(const cv::Mat& a, const cv::Mat& b) {
  return static_cast<double>(cv::countNonZero(a & b)) / cv::countNonZero(a | b);
}

TEST(ForegroundMaskTest, WithBackgroundFrame) {
  const Synthetic s = MakeFrames();
  ForegroundMaskOptions options;
  options.dilate_px = 0;
  const ForegroundMask mask =
      ComputeForegroundMask(ViewOfCvMat(s.image), ViewOfCvMat(s.background), options);
  EXPECT_TRUE(mask.summary.used_background);
  EXPECT_EQ(mask.summary.blobs_kept, 1);
  EXPECT_GT(IntersectionOverUnion(ToCvMat(mask.mask), s.truth), 0.96);
}

TEST(ForegroundMaskTest, IntensityThresholdFillsSpeckleGaps) {
  const Synthetic s = MakeFrames();
  ForegroundMaskOptions options;
  options.dilate_px = 0;
  const ForegroundMask mask = ComputeForegroundMask(ViewOfCvMat(s.image), ImageView(), options);
  EXPECT_FALSE(mask.summary.used_background);
  const cv::Mat m = ToCvMat(mask.mask);
  EXPECT_GT(IntersectionOverUnion(m, s.truth), 0.97);
  // Every pixel well inside the silhouette is foreground (holes filled).
  cv::Mat inner;
  cv::erode(s.truth, inner, cv::Mat(), cv::Point(-1, -1), 4);
  EXPECT_EQ(cv::countNonZero(inner & ~m), 0);
  // The default dilation keeps the silhouette's edge.
  const ForegroundMask dilated = ComputeForegroundMask(ViewOfCvMat(s.image), ImageView());
  EXPECT_EQ(cv::countNonZero(s.truth & ~ToCvMat(dilated.mask)), 0);
}

TEST(ForegroundMaskTest, EmptySceneGivesEmptyMask) {
  const Synthetic s = MakeFrames();
  const ForegroundMask mask =
      ComputeForegroundMask(ViewOfCvMat(s.background), ViewOfCvMat(s.background));
  EXPECT_EQ(mask.summary.foreground_pixels, 0u);
  EXPECT_EQ(cv::countNonZero(ToCvMat(mask.mask)), 0);
}

TEST(ForegroundMaskTest, BadInputGivesClearErrors) {
  const Synthetic s = MakeFrames();
  const cv::Mat color(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THROW(ComputeForegroundMask(ViewOfCvMat(color), ImageView()), InvalidArgument);
  const cv::Mat small(10, 10, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(ComputeForegroundMask(ViewOfCvMat(s.image), ViewOfCvMat(small)), InvalidArgument);
  ForegroundMaskOptions options;
  options.max_blobs = 0;
  try {
    ComputeForegroundMask(ViewOfCvMat(s.image), ImageView(), options);
    ADD_FAILURE() << "max_blobs 0 was accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_STREQ(error.what(), "ForegroundMaskOptions::max_blobs = 0: must be >= 1");
  }
}

}  // namespace
}  // namespace footscan
