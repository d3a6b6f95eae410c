#include "recon/depth_stage.h"

#include <fmt/format.h>

#include <chrono>
#include <set>

#include "core/error.h"
#include "core/logging.h"
#include "core/parallel.h"

namespace footscan {

void DepthStageOptions::Check() const {
  rectification.Check();
  stereo.Check();
  consistency.Check();
}

std::string DepthStageSummary::BriefReport() const {
  return fmt::format("{} pods, {} samples in {:.2f} s (stereo {:.2f} s, consistency {:.2f} s)",
                     pods.size(), samples, total_seconds, stereo_seconds, consistency_seconds);
}

std::string DepthStageSummary::FullReport() const {
  std::string report = BriefReport() + "\n";
  for (const PodDepthSummary& pod : pods) {
    report += fmt::format(
        "  {}: cameras {}/{}, roi {}x{}, disparities {}+{}, {} mask px, {} matched, {} samples; "
        "rejected: {} outside, {} other mask, {} ray gap, {} volume, {} below glass ({} clamped "
        "onto it); "
        "rectify {:.3f} s, range {:.3f} s, sgbm {:.3f} s, refine {:.3f} s, triangulate {:.3f} s{}\n",
        pod.pod, pod.ref_camera, pod.other_camera, pod.roi_width, pod.roi_height,
        pod.min_disparity, pod.num_disparities, pod.mask_pixels, pod.matched_pixels, pod.samples,
        pod.rejected.outside, pod.rejected.other_mask, pod.rejected.ray_gap, pod.rejected.volume,
        pod.rejected.below_glass, pod.rejected.clamped_to_glass,
        pod.rectify_seconds, pod.range_seconds, pod.sgbm_seconds, pod.refine_seconds, pod.triangulate_seconds,
        pod.note.empty() ? "" : " (" + pod.note + ")");
  }
  if (consistency.input_samples > 0) report += "  consistency: " + consistency.BriefReport() + "\n";
  return report;
}

DepthStage::DepthStage(const Rig& rig, const DepthStageOptions& options)
    : rig_(rig), consistency_rig_(rig), options_(options) {
  options_.Check();
  rig_.Check();
  if (!options_.rectification.refraction) {
    for (RigCamera& camera : consistency_rig_.cameras) camera.role = CameraRole::kAbove;
  }
  std::map<std::string, std::vector<camera_id_t>> pods;
  for (const RigCamera& camera : rig_.cameras) {
    if (!camera.pod.empty()) pods[camera.pod].push_back(camera.id);
  }
  if (pods.empty()) {
    throw InvalidArgument(fmt::format(
        "rig '{}' has no stereo pod: set RigCamera::pod on pairs of cameras", rig_.name));
  }
  for (const auto& [name, ids] : pods) {
    if (ids.size() != 2) {
      throw InvalidArgument(fmt::format(
          "rig '{}': pod '{}' has {} camera(s) ({}); a stereo pod needs exactly 2", rig_.name,
          name, ids.size(), fmt::join(ids, ", ")));
    }
  }
  std::vector<std::pair<std::string, std::vector<camera_id_t>>> list(pods.begin(), pods.end());
  std::vector<std::optional<PodRectification>> rects(list.size());
  for (size_t p = 0; p < list.size(); ++p) {
    rects[p] = RectifyPod(rig_, list[p].second[0], list[p].second[1], list[p].first,
                          options_.rectification);
  }
  for (size_t p = 0; p < list.size(); ++p) {
    pods_.emplace_back(rig_, std::move(*rects[p]), options_.rectification.volume, options_.stereo,
                       options_.rectification.refraction);
  }
}

namespace {

ImageView Find(const CameraImages& images, camera_id_t id) {
  const auto it = images.find(id);
  return it == images.end() ? ImageView() : it->second;
}

}  // namespace

DepthStageResult DepthStage::Run(const CameraImages& images, const CameraImages& masks) const {
  const auto start = std::chrono::steady_clock::now();
  for (const CameraImages* set : {&images, &masks}) {
    for (const auto& [id, view] : *set) {
      bool known = false;
      for (const RigCamera& camera : rig_.cameras) known = known || camera.id == id;
      if (!known) {
        throw InvalidArgument(fmt::format(
            "DepthStage: {} given for camera {}, which rig '{}' does not have: the frameset and "
            "the calibration do not match", set == &images ? "an image" : "a mask", id,
            rig_.name));
      }
    }
  }
  // A pod camera without an image (a dropped frame) skips its pod with a note; the other pods
  // of the frameset are still computed.
  std::vector<PodImages> inputs(pods_.size());
  std::vector<std::string> skip_notes(pods_.size());
  for (size_t p = 0; p < pods_.size(); ++p) {
    const PodRectification& rect = pods_[p].rectification();
    for (int k = 0; k < 2; ++k) {
      const camera_id_t id = rect.views[k].camera_id;
      const ImageView image = Find(images, id);
      if (image.empty() && skip_notes[p].empty()) {
        skip_notes[p] = fmt::format("no image for camera {} ('{}'): pod skipped", id,
                                    rig_.Camera(id).name);
      }
      (k == 0 ? inputs[p].ref_image : inputs[p].other_image) = image;
      (k == 0 ? inputs[p].ref_mask : inputs[p].other_mask) = Find(masks, id);
    }
  }
  size_t num_skipped = 0;
  for (const std::string& note : skip_notes) num_skipped += note.empty() ? 0 : 1;
  if (num_skipped == pods_.size()) {
    throw NotFound(fmt::format(
        "DepthStage: no pod of rig '{}' has images for both its cameras ({}): the frameset "
        "holds none of the pods' cameras' frames",
        rig_.name, fmt::join(skip_notes, "; ")));
  }
  DepthStageResult result;
  std::vector<PodDepthResult> pod_results(pods_.size());
  ParallelFor(0, pods_.size(), [&](size_t p) {
    if (skip_notes[p].empty()) {
      pod_results[p] = pods_[p].Compute(inputs[p]);
      return;
    }
    const PodRectification& rect = pods_[p].rectification();
    const RigCamera& ref = rig_.Camera(rect.views[0].camera_id);
    PodDepthResult& skipped = pod_results[p];
    skipped.depth.camera_id = ref.id;
    skipped.depth.pod = rect.pod;
    skipped.depth.width = ref.width;
    skipped.depth.height = ref.height;
    skipped.summary.pod = rect.pod;
    skipped.summary.ref_camera = ref.id;
    skipped.summary.other_camera = rect.views[1].camera_id;
    skipped.summary.note = skip_notes[p];
  });
  DepthStageSummary& summary = result.summary;
  summary.stereo_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  bool any = false;
  for (PodDepthResult& pod : pod_results) {
    any = any || pod.summary.mask_pixels > 0;
    summary.pods.push_back(pod.summary);
    result.depth_maps.push_back(std::move(pod.depth));
  }
  if (!any) {
    throw FailedPrecondition(
        "DepthStage: every pod's reference mask is empty: the foot is not in view (or the "
        "masks are wrong)");
  }
  if (options_.check_consistency) {
    summary.consistency = FilterConsistentDepth(consistency_rig_, result.depth_maps, options_.consistency);
    summary.consistency_seconds = summary.consistency.seconds;
  }
  for (const DepthMap& map : result.depth_maps) summary.samples += map.samples.size();
  summary.total_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  FOOTSCAN_LOG_DEBUG("recon", "depth stage: {}", summary.FullReport());
  return result;
}

DepthStageResult ComputeDepthMaps(const Rig& rig, const CameraImages& images,
                                  const CameraImages& masks, const DepthStageOptions& options) {
  return DepthStage(rig, options).Run(images, masks);
}

}  // namespace footscan
