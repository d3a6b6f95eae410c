// The depth stage of per-frameset reconstruction (docs/reconstruction-depth.md): for every
// stereo pod of the rig, oriented world points of its reference camera (recon/depth_map.h),
// filtered for multi-view consistency.
//
//   const DepthStage stage(rig, DepthStageOptions{});   // rectification maps, once per rig
//   DepthStageResult result = stage.Run(images, masks); // per frameset; thread-safe
//   Fuse(result.depth_maps, ...);
//
// A pod is the set of rig cameras sharing RigCamera::pod; each must have exactly two cameras
// (the first in rig order is the reference). Cameras without a pod are not used.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "core/image.h"
#include "core/types.h"
#include "recon/depth_consistency.h"
#include "recon/depth_map.h"
#include "recon/pod_stereo.h"
#include "recon/stereo_rectification.h"

namespace footscan {

struct DepthStageOptions {
  RectificationOptions rectification;  // scan volume, refraction, reference plane
  PodStereoOptions stereo;             // matching and triangulation
  bool check_consistency = true;       // run FilterConsistentDepth on the pods' maps
  DepthConsistencyOptions consistency;
  void Check() const;
};

struct DepthStageSummary {
  std::vector<PodDepthSummary> pods;    // in the order of DepthStageResult::depth_maps
  DepthConsistencySummary consistency;  // zero if not run
  size_t samples = 0;                   // in the returned maps
  double stereo_seconds = 0.0;          // all pods (they run in parallel)
  double consistency_seconds = 0.0;
  double total_seconds = 0.0;
  std::string BriefReport() const;  // "6 pods, 812345 samples in 1.10 s (stereo 0.9 s, ...)"
  std::string FullReport() const;   // one line per pod with its stage times
};

struct DepthStageResult {
  std::vector<DepthMap> depth_maps;  // one per pod, sorted by pod name
  DepthStageSummary summary;
};

using CameraImages = std::map<camera_id_t, ImageView>;

class DepthStage {
 public:
  // Rectifies every pod of `rig` (throws InvalidArgument for a pod without exactly two
  // cameras, an invalid rig or bad options). Cost: about 0.1 s per pod.
  DepthStage(const Rig& rig, const DepthStageOptions& options);

  // Depth of one frameset. `images` holds an 8-bit mono image of the rig's size per pod camera;
  // a pod with a camera missing from `images` (a dropped frame) is skipped: an empty map and a
  // note in its summary. NotFound when no pod has both images; InvalidArgument for an image of
  // a camera the rig does not have. `masks` (optional, per camera, 255 = foreground) restrict matching;
  // a pod whose reference mask is empty yields an empty map and a note in its summary, and if
  // every pod's mask is empty the call throws FailedPrecondition (foot not in view).
  DepthStageResult Run(const CameraImages& images, const CameraImages& masks = {}) const;

  const Rig& rig() const { return rig_; }
  const DepthStageOptions& options() const { return options_; }
  const std::vector<PodStereo>& pods() const { return pods_; }

 private:
  Rig rig_;
  Rig consistency_rig_;  // rig_, with the cameras below as plain pinholes if refraction is off
  DepthStageOptions options_;
  std::vector<PodStereo> pods_;
};

// One-shot convenience: DepthStage(rig, options).Run(images, masks).
DepthStageResult ComputeDepthMaps(const Rig& rig, const CameraImages& images,
                                  const CameraImages& masks, const DepthStageOptions& options);

}  // namespace footscan
