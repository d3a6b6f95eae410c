// Depth of one stereo pod for one frameset: rectify the region of interest (the reference
// mask's bounding box), match (recon/stereo_match.h), and re-triangulate every match from the
// real pixels with the exact camera models: for cameras in air the least-squares midpoint of
// the two distorted pinhole rays, for cameras under the glass the midpoint of the two refracted
// rays' last segments in air above the plate (CameraRayModel). The sample is the point of the
// reference ray closest to the other ray, so point = ray_origin + t ray_direction holds exactly;
// normals come from the point grid (cross product of central differences).
#pragma once

#include <opencv2/core/mat.hpp>

#include <string>

#include "core/image.h"
#include "recon/depth_map.h"
#include "recon/stereo_match.h"
#include "recon/stereo_rectification.h"

namespace footscan {

struct PodStereoOptions {
  StereoMatchOptions match;
  double max_ray_gap_m = 0.0005;  // rays of a match passing further apart are rejected, metres
  double volume_margin_m = 0.005;  // points outside the scan volume by more are rejected, metres
  int normal_step_px = 2;          // half-width of the normals' central differences, [1, 8]
  double max_depth_jump = 0.02;    // neighbours differing in depth by more (relative) are not
                                   // used for normals, (0, 1]
  int roi_margin_px = 8;           // added around the mask's bounding box, px, >= 0
  // Pods under the glass: points triangulated up to this far below the glass top are noise
  // around contact and are moved onto it (clamp_to_glass); further below they are rejected.
  double below_glass_tolerance_m = 0.002;  // metres, >= 0
  bool clamp_to_glass = true;  // false keeps them where triangulated (ray parameter t <= 0:
                               // breaks DepthSample's t > 0; for evaluating the raw error)
  void Check() const;
};

// Why matched pixels gave no sample.
struct PodRejections {
  size_t matched = 0;     // pixels the matcher reported
  size_t outside = 0;     // a map or ray not invertible there (image border)
  size_t other_mask = 0;  // the match lands outside the other camera's mask
  size_t ray_gap = 0;     // the two rays pass further apart than max_ray_gap_m
  size_t volume = 0;      // the point is outside the scan volume
  size_t below_glass = 0;  // further below the glass top than below_glass_tolerance_m
  size_t clamped_to_glass = 0;  // kept, moved onto the glass top (not a rejection)
};

struct PodDepthSummary {
  std::string pod;
  camera_id_t ref_camera = 0;
  camera_id_t other_camera = 0;
  int roi_width = 0, roi_height = 0;      // rectified region matched, px
  int min_disparity = 0, num_disparities = 0;
  size_t mask_pixels = 0;                 // rectified reference mask pixels in the region
  size_t matched_pixels = 0;              // after matching and refinement
  size_t samples = 0;                     // after triangulation checks
  PodRejections rejected;                 // counts per check (rejected.matched unused)
  std::string note;                       // why the pod gave nothing, if it did not
  double rectify_seconds = 0.0;           // mask and image resampling
  double range_seconds = 0.0;             // coarse pass for the disparity range
  double sgbm_seconds = 0.0;
  double refine_seconds = 0.0;
  double triangulate_seconds = 0.0;       // triangulation and normals
};

struct PodDepthResult {
  DepthMap depth;
  PodDepthSummary summary;
};

// The inputs of one pod; masks may be empty views (no mask).
struct PodImages {
  ImageView ref_image, other_image;
  ImageView ref_mask, other_mask;
};

class PodStereo {
 public:
  // `rect` from RectifyPod on `rig`, `options` checked here.
  PodStereo(const Rig& rig, PodRectification rect, const ScanVolume& volume,
            const PodStereoOptions& options, bool refraction);

  const PodRectification& rectification() const { return rect_; }
  // Depth of the pod's reference camera. Throws InvalidArgument for images or masks of the
  // wrong size or format.
  PodDepthResult Compute(const PodImages& images) const;

 private:
  PodRectification rect_;
  CameraRayModel ref_model_, other_model_;
  RigCamera cameras_[2];
  cv::Mat1f roi_map_x_, roi_map_y_;  // the reference map at 1/4 resolution, to find the ROI
  ScanVolume volume_;
  PodStereoOptions options_;
};

}  // namespace footscan
