#include "recon/recon_pipeline.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {

namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string CameraIdList(const Rig& rig) {
  std::vector<camera_id_t> ids;
  for (const RigCamera& camera : rig.cameras) ids.push_back(camera.id);
  return fmt::format("{}", fmt::join(ids, ", "));
}

// Every image must be non-empty, 8-bit mono and of a camera the rig has calibrated.
void CheckImages(const Rig& rig, const std::vector<CameraImage>& images, const char* what) {
  std::set<camera_id_t> seen;
  for (const CameraImage& image : images) {
    const auto found = std::find_if(rig.cameras.begin(), rig.cameras.end(),
                                    [&](const RigCamera& c) { return c.id == image.camera_id; });
    if (found == rig.cameras.end()) {
      throw NotFound(fmt::format(
          "{} of camera {}: the rig '{}' has no calibration for it (its cameras: {}); "
          "calibrate the rig with this camera, or leave the camera out",
          what, image.camera_id, rig.name, CameraIdList(rig)));
    }
    if (image.image.empty()) {
      throw InvalidArgument(fmt::format("{} of camera {} ({}) is empty", what, image.camera_id,
                                        found->name));
    }
    if (image.image.channels() != 1 || image.image.format().sample != SampleType::kU8) {
      throw InvalidArgument(fmt::format("{} of camera {} ({}): expected 8-bit mono", what,
                                        image.camera_id, found->name));
    }
    if (!seen.insert(image.camera_id).second) {
      throw InvalidArgument(fmt::format("two {}s of camera {}", what, image.camera_id));
    }
  }
}

// The rig, after checking the options (so a bad option is reported before any rectification).
const Rig& CheckedRig(const Rig& rig, const ReconOptions& options) {
  options.Check();
  return rig;
}

}  // namespace

std::string_view ReconBackendName(ReconBackend backend) {
  switch (backend) {
    case ReconBackend::kOurs:
      return "ours";
  }
  return "unknown";
}

std::optional<ReconBackend> ParseReconBackend(std::string_view name) {
  if (name == "ours") return ReconBackend::kOurs;
  return std::nullopt;
}

void ReconOptions::Check() const {
  volume.Check();
  if (!std::isnan(cap_height_m)) {
    OptionChecker("ReconOptions")
        .That("cap_height_m", cap_height_m,
              cap_height_m > volume.min.z() && cap_height_m <= volume.max.z(),
              fmt::format("must lie in the scan volume's height ({}, {}] m or be NaN",
                          volume.min.z(), volume.max.z()));
  }
  masks.Check();
  DepthOptions().Check();
  fusion.Check();
}

DepthStageOptions ReconOptions::DepthOptions() const {
  DepthStageOptions options = depth;
  options.rectification.volume = volume;
  options.rectification.refraction = refraction;
  return options;
}

FusionOptions ReconOptions::FusionOptionsFor(const Rig& rig) const {
  FusionOptions options = fusion;
  options.tsdf.bounds_min = volume.min;
  options.tsdf.bounds_max = volume.max;
  options.tsdf.glass_floor = rig.plate.has_value();
  options.cleanup.clamp_to_glass = rig.plate.has_value();
  options.cap_height_m = cap_height_m;
  return options;
}

std::string FramesetReconSummary::BriefReport() const {
  return fmt::format(
      "{} faces{} from {} of {} pods, {} samples ({} consistent) in {:.2f} s (masks {:.2f}, "
      "depth {:.2f}, consistency {:.2f}, fusion {:.2f}, meshing {:.2f}, cleanup {:.2f})",
      num_faces, watertight ? " (watertight)" : "", num_pods_with_depth, num_pods, depth_samples,
      consistent_samples, total_seconds, masks_seconds, depth_seconds, consistency_seconds,
      fusion_seconds, meshing_seconds, cleanup_seconds);
}

nlohmann::json FramesetReconSummary::ToJson() const {
  return {{"backend", ReconBackendName(backend)},
          {"refraction", refraction},
          {"num_images", num_images},
          {"mask_pixels", mask_pixels},
          {"num_pods", num_pods},
          {"num_pods_with_depth", num_pods_with_depth},
          {"depth_samples", depth_samples},
          {"consistent_samples", consistent_samples},
          {"num_vertices", num_vertices},
          {"num_faces", num_faces},
          {"watertight", watertight},
          {"cap_height_m", std::isnan(cap_height_m) ? nlohmann::json() : nlohmann::json(cap_height_m)},
          {"seconds",
           {{"masks", masks_seconds},
            {"depth", depth_seconds},
            {"consistency", consistency_seconds},
            {"fusion", fusion_seconds},
            {"meshing", meshing_seconds},
            {"cleanup", cleanup_seconds},
            {"total", total_seconds}}},
          {"notes", notes}};
}

