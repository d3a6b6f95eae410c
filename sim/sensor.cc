#include "sim/sensor.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"
#include "sim/render_random.h"

namespace footscan {

void SensorOptions::Check() const {
  OptionChecker check("SensorOptions");
  check.Greater("gain_dn", gain_dn, 0.0);
  check.Greater("electrons_per_dn", electrons_per_dn, 0.0);
  check.GreaterEqual("read_noise_dn", read_noise_dn, 0.0);
  check.InRange("defocus_sigma_px", defocus_sigma_px, 0.0, 50.0);
}

namespace {

// One row of the sensor: shot and read noise, rounding, clipping. `first_pixel` is the index
// of the row's first pixel in the image (the noise key). The two noises are the two
// independent deviates of one Box-Muller draw (render_random::NormalPair).
void ConvertRow(const float* in, int width, uint64_t first_pixel, const SensorOptions& options,
                double inverse_gain, uint64_t seed, uint8_t* out) {
  for (int x = 0; x < width; ++x) {
    double value = std::max(0.0, static_cast<double>(in[x]));
    if (options.noise) {
      const uint64_t key = render_random::Hash(seed, first_pixel + static_cast<uint64_t>(x));
      double shot_normal, read_normal;
      render_random::NormalPair(render_random::Mix(key), render_random::Mix(key + 1),
                                &shot_normal, &read_normal);
      value += std::sqrt(value * inverse_gain) * shot_normal +
               options.read_noise_dn * read_normal;
    }
    // Round half up and clip to [0, 255]: std::lround's value for every input but those within
    // 2^-54 below 0.5, by a truncation instead of a library call.
    value = std::min(std::max(value, 0.0), 255.0);
    out[x] = static_cast<uint8_t>(static_cast<int>(value + 0.5));
  }
}

}  // namespace

Image ApplySensor(const cv::Mat1f& signal_dn, const SensorOptions& options, uint64_t seed) {
  options.Check();
  if (signal_dn.empty()) throw InvalidArgument("ApplySensor: the signal image is empty");
  cv::Mat1f signal = signal_dn;
  if (options.defocus_sigma_px > 0.0) {
    cv::GaussianBlur(signal_dn, signal, cv::Size(0, 0), options.defocus_sigma_px,
                     options.defocus_sigma_px, cv::BORDER_REFLECT);
  }
  Image image(ImageFormat{signal.cols, signal.rows, 1, SampleType::kU8});
  const double inverse_gain = 1.0 / options.electrons_per_dn;
  // Rows in parallel: the noise of a pixel is a hash of (seed, pixel), so the image does not
  // depend on the split.
  ParallelForRange(0, static_cast<size_t>(signal.rows), [&](size_t row_begin, size_t row_end) {
    for (int y = static_cast<int>(row_begin); y < static_cast<int>(row_end); ++y) {
      ConvertRow(signal[y], signal.cols, static_cast<uint64_t>(y) * signal.cols, options,
                 inverse_gain, seed, image.Row(y));
    }
  }, /*grain=*/16);
  return image;
}

}  // namespace footscan
