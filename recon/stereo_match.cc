#include "recon/stereo_match.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {

void StereoMatchOptions::Check() const {
  OptionChecker check("StereoMatchOptions");
  check.InRange("match_scale", match_scale, 1, 2);
  check.InRange("block_size", block_size, 1, 11);
  check.That("block_size", block_size, block_size % 2 == 1, "must be odd");
  check.InRange("p1_factor", p1_factor, 1, 64);
  check.That("p2_factor", p2_factor, p2_factor > p1_factor, "must be > p1_factor");
  check.InRange("uniqueness_ratio", uniqueness_ratio, 0, 100);
  check.GreaterEqual("speckle_window_px", speckle_window_px, 0);
  check.GreaterEqual("speckle_range_px", speckle_range_px, 1);
  check.InRange("refine_radius_px", refine_radius_px, 0, 8);
  check.That("refine_radius_px", refine_radius_px, refine_radius_px > 0 || match_scale == 1,
             "must be > 0 when match_scale > 1 (the SGBM disparity is too coarse)");
  check.InRange("zncc_window_px", zncc_window_px, 3, 15);
  check.That("zncc_window_px", zncc_window_px, zncc_window_px % 2 == 1, "must be odd");
  check.InRange("min_zncc", min_zncc, -1.0, 1.0);
  check.GreaterEqual("min_texture_dn", min_texture_dn, 0.0);
  check.That("coarse_scale", coarse_scale, coarse_scale == 0 || (coarse_scale >= 4 &&
             coarse_scale <= 8), "must be 0 or in [4, 8]");
  check.InRange("coarse_percentile", coarse_percentile, 0.0, 0.2);
  check.GreaterEqual("coarse_margin_px", coarse_margin_px, 0);
}

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// SGBM disparities (px, at full resolution, NaN = none) for the pair at options.match_scale.
cv::Mat1f RunSgbm(const cv::Mat& left, const cv::Mat& right, int num_disparities,
                  const StereoMatchOptions& options, int scale) {
  cv::Mat small_left = left, small_right = right;
  if (scale > 1) {
    cv::resize(left, small_left, cv::Size(), 1.0 / scale, 1.0 / scale, cv::INTER_AREA);
    cv::resize(right, small_right, cv::Size(), 1.0 / scale, 1.0 / scale, cv::INTER_AREA);
  }
  const int scaled = (num_disparities + scale - 1) / scale + 1;
  const int num = std::max(16, (scaled + 15) / 16 * 16);
  const int block = options.block_size;
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
      0, num, block, options.p1_factor * block * block, options.p2_factor * block * block,
      options.lr_max_diff_px, 0, options.uniqueness_ratio, options.speckle_window_px,
      options.speckle_range_px, cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Mat disparity16;
  sgbm->compute(small_left, small_right, disparity16);
  cv::Mat1f out(left.size(), std::numeric_limits<float>::quiet_NaN());
  for (int y = 0; y < out.rows; ++y) {
    const int sy = std::min(y / scale, disparity16.rows - 1);
    const int16_t* row = disparity16.ptr<int16_t>(sy);
    for (int x = 0; x < out.cols; ++x) {
      const int16_t d = row[std::min(x / scale, disparity16.cols - 1)];
      if (d >= 0) out(y, x) = static_cast<float>(d) * scale / 16.0f;
    }
  }
  return out;
}

// Sum of l(y + i, x + j) r(y + i, xr + j) over the window centred on (x, y) and (xr, y); the
// compile-time side lets the compiler unroll and vectorise the common sizes.
template <int kSide>
float WindowDot(const cv::Mat1f& l, const cv::Mat1f& r, int y, int x, int xr) {
  constexpr int kHalf = kSide / 2;
  float sum = 0.f;
  for (int dy = -kHalf; dy <= kHalf; ++dy) {
    const float* lp = l[y + dy] + x - kHalf;
    const float* rp = r[y + dy] + xr - kHalf;
    for (int dx = 0; dx < kSide; ++dx) sum += lp[dx] * rp[dx];
  }
  return sum;
}

float WindowDot(int side, const cv::Mat1f& l, const cv::Mat1f& r, int y, int x, int xr) {
  switch (side) {
    case 5: return WindowDot<5>(l, r, y, x, xr);
    case 7: return WindowDot<7>(l, r, y, x, xr);
    default: break;
  }
  const int half = side / 2;
  float sum = 0.f;
  for (int dy = -half; dy <= half; ++dy) {
    const float* lp = l[y + dy] + x - half;
    const float* rp = r[y + dy] + xr - half;
    for (int dx = 0; dx < side; ++dx) sum += lp[dx] * rp[dx];
  }
  return sum;
}

}  // namespace

std::optional<DisparityRange> EstimateDisparityRange(const cv::Mat& left, const cv::Mat& right,
                                                     const cv::Mat& mask, int num_disparities,
                                                     const StereoMatchOptions& options) {
  options.Check();
  if (options.coarse_scale == 0) return std::nullopt;
  const cv::Mat1f coarse = RunSgbm(left, right, num_disparities, options, options.coarse_scale);
  std::vector<float> values;
  const int step = options.coarse_scale;
  for (int y = step / 2; y < coarse.rows; y += step) {
    for (int x = step / 2; x < coarse.cols; x += step) {
      if (!std::isnan(coarse(y, x)) && (mask.empty() || mask.at<uint8_t>(y, x) != 0)) {
        values.push_back(coarse(y, x));
      }
    }
  }
  if (values.size() < 100) return std::nullopt;
  std::sort(values.begin(), values.end());
  const size_t low = static_cast<size_t>(options.coarse_percentile * (values.size() - 1));
  const size_t high = values.size() - 1 - low;
  DisparityRange range;
  range.first = std::max(0, static_cast<int>(std::floor(values[low])) - options.coarse_margin_px);
  range.last = std::min(num_disparities, static_cast<int>(std::ceil(values[high])) +
                                             options.coarse_margin_px + 1);
  if (range.last <= range.first) return std::nullopt;
  return range;
}

