// Foreground masks: which pixels of a camera's frame see the foot. With a background frame of
// the empty rig (same camera, same lighting) a pixel is foreground where it differs from the
// background by more than a threshold; without one, where it is brighter than a threshold (the
// lab rig's room is dark, the speckle-lit foot is not). Then morphology (opening removes noise
// and speckle dots on the glass, closing bridges dark speckle gaps on the skin), the largest
// connected blobs, their holes filled, and a dilation so that the silhouette's edge is kept.
#pragma once

#include <cstddef>
#include <string>

#include "core/image.h"

namespace footscan {

struct ForegroundMaskOptions {
  int difference_threshold_dn = 12;  // |image - background| above it is foreground, DN, [1, 255]
  int intensity_threshold_dn = 25;   // without background: image above it, DN, [1, 255]
  int blur_radius_px = 2;            // box blur before thresholding, px, [0, 15]
  int open_radius_px = 2;            // opening radius, px, [0, 31]
  int close_radius_px = 6;           // closing radius, px, [0, 31]
  int max_blobs = 2;                 // largest connected blobs kept, >= 1 (foot and leg)
  double min_blob_fraction = 0.002;  // blobs smaller than this share of the image dropped, [0, 1)
  bool fill_holes = true;            // fill holes inside the kept blobs
  int dilate_px = 4;                 // final dilation, px, [0, 31]
  void Check() const;
};

struct ForegroundMaskSummary {
  size_t foreground_pixels = 0;
  int blobs_found = 0;   // before selection
  int blobs_kept = 0;
  bool used_background = false;
};

struct ForegroundMask {
  Image mask;  // 8-bit mono, 255 = foreground, 0 = background; the image's size
  ForegroundMaskSummary summary;
};

// `image` 8-bit mono; `background` empty or 8-bit mono of the same size. Throws
// InvalidArgument for other formats or mismatched sizes. An image with no foreground gives an
// all-zero mask (summary.foreground_pixels = 0), not an error.
ForegroundMask ComputeForegroundMask(const ImageView& image, const ImageView& background,
                                     const ForegroundMaskOptions& options = {});

}  // namespace footscan