FramesetReconSummary FramesetReconSummary::FromJson(const JsonReader& json) {
  FramesetReconSummary s;
  const std::string backend = json.Get<std::string>("backend");
  const std::optional<ReconBackend> parsed = ParseReconBackend(backend);
  if (!parsed) json.Fail("backend", "expected \"ours\", got \"" + backend + "\"");
  s.backend = *parsed;
  s.refraction = json.Get<bool>("refraction");
  s.num_images = json.Get<size_t>("num_images");
  s.mask_pixels = json.Get<size_t>("mask_pixels");
  s.num_pods = json.Get<size_t>("num_pods");
  s.num_pods_with_depth = json.Get<size_t>("num_pods_with_depth");
  s.depth_samples = json.Get<size_t>("depth_samples");
  s.consistent_samples = json.Get<size_t>("consistent_samples");
  s.num_vertices = json.Get<size_t>("num_vertices");
  s.num_faces = json.Get<size_t>("num_faces");
  s.watertight = json.Get<bool>("watertight");
  // Absent in records written before the cap existed; null when made without one.
  if (json.Has("cap_height_m") && !json.value().at("cap_height_m").is_null()) {
    s.cap_height_m = json.Get<double>("cap_height_m");
  }
  const JsonReader seconds = json.Object("seconds");
  s.masks_seconds = seconds.Get<double>("masks");
  s.depth_seconds = seconds.Get<double>("depth");
  s.consistency_seconds = seconds.Get<double>("consistency");
  s.fusion_seconds = seconds.Get<double>("fusion");
  s.meshing_seconds = seconds.Get<double>("meshing");
  s.cleanup_seconds = seconds.Get<double>("cleanup");
  s.total_seconds = seconds.Get<double>("total");
  s.notes = json.GetOr<std::vector<std::string>>("notes", {});
  return s;
}

ReconPipeline::ReconPipeline(const Rig& rig, const ReconOptions& options)
    : rig_(rig), options_(options), depth_(CheckedRig(rig, options), options.DepthOptions()) {}

FramesetRecon ReconPipeline::Reconstruct(const std::vector<CameraImage>& images,
                                         const std::vector<CameraImage>& backgrounds) const {
  const auto start = std::chrono::steady_clock::now();
  if (images.empty()) throw InvalidArgument("empty frameset: no camera image to reconstruct from");
  CheckImages(rig_, images, "image");
  CheckImages(rig_, backgrounds, "background");
  FramesetRecon result;
  FramesetReconSummary& s = result.summary;
  s.backend = options_.backend;
  s.refraction = options_.refraction;
  s.num_images = images.size();

  // Masks, one camera per task.
  const auto t_masks = std::chrono::steady_clock::now();
  std::vector<ForegroundMask> masks(options_.use_masks ? images.size() : 0);
  ParallelFor(0, masks.size(), [&](size_t i) {
    ImageView background;
    for (const CameraImage& b : backgrounds) {
      if (b.camera_id == images[i].camera_id) background = b.image.view();
    }
    masks[i] = ComputeForegroundMask(images[i].image, background, options_.masks);
  });
  CameraImages image_views, mask_views;
  for (size_t i = 0; i < images.size(); ++i) {
    image_views[images[i].camera_id] = images[i].image.view();
    if (options_.use_masks) {
      mask_views[images[i].camera_id] = masks[i].mask.view();
      s.mask_pixels += masks[i].summary.foreground_pixels;
    }
  }
  s.masks_seconds = SecondsSince(t_masks);
  if (options_.use_masks && s.mask_pixels == 0) {
    throw FailedPrecondition(fmt::format(
        "no foreground in any of the {} images (foot not in view?): check the lighting, the "
        "mask threshold (ForegroundMaskOptions::intensity_threshold_dn = {}) or the frameset",
        images.size(), options_.masks.intensity_threshold_dn));
  }

  // Depth and consistency.
  DepthStageResult depth = depth_.Run(image_views, mask_views);
  s.num_pods = depth.summary.pods.size();
  for (const PodDepthSummary& pod : depth.summary.pods) {
    if (pod.samples > 0) ++s.num_pods_with_depth;
    if (!pod.note.empty()) s.notes.push_back(pod.pod + ": " + pod.note);
  }
  s.depth_samples = depth.summary.consistency.input_samples > 0
                        ? depth.summary.consistency.input_samples
                        : depth.summary.samples;
  s.consistent_samples = depth.summary.samples;
  s.depth_seconds = depth.summary.stereo_seconds;
  s.consistency_seconds = depth.summary.consistency_seconds;
  if (s.consistent_samples == 0) {
    throw FailedPrecondition(fmt::format("no depth from any of the {} pods ({}):\n{}", s.num_pods,
                                         fmt::join(s.notes, "; "), depth.summary.FullReport()));
  }

  // Fusion, meshing, cleanup.
  const FusionOptions fused_options = options_.FusionOptionsFor(rig_);
  FusionResult fused = FuseDepthMaps(rig_, depth.depth_maps, fused_options);
  s.fusion_seconds = fused.summary.tsdf.seconds;
  s.meshing_seconds = fused.summary.marching.seconds;
  s.cleanup_seconds = fused.summary.cleanup.seconds;
  s.watertight = fused.summary.watertight();
  s.cap_height_m = fused_options.cap_height_m;
  result.mesh = std::move(fused.mesh);
  s.num_vertices = result.mesh.n_vertices();
  s.num_faces = result.mesh.n_faces();
  s.total_seconds = SecondsSince(start);
  FOOTSCAN_LOG_DEBUG("recon", "{}", s.BriefReport());
  return result;
}

FramesetRecon ReconstructFrameset(const Rig& rig, const std::vector<CameraImage>& images,
                                  const ReconOptions& options) {
  return ReconPipeline(rig, options).Reconstruct(images);
}

}  // namespace footscan
