// Dense matching of one rectified pair: OpenCV's semi-global matcher (Hirschmueller 2008,
// StereoSGBM in MODE_SGBM_3WAY) on images optionally downscaled by 2, its built-in left-right
// consistency check (disp12MaxDiff) and speckle filter, then subpixel refinement at full
// resolution by zero-mean normalised cross-correlation (ZNCC) over a few integer disparities
// around the SGBM value and a parabola through the best three scores.
//
// Downscaling by 2 quarters the pixels and halves the disparities, so SGBM's cost volume
// shrinks eightfold; the ZNCC refinement gives back the full-resolution precision.
// Disparities are measured in the left image: x_right = x_left - d, d in [0, num_disparities).
#pragma once

#include <opencv2/core/mat.hpp>

#include <optional>

namespace footscan {

struct StereoMatchOptions {
  int match_scale = 2;         // SGBM on images downscaled by this factor, 1 or 2
  int block_size = 5;          // SGBM block side at the match scale, px, odd, [1, 11]
  int p1_factor = 8;           // SGBM P1 = p1_factor * block_size^2, [1, 64]
  int p2_factor = 32;          // SGBM P2 = p2_factor * block_size^2, > p1_factor
  int uniqueness_ratio = 10;   // SGBM uniqueness margin, percent, [0, 100]
  int lr_max_diff_px = 1;      // left-right check tolerance at the match scale, px; < 0: off
  int speckle_window_px = 60;  // speckle filter: largest region removed, px; 0: off
  int speckle_range_px = 2;    // speckle filter: disparity step within a region, px, >= 1
  int refine_radius_px = 2;    // ZNCC search +- this around the SGBM value, px; 0: SGBM's
                               // subpixel value is kept (only with match_scale 1)
  int zncc_window_px = 5;      // ZNCC window side, px, odd, [3, 15]
  double min_zncc = 0.5;       // matches scoring less are rejected, [-1, 1]
  double min_texture_dn = 1.0;  // windows with a standard deviation below it are rejected, DN
  int coarse_scale = 4;         // disparity range from a first SGBM pass at 1/coarse_scale over
                                // the scan volume's range, [4, 8]; 0: the volume's range as is
  double coarse_percentile = 0.005;  // range = these percentiles of the coarse disparities,
                                     // [0, 0.2]
  int coarse_margin_px = 12;    // added on each side of the coarse range, px, >= 0
  void Check() const;
};

struct DisparityResult {
  cv::Mat1f disparity;    // full resolution, px; NaN where there is no match
  cv::Mat1f confidence;   // [0, 1] (ZNCC peak, or 1 without refinement); 0 where no match
  double sgbm_seconds = 0.0;
  double refine_seconds = 0.0;
};

// Matches `left` against `right` (8-bit mono, same size) for disparities in
// [0, num_disparities). Only pixels where `mask` (8-bit, same size, may be empty = all) is set
// are refined and reported.
DisparityResult MatchRectifiedPair(const cv::Mat& left, const cv::Mat& right, const cv::Mat& mask,
                                   int num_disparities, const StereoMatchOptions& options);

// The disparity range [first, last) of the pair at full resolution from a coarse SGBM pass
// (options.coarse_*) over [0, num_disparities), restricted to `mask`; nullopt if the pass found
// fewer than 100 matches (keep the full range then).
struct DisparityRange {
  int first = 0;
  int last = 0;
};
std::optional<DisparityRange> EstimateDisparityRange(const cv::Mat& left, const cv::Mat& right,
                                                     const cv::Mat& mask, int num_disparities,
                                                     const StereoMatchOptions& options);

}  // namespace footscan
