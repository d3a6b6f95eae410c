// Per-frameset reconstruction (issue 8, docs/reconstruction.md): the images of one frameset and
// the rig calibration in, one mesh in metres in the world frame out.
//
//   masks        ForegroundMask per camera (recon/foreground_mask.h): background difference
//                where a background frame is given, an intensity threshold otherwise
//   depth        per stereo pod, rectified SGBM, exact re-triangulation through the glass
//   consistency  multi-view depth and reprojection tests (recon/depth_stage.h runs both)
//   fusion       TSDF over the scan volume (recon/fusion_stage.h), or COLMAP's fusion
//   meshing      marching on the TSDF
//   cleanup      largest component, holes, decimation, normals, nothing below the glass top
//
// A ReconPipeline is built once per rig (rectification maps: about 0.1 s per pod) and then
// reconstructs any number of framesets; Reconstruct() is thread-safe. Every stage's time and
// counts land in the FramesetReconSummary.
//
//   const ReconPipeline pipeline(rig, ReconOptions{});
//   FramesetRecon recon = pipeline.Reconstruct(images);
//   WriteMesh("000000.ply", recon.mesh);
#pragma once

#include <nlohmann/json.hpp>

#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/rig.h"
#include "core/image.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/types.h"
#include "recon/depth_stage.h"
#include "recon/foreground_mask.h"
#include "recon/fusion_stage.h"

namespace footscan {

enum class ReconBackend { kOurs };

std::string_view ReconBackendName(ReconBackend backend);  // "ours"
std::optional<ReconBackend> ParseReconBackend(std::string_view name);

struct ReconOptions {
  ReconBackend backend = ReconBackend::kOurs;  // fusion and meshing implementation
  bool refraction = true;  // false: cameras under the glass as plain pinholes (wrong by
                           // millimetres; for comparisons only)
  ScanVolume volume;       // where the foot can be, world, metres: bounds the disparity
                           // search and the TSDF (depth.rectification.volume and
                           // fusion.tsdf.bounds_* are set from it)
  double cap_height_m = std::numeric_limits<double>::quiet_NaN();  // off by default until
                           // the side gaps are filled (docs/reconstruction.md); 0.09 for the
                           // simulated foot. The mesh is cut at this world z and the cut closed with a
                           // flat cap (a watertight foot and ankle): below the top of the
                           // SUPR-Foot model (about 0.1 m above the glass; the simulated
                           // foot's top edge lies at 0.098-0.111 m over the rocking sequence),
                           // metres, (volume.min.z, volume.max.z]; NaN: no cut (the mesh ends
                           // where the views do, open)
  bool use_masks = true;   // restrict matching to the foreground masks
  ForegroundMaskOptions masks;
  DepthStageOptions depth;  // stereo and consistency (volume and refraction: see above)
  FusionOptions fusion;     // TSDF, marching, cleanup; the glass floor and the clamp onto the
                            // glass are on exactly when the rig has a plate
  void Check() const;  // throws InvalidArgument naming the field

  // The stage options with the fields above applied.
  DepthStageOptions DepthOptions() const;
  FusionOptions FusionOptionsFor(const Rig& rig) const;
};

// One camera's frame of a frameset.
struct CameraImage {
  camera_id_t camera_id = 0;
  Image image;  // 8-bit mono, the rig camera's size
};

// Times in seconds; counts of the frameset's data at each stage.
struct FramesetReconSummary {
  ReconBackend backend = ReconBackend::kOurs;
  bool refraction = true;          // ReconOptions::refraction it was made with
  size_t num_images = 0;
  size_t mask_pixels = 0;          // foreground pixels over all cameras
  size_t num_pods = 0;
  size_t num_pods_with_depth = 0;
  size_t depth_samples = 0;        // before the consistency filter
  size_t consistent_samples = 0;   // after it (fused)
  size_t num_vertices = 0;
  size_t num_faces = 0;
  bool watertight = false;
  double cap_height_m = std::numeric_limits<double>::quiet_NaN();  // world z of the top cap
                                   // (ReconOptions::cap_top), NaN without one
  double masks_seconds = 0.0;
  double depth_seconds = 0.0;        // stereo of all pods (in parallel)
  double consistency_seconds = 0.0;
  double fusion_seconds = 0.0;       // TSDF integration
  double meshing_seconds = 0.0;      // marching
  double cleanup_seconds = 0.0;
  double total_seconds = 0.0;        // wall time of Reconstruct()
  std::vector<std::string> notes;    // pods that gave nothing, and why

  // "80000 faces (watertight) from 6 pods, 812345 samples in 1.9 s (masks 0.05, depth 1.1, ...)"
  std::string BriefReport() const;
  nlohmann::json ToJson() const;
  static FramesetReconSummary FromJson(const JsonReader& json);
};

struct FramesetRecon {
  TriMesh mesh;  // world frame, metres
  FramesetReconSummary summary;
};

class ReconPipeline {
 public:
  // Checks the options and the rig and rectifies every pod (InvalidArgument for bad options,
  // an invalid rig or a pod without exactly two cameras).
  ReconPipeline(const Rig& rig, const ReconOptions& options);

  // Reconstructs one frameset. `backgrounds` (optional, per camera): frames of the empty rig
  // for the masks. Throws InvalidArgument for an empty frameset or an empty image, NotFound
  // for an image of a camera the rig has not calibrated (or a pod camera without an image) and
  // FailedPrecondition when no camera sees a foreground (foot not in view).
  FramesetRecon Reconstruct(const std::vector<CameraImage>& images,
                            const std::vector<CameraImage>& backgrounds = {}) const;

  const Rig& rig() const { return rig_; }
  const ReconOptions& options() const { return options_; }

 private:
  Rig rig_;
  ReconOptions options_;
  DepthStage depth_;
};

// One-shot convenience: ReconPipeline(rig, options).Reconstruct(images).
FramesetRecon ReconstructFrameset(const Rig& rig, const std::vector<CameraImage>& images,
                                  const ReconOptions& options = {});

}  // namespace footscan
