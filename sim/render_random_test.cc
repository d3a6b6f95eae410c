// The renderer's random numbers: the fast cos(2 pi u) of the Box-Muller transform agrees with
// std::cos to the last bits, and the sensor's 8-bit images equal those of the std::cos form.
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

// The sensor with the former Box-Muller (std::cos), as sim/sensor.cc computes it.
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

TEST(RenderRandomTest, SensorImageEqualsTheStdCosFormOnAMegapixel) {
  constexpr int kWidth = 1280, kHeight = 1024;
  cv::Mat1f signal(kHeight, kWidth);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const uint64_t bits = render_random::Mix(static_cast<uint64_t>(y) * kWidth + x + 77);
      signal(y, x) = static_cast<float>(260.0 * render_random::UnitDouble(bits) - 2.0);
    }
  }
  SensorOptions options;
  const uint64_t seed = 1234;
  const Image image = ApplySensor(signal, options, seed);
  int differing = 0, max_difference = 0;
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const int reference = ReferencePixel(signal(y, x), seed,
                                           static_cast<uint64_t>(y) * kWidth + x, options);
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

}  // namespace
}  // namespace footscan
