// The camera sensor: turns the noise-free signal of each pixel (in digital numbers, DN, the
// renderer's radiance times the gain) into an 8-bit mono image: optional defocus blur (a
// Gaussian point spread), shot noise (Poisson, by its Gaussian approximation with variance =
// signal in electrons), read noise (Gaussian), rounding and clipping to [0, 255].
// Noise is a counter-based hash of (seed, pixel), so it is reproducible and thread-independent.
#pragma once

#include <opencv2/core/mat.hpp>

#include <cstdint>

#include "core/image.h"

namespace footscan {

struct SensorOptions {
  double gain_dn = 200.0;          // DN per unit radiance (albedo 1 under irradiance 1), > 0
  bool noise = true;               // shot and read noise on/off
  double electrons_per_dn = 40.0;  // conversion gain, e-/DN (full well ~10 ke- at 255), > 0
  double read_noise_dn = 0.8;      // read noise standard deviation, DN, >= 0
  double defocus_sigma_px = 0.0;   // Gaussian defocus blur, px, >= 0 (0 = in focus)
  void Check() const;
};

// The 8-bit image of a noise-free signal (CV_32F, DN). Throws InvalidArgument for bad options
// or a signal that is not CV_32FC1.
Image ApplySensor(const cv::Mat1f& signal_dn, const SensorOptions& options, uint64_t seed);

}  // namespace footscan
