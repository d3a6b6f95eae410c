// The renderer's random numbers: the fast cos(2 pi u) and sin(2 pi u) of the Box-Muller
// transform agree with std::cos and std::sin to the last bits; the sensor's shot noise equals
// that of the former std::cos form, and its read noise (now the other deviate of the same
// Box-Muller draw) has the former's statistics.
#include "sim/render_random.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sim/sensor.h"

namespace footscan {
namespace {

double ReferenceCos(double u) { return std::cos(2.0 * std::numbers::pi * u); }

// cos(2 pi u) in extended precision (x87 long double: the argument's rounding 2^-11 smaller).
double TrueCos(double u) {
  return static_cast<double>(std::cos(2.0L * std::numbers::pi_v<long double> * u));
}

// CosTwoPi is as accurate as std::cos(2 pi u), whose own error is mostly the rounding of its
// argument 2 pi u (up to half an ulp of 2 pi, 4.4e-16, times |sin|).
TEST(RenderRandomTest, CosTwoPiAgreesWithStdCos) {
  double max_error = 0.0, max_std_error = 0.0, max_difference = 0.0;
  auto check = [&](double u) {
    const double fast = render_random::CosTwoPi(u), truth = TrueCos(u);
    max_error = std::max(max_error, std::abs(fast - truth));
    max_std_error = std::max(max_std_error, std::abs(ReferenceCos(u) - truth));
    max_difference = std::max(max_difference, std::abs(fast - ReferenceCos(u)));
  };
  // Quadrant boundaries and their neighbours, then 2 million hashed samples.
  for (int q = 0; q <= 8; ++q) {
    for (double u : {q / 8.0, std::nextafter(q / 8.0, 0.0), std::nextafter(q / 8.0, 1.0)}) {
      if (u >= 0.0 && u < 1.0) check(u);
    }
  }
  for (uint64_t i = 0; i < 2000000; ++i) check(render_random::UnitDouble(render_random::Mix(i)));
  RecordProperty("max_abs_error", fmt::format("{:.3g}", max_error));
  RecordProperty("max_abs_error_std_cos", fmt::format("{:.3g}", max_std_error));
  EXPECT_LE(max_error, 2.5e-16);       // about an ulp of 1
  EXPECT_LE(max_difference, 1e-15);    // from std::cos(2 pi u): both errors together
  EXPECT_EQ(render_random::CosTwoPi(0.0), 1.0);
  EXPECT_EQ(render_random::CosTwoPi(0.5), -1.0);
  EXPECT_NEAR(render_random::CosTwoPi(0.25), 0.0, 1e-16);
}

TEST(RenderRandomTest, SinTwoPiAgreesWithStdSinAndPairsWithTheCosine) {
  double max_error = 0.0, max_difference = 0.0;
  auto check = [&](double u) {
    double cosine = 0.0, sine = 0.0;
    render_random::CosSinTwoPi(u, &cosine, &sine);
    const double truth =
        static_cast<double>(std::sin(2.0L * std::numbers::pi_v<long double> * u));
    max_error = std::max(max_error, std::abs(sine - truth));
    max_difference = std::max(max_difference, std::abs(sine - std::sin(2.0 * std::numbers::pi * u)));
    EXPECT_EQ(cosine, render_random::CosTwoPi(u));
  };
  for (int q = 0; q <= 8; ++q) {
    for (double u : {q / 8.0, std::nextafter(q / 8.0, 0.0), std::nextafter(q / 8.0, 1.0)}) {
      if (u >= 0.0 && u < 1.0) check(u);
    }
  }
  for (uint64_t i = 0; i < 2000000; ++i) check(render_random::UnitDouble(render_random::Mix(i)));
  RecordProperty("max_abs_error", fmt::format("{:.3g}", max_error));
  EXPECT_LE(max_error, 2.5e-16);
  EXPECT_LE(max_difference, 1e-15);
}

// The two deviates of one Box-Muller draw are independent standard normals: over 2 M draws
// their means are 0, variances 1 and correlation 0 within 5 standard errors (5 / sqrt(N)).
TEST(RenderRandomTest, NormalPairGivesTwoIndependentStandardNormals) {
  constexpr int kDraws = 2000000;
  double sum[2] = {0.0, 0.0}, sum2[2] = {0.0, 0.0}, cross = 0.0, cross_abs = 0.0;
  double mean_abs[2] = {0.0, 0.0};
  for (int i = 0; i < kDraws; ++i) {
    const uint64_t key = render_random::Mix(static_cast<uint64_t>(i) + 99);
    double first = 0.0, second = 0.0;
    render_random::NormalPair(render_random::Mix(key), render_random::Mix(key + 1), &first,
                              &second);
    EXPECT_EQ(first, render_random::Normal(render_random::Mix(key), render_random::Mix(key + 1)));
    const double values[2] = {first, second};
    for (int k = 0; k < 2; ++k) {
      sum[k] += values[k];
      sum2[k] += values[k] * values[k];
      mean_abs[k] += std::abs(values[k]);
    }
    cross += first * second;
    cross_abs += std::abs(first) * std::abs(second);
  }
  const double n = kDraws, se = 5.0 / std::sqrt(n);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(sum[k] / n, 0.0, se);
    EXPECT_NEAR(sum2[k] / n, 1.0, std::sqrt(2.0) * se);
    EXPECT_NEAR(mean_abs[k] / n, std::sqrt(2.0 / std::numbers::pi), se);
  }
  EXPECT_NEAR(cross / n, 0.0, se);  // uncorrelated
  // Independent, not only uncorrelated: E|a||b| = E|a| E|b| = 2 / pi.
  EXPECT_NEAR(cross_abs / n, 2.0 / std::numbers::pi, se);
}

// The sensor with the former Box-Muller (std::cos), as sim/sensor.cc computed it: the read
// noise from a second draw (keys + 2, + 3).
uint8_t ReferencePixel(double value, uint64_t seed, uint64_t pixel,
                       const SensorOptions& options) {
  const auto normal = [](uint64_t a, uint64_t b) {
    const double u1 = 1.0 - render_random::UnitDouble(a);
    return std::sqrt(-2.0 * std::log(u1)) * ReferenceCos(render_random::UnitDouble(b));
  };
  value = std::max(0.0, value);
  const uint64_t key = render_random::Hash(seed, pixel);
  const double shot = std::sqrt(value * (1.0 / options.electrons_per_dn)) *
                      normal(render_random::Mix(key), render_random::Mix(key + 1));
  const double read =
      options.read_noise_dn * normal(render_random::Mix(key + 2), render_random::Mix(key + 3));
  value += shot + read;
  return static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
}

// A 1280 x 1024 ramp of signal levels, -2 .. 258 DN.
cv::Mat1f SignalRamp() {
  constexpr int kWidth = 1280, kHeight = 1024;
  cv::Mat1f signal(kHeight, kWidth);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const uint64_t bits = render_random::Mix(static_cast<uint64_t>(y) * kWidth + x + 77);
      signal(y, x) = static_cast<float>(260.0 * render_random::UnitDouble(bits) - 2.0);
    }
  }
  return signal;
}