DisparityResult MatchRectifiedPair(const cv::Mat& left, const cv::Mat& right, const cv::Mat& mask,
                                   int num_disparities, const StereoMatchOptions& options) {
  options.Check();
  if (left.empty() || left.type() != CV_8UC1 || right.type() != CV_8UC1 ||
      left.size() != right.size()) {
    throw InvalidArgument("MatchRectifiedPair: left and right must be 8-bit mono of one size");
  }
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != left.size())) {
    throw InvalidArgument("MatchRectifiedPair: the mask must be 8-bit mono of the images' size");
  }
  if (num_disparities < 1) {
    throw InvalidArgument(fmt::format("MatchRectifiedPair: num_disparities = {}: must be >= 1",
                                      num_disparities));
  }
  DisparityResult result;
  Clock::time_point start = Clock::now();
  cv::Mat1f sgbm = RunSgbm(left, right, num_disparities, options, options.match_scale);
  result.sgbm_seconds = Seconds(start);
  start = Clock::now();
  result.confidence = cv::Mat1f(left.size(), 0.f);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (options.refine_radius_px == 0) {
    result.disparity = sgbm;
    for (int y = 0; y < sgbm.rows; ++y) {
      for (int x = 0; x < sgbm.cols; ++x) {
        if (!mask.empty() && mask.at<uint8_t>(y, x) == 0) sgbm(y, x) = nan;
        if (!std::isnan(sgbm(y, x))) result.confidence(y, x) = 1.f;
      }
    }
    result.refine_seconds = Seconds(start);
    return result;
  }
  // ZNCC = (mean(L R) - mean(L) mean(R)) / (std(L) std(R)) over the window; the means and
  // standard deviations come from box filters, the cross term is summed per candidate.
  cv::Mat1f l, r, mean_l, mean_r, sq_l, sq_r;
  left.convertTo(l, CV_32F);
  right.convertTo(r, CV_32F);
  const cv::Size window(options.zncc_window_px, options.zncc_window_px);
  cv::boxFilter(l, mean_l, CV_32F, window);
  cv::boxFilter(r, mean_r, CV_32F, window);
  cv::boxFilter(l.mul(l), sq_l, CV_32F, window);
  cv::boxFilter(r.mul(r), sq_r, CV_32F, window);
  const int half = options.zncc_window_px / 2;
  const int radius = options.refine_radius_px;
  const float min_std = static_cast<float>(options.min_texture_dn);
  const float inv_area = 1.0f / (options.zncc_window_px * options.zncc_window_px);
  result.disparity = cv::Mat1f(left.size(), nan);
  ParallelFor(0, static_cast<size_t>(left.rows), [&](size_t row) {
    const int y = static_cast<int>(row);
    if (y < half || y + half >= left.rows) return;
    std::vector<float> scores(2 * radius + 3);
    for (int x = half; x + half < left.cols; ++x) {
      const float initial = sgbm(y, x);
      if (std::isnan(initial) || (!mask.empty() && mask.at<uint8_t>(y, x) == 0)) continue;
      const float var_l = sq_l(y, x) - mean_l(y, x) * mean_l(y, x);
      if (!(var_l > min_std * min_std)) continue;
      const int center = static_cast<int>(std::lround(initial));
      // Scores for candidates center - radius - 1 .. center + radius + 1 (the outer two only
      // for the parabola).
      bool ok = true;
      for (int i = 0; i < 2 * radius + 3 && ok; ++i) {
        const int xr = x - (center - radius - 1 + i);
        if (xr - half < 0 || xr + half >= left.cols) {
          ok = false;
          break;
        }
        const float var_r = sq_r(y, xr) - mean_r(y, xr) * mean_r(y, xr);
        if (!(var_r > min_std * min_std)) {
          scores[i] = -1.f;
          continue;
        }
        const float cross = WindowDot(options.zncc_window_px, l, r, y, x, xr);
        scores[i] = (cross * inv_area - mean_l(y, x) * mean_r(y, xr)) / std::sqrt(var_l * var_r);
      }
      if (!ok) continue;
      int best = 1;
      for (int i = 2; i <= 2 * radius + 1; ++i) {
        if (scores[i] > scores[best]) best = i;
      }
      const float peak = scores[best];
      if (peak < options.min_zncc || best == 1 || best == 2 * radius + 1) {
        if (peak < options.min_zncc || radius == 0) continue;
        // The best score is at the edge of the search: trust only a clear interior maximum.
        if (!(scores[best] > scores[best - 1] && scores[best] > scores[best + 1])) continue;
      }
      const float a = scores[best - 1], c = scores[best + 1];
      const float curvature = a - 2.f * peak + c;
      float offset = curvature < 0.f ? 0.5f * (a - c) / curvature : 0.f;
      offset = std::clamp(offset, -0.5f, 0.5f);
      result.disparity(y, x) = static_cast<float>(center - radius - 1 + best) + offset;
      result.confidence(y, x) = std::clamp(peak, 0.f, 1.f);
    }
  });
  result.refine_seconds = Seconds(start);
  return result;
}

}  // namespace footscan
