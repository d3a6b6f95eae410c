#include "sim/sensor.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace footscan {
namespace {

struct Moments {
  double mean = 0.0;
  double variance = 0.0;
};

Moments ImageMoments(const Image& image) {
  double sum = 0.0, sum2 = 0.0;
  const double count = static_cast<double>(image.width()) * image.height();
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      const double v = image.Row(y)[x];
      sum += v;
      sum2 += v * v;
    }
  }
  const double mean = sum / count;
  return {mean, sum2 / count - mean * mean};
}

TEST(SensorTest, NoiseFreeSignalIsRoundedAndClipped) {
  cv::Mat1f signal(2, 3);
  signal << -4.0f, 0.49f, 0.51f, 100.5f, 254.6f, 900.0f;
  SensorOptions options;
  options.noise = false;
  const Image image = ApplySensor(signal, options, 1);
  EXPECT_EQ(image.Row(0)[0], 0);
  EXPECT_EQ(image.Row(0)[1], 0);
  EXPECT_EQ(image.Row(0)[2], 1);
  EXPECT_EQ(image.Row(1)[0], 101);
  EXPECT_EQ(image.Row(1)[1], 255);
  EXPECT_EQ(image.Row(1)[2], 255);
}

TEST(SensorTest, FlatFieldNoiseHasShotPlusReadVariance) {
  const double level = 120.0;
  const cv::Mat1f signal(400, 400, static_cast<float>(level));
  SensorOptions options;
  options.electrons_per_dn = 20.0;
  options.read_noise_dn = 1.5;
  const Moments moments = ImageMoments(ApplySensor(signal, options, 42));
  // Shot variance level / (e-/DN) = 6 DN^2, read 2.25 DN^2, rounding 1/12 DN^2.
  const double expected = level / options.electrons_per_dn + 1.5 * 1.5 + 1.0 / 12.0;
  EXPECT_NEAR(moments.mean, level, 0.05);
  EXPECT_NEAR(moments.variance, expected, 0.05 * expected);
}

TEST(SensorTest, SameSeedSameNoiseOtherSeedOtherNoise) {
  const cv::Mat1f signal(64, 64, 80.0f);
  const SensorOptions options;
  const Image a = ApplySensor(signal, options, 5);
  const Image b = ApplySensor(signal, options, 5);
  const Image c = ApplySensor(signal, options, 6);
  int same_ab = 0, same_ac = 0;
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      same_ab += a.Row(y)[x] == b.Row(y)[x];
      same_ac += a.Row(y)[x] == c.Row(y)[x];
    }
  }
  EXPECT_EQ(same_ab, 64 * 64);
  EXPECT_LT(same_ac, 64 * 64 / 2);
}

TEST(SensorTest, DefocusBlurSpreadsAnEdgeAndKeepsTheMean) {
  cv::Mat1f signal(32, 64, 20.0f);
  signal(cv::Rect(32, 0, 32, 32)) = 220.0f;
  SensorOptions options;
  options.noise = false;
  options.defocus_sigma_px = 2.0;
  const Image blurred = ApplySensor(signal, options, 1);
  // The step (at x = 31.5) blurred by a Gaussian of sigma 2 px: 1.5 px from the edge it has
  // risen to Phi(0.75) = 77.3% (and Phi(-0.75) = 22.7% on the other side).
  EXPECT_NEAR(blurred.Row(16)[33], 20 + 200 * 0.773, 3.0);
  EXPECT_NEAR(blurred.Row(16)[30], 20 + 200 * 0.227, 3.0);
  EXPECT_NEAR(ImageMoments(blurred).mean, 120.0, 0.6);
}

TEST(SensorTest, RejectsBadOptionsNamingTheField) {
  const cv::Mat1f signal(4, 4, 1.0f);
  SensorOptions options;
  options.read_noise_dn = -1.0;
  try {
    ApplySensor(signal, options, 1);
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("SensorOptions::read_noise_dn"), std::string::npos);
  }
  EXPECT_THROW(ApplySensor(cv::Mat1f(), SensorOptions{}, 1), InvalidArgument);
}

}  // namespace
}  // namespace footscan
