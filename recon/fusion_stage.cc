#include "recon/fusion_stage.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"
#include "recon/mesh_cap.h"

namespace footscan {

void FusionOptions::Check() const {
  tsdf.Check();
  contact.Check();
  snap.Check();
  OptionChecker("FusionOptions")
      .That("mesh_step_voxels", mesh_step_voxels, mesh_step_voxels == 1 || mesh_step_voxels == 2,
            "must be 1 or 2");
  marching.Check();
  cleanup.Check();
  if (!std::isnan(cap_height_m)) {
    OptionChecker("FusionOptions")
        .That("cap_height_m", cap_height_m,
              cap_height_m > tsdf.bounds_min.z() && cap_height_m <= tsdf.bounds_max.z(),
              "must lie in the scan volume (tsdf.bounds_min.z, tsdf.bounds_max.z] or be NaN");
  }
}

std::string FusionSummary::BriefReport() const {
  return fmt::format(
      "fusion: {} depth maps -> {} faces, {}, {:.3f} s (tsdf {:.3f}, marching {:.3f}, cleanup "
      "{:.3f})",
      num_depth_maps, cleanup.output_faces,
      watertight() ? "watertight" : fmt::format("{} boundary loops", cleanup.boundary_loops),
      seconds, tsdf.seconds, marching.seconds, cleanup.seconds);
}

std::string FusionSummary::FullReport() const {
  return fmt::format(
      "{}\n  {}\n  {}\n  {}, {} triangles skipped, {} cut and {} removed at the cap\n  {}\n  {}",
      BriefReport(), tsdf.BriefReport(), contact.BriefReport(), marching.BriefReport(),
      skipped_faces, cut_faces, removed_above_cap, snap.BriefReport(), cleanup.BriefReport());
}

void CheckDepthMapsAgainstRig(const Rig& rig, const std::vector<DepthMap>& depth_maps) {
  for (const DepthMap& map : depth_maps) {
    const RigCamera& camera = rig.Camera(map.camera_id);  // NotFound names the ids there are
    if (map.width != camera.width || map.height != camera.height) {
      throw InvalidArgument(fmt::format(
          "depth map of camera {} ({}): size {} x {} px differs from the rig's {} x {} px; was it "
          "computed with another calibration?",
          map.camera_id, camera.name, map.width, map.height, camera.width, camera.height));
    }
  }
  if (rig.plate && (std::abs(rig.plate->offset_m) > 1e-9 ||
                    (rig.plate->normal - Eigen::Vector3d::UnitZ()).norm() > 1e-9)) {
    throw InvalidArgument(fmt::format(
        "rig '{}': the glass top must be the plane z = 0 with normal +z (the world frame of "
        "ARCHITECTURE.md), got offset {} m and normal ({}, {}, {}); re-express the calibration",
        rig.name, rig.plate->offset_m, rig.plate->normal.x(), rig.plate->normal.y(),
        rig.plate->normal.z()));
  }
}

FusionResult FuseDepthMaps(const Rig& rig, const std::vector<DepthMap>& depth_maps,
                           const FusionOptions& options) {
  options.Check();
  CheckDepthMapsAgainstRig(rig, depth_maps);
  const auto t0 = std::chrono::steady_clock::now();
  FusionResult result;
  FusionSummary& s = result.summary;
  s.num_depth_maps = depth_maps.size();
  TsdfIntegration fused = IntegrateTsdf(depth_maps, options.tsdf);
  s.tsdf = fused.summary;
  if (options.mesh_step_voxels == 2) {
    const auto t_down = std::chrono::steady_clock::now();
    fused.volume = DownsampleTsdf(fused.volume, options.tsdf.glass_floor);
    s.tsdf.seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_down).count();
  }
  if (options.tsdf.glass_floor) {
    const auto t_contact = std::chrono::steady_clock::now();
    s.contact = ApplyGlassContact(depth_maps, options.contact, fused.volume);
    s.tsdf.seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_contact).count();
  }
  IsoSurface surface = ExtractIsoSurface(fused.volume, options.marching);
  fused.volume = TsdfVolume();  // release the volume before meshing
  s.marching = surface.summary;
  const auto t_build = std::chrono::steady_clock::now();
  if (!std::isnan(options.cap_height_m)) {
    CutMesh cut = CutMeshAbove(surface.vertices, surface.faces, options.cap_height_m);
    surface.vertices = std::move(cut.vertices);
    surface.faces = std::move(cut.faces);
    s.cut_faces = cut.cut_faces;
    s.removed_above_cap = cut.removed_faces;
  }
  BuiltMesh built = BuildMesh(surface.vertices, surface.faces);
  s.skipped_faces = built.skipped_faces;
  const double build_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_build).count();
  s.marching.seconds += build_seconds;
  // The underside onto the glass up to the rim the cameras under it see: before decimation
  // with the rim edges split (the quadrics then keep the flat patch and its edge), and again
  // after it for the vertices decimation moved (recon/glass_snap.h).
  GlassContactMap contact_map;
  if (options.tsdf.glass_floor && options.snap.enabled) {
    const auto t_snap = std::chrono::steady_clock::now();
    contact_map = GlassContactMap(depth_maps, options.snap);
    s.snap = SnapToGlassContact(built.mesh, contact_map, options.snap, /*split_rim=*/true);
    s.snap.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_snap).count();
    s.marching.seconds += s.snap.seconds;
  }
  MeshCleanupOptions cleanup = options.cleanup;
  cleanup.glass_z_m = 0.0;
  cleanup.cap_height_m = options.cap_height_m;
  CleanedMesh cleaned = CleanupMesh(std::move(built.mesh), cleanup);
  s.cleanup = cleaned.summary;
  if (!contact_map.empty()) {
    const GlassSnapSummary after =
        SnapToGlassContact(cleaned.mesh, contact_map, options.snap, /*split_rim=*/false);
    s.snap.snapped_vertices += after.snapped_vertices;
    s.snap.kept_vertices += after.kept_vertices;
    s.snap.seconds += after.seconds;
    s.cleanup.seconds += after.seconds;
  }
  result.mesh = std::move(cleaned.mesh);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  FOOTSCAN_LOG_DEBUG("recon", "{}", s.FullReport());
  return result;
}

}  // namespace footscan