// The shot noise is the first deviate of the draw the former sensor used for it: without read
// noise the images are the former ones (a pixel may differ by 1 DN at a rounding tie).
TEST(RenderRandomTest, SensorShotNoiseEqualsTheStdCosFormOnAMegapixel) {
  const cv::Mat1f signal = SignalRamp();
  SensorOptions options;
  options.read_noise_dn = 0.0;
  const uint64_t seed = 1234;
  const Image image = ApplySensor(signal, options, seed);
  int differing = 0, max_difference = 0;
  for (int y = 0; y < signal.rows; ++y) {
    for (int x = 0; x < signal.cols; ++x) {
      const int reference = ReferencePixel(signal(y, x), seed,
                                           static_cast<uint64_t>(y) * signal.cols + x, options);
      const int difference = std::abs(reference - image.Row(y)[x]);
      differing += difference != 0;
      max_difference = std::max(max_difference, difference);
    }
  }
  RecordProperty("differing_pixels", differing);
  // Noise values differ by ~1e-14 DN: a pixel changes only within that of a rounding tie.
  EXPECT_LE(differing, 1);
  EXPECT_LE(max_difference, 1);
}

// With read noise, the sensor's noise (image - signal) has the former form's statistics in
// every 10 DN band of signal levels (~47 k pixels each): the same mean and variance within 5
// standard errors of their difference, and the model's variance signal / (e-/DN) + read^2 +
// 1/12 within 3 %.
TEST(RenderRandomTest, SensorNoiseHasTheFormerStatisticsOnAMegapixel) {
  const cv::Mat1f signal = SignalRamp();
  SensorOptions options;
  options.read_noise_dn = 2.0;  // larger than the default, so its share is visible
  const uint64_t seed = 4321;
  const Image image = ApplySensor(signal, options, seed);
  constexpr int kBands = 22;  // 10 DN each over 12 .. 232 (5 sigma from the clipping)
  double count[kBands] = {}, sum[2][kBands] = {}, sum2[2][kBands] = {}, level[kBands] = {};
  for (int y = 0; y < signal.rows; ++y) {
    for (int x = 0; x < signal.cols; ++x) {
      const double value = signal(y, x);
      const int band = static_cast<int>((value - 12.0) / 10.0);
      if (value < 12.0 || band >= kBands) continue;
      const double noise[2] = {
          image.Row(y)[x] - value,
          ReferencePixel(value, seed, static_cast<uint64_t>(y) * signal.cols + x, options) -
              value};
      count[band] += 1.0;
      level[band] += value;
      for (int k = 0; k < 2; ++k) {
        sum[k][band] += noise[k];
        sum2[k][band] += noise[k] * noise[k];
      }
    }
  }
  for (int band = 0; band < kBands; ++band) {
    const double n = count[band];
    ASSERT_GT(n, 40000);
    const double mean = sum[0][band] / n, former_mean = sum[1][band] / n;
    const double variance = sum2[0][band] / n - mean * mean;
    const double former_variance = sum2[1][band] / n - former_mean * former_mean;
    const double model = level[band] / n / options.electrons_per_dn +
                         options.read_noise_dn * options.read_noise_dn + 1.0 / 12.0;
    // The shot noise is common to both; their read noises are independent, so the
    // differences have standard errors sqrt(2 r^2 / n) (mean) and sqrt(2) r^2 sqrt(2 / n)
    // (variance). Within 5 of them.
    const double read2 = options.read_noise_dn * options.read_noise_dn;
    EXPECT_NEAR(mean, former_mean, 5.0 * std::sqrt(2.0 * read2 / n)) << "band " << band;
    EXPECT_NEAR(variance, former_variance, 5.0 * std::sqrt(2.0) * read2 * std::sqrt(2.0 / n))
        << "band " << band;
    EXPECT_NEAR(variance, model, 0.03 * model) << "band " << band;
  }
}

}  // namespace
}  // namespace footscan
