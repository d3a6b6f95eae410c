// Multi-view consistency of the pods' depth maps: a sample is kept when the other pods that
// can judge it agree with it.
//
// For a sample X of pod i and every other pod j: X is projected into j's reference camera with
// the exact rig model (Rig::Project, refractive under the glass) and compared with j's sample Y
// at that pixel, along j's ray (origin o, unit direction d): t_X = (X - o) . d, t_Y = (Y - o) . d.
//   |t_X - t_Y| <= tolerance and Y reprojects into i's camera within max_reprojection_px of X's
//                 pixel: j agrees (if Y reprojects further, j cannot judge: a grazing view);
//   t_X < t_Y - tolerance: X would float in the free space j sees in front of its surface: j
//                 disagrees;
//   t_X > t_Y + tolerance: X is hidden behind j's surface: j cannot judge (occlusion);
//   no sample of j there (outside j's view, its mask or its matches): j cannot judge.
// X is kept when at least min(min_agreeing_views, views that can judge) pods agree, and, if
// drop_unjudged, when at least one pod can judge it (the classic visibility reasoning of
// multi-view stereo fusion: Merrell et al., ICCV 2007; COLMAP's geometric consistency).
#pragma once

#include <string>
#include <vector>

#include "calib/rig.h"
#include "recon/depth_map.h"

namespace footscan {

struct DepthConsistencyOptions {
  double depth_tolerance_m = 0.002;   // agreement along the ray, metres, > 0
  double relative_tolerance = 0.004;  // plus this times the depth, >= 0
  double max_reprojection_px = 2.0;   // forward-backward reprojection error, px, > 0
  int min_agreeing_views = 1;         // other pods that must agree (when that many can judge)
  bool drop_unjudged = false;         // also drop samples no other pod can judge
  void Check() const;
};

struct DepthConsistencySummary {
  size_t input_samples = 0;
  size_t kept_samples = 0;
  size_t dropped_disagreeing = 0;  // judged, too few agreeing views
  size_t dropped_unjudged = 0;     // no view could judge (drop_unjudged only)
  size_t kept_unjudged = 0;        // kept without any other view able to judge
  double seconds = 0.0;
  std::string BriefReport() const;  // "kept 123456 of 130000 samples (5000 disagreeing, ...)"
};

// Filters `maps` in place. Every map's camera must be in `rig` (NotFound otherwise).
DepthConsistencySummary FilterConsistentDepth(const Rig& rig, std::vector<DepthMap>& maps,
                                              const DepthConsistencyOptions& options);

}  // namespace footscan
