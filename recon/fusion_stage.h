// The fusion stage of per-frameset reconstruction (docs/reconstruction-fusion.md): the depth
// stage's oriented world points of every pod -> TSDF (recon/tsdf.h) -> marching tetrahedra
// (recon/marching_cubes.h) -> OpenMesh cleanup (recon/mesh_cleanup.h): one mesh in metres in the
// world frame, nothing below the glass top, closed at the glass where the sole touches it.
//
//   const FusionResult fused = FuseDepthMaps(rig, depth_maps, FusionOptions{});
//   WriteMesh("frame.ply", fused.mesh);
//   FOOTSCAN_LOG_INFO("recon", "{}", fused.summary.BriefReport());
//
// The COLMAP backend (recon/colmap_backend.h) takes the same input and returns the same result.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "core/mesh.h"
#include "recon/depth_map.h"
#include "recon/glass_contact.h"
#include "recon/glass_snap.h"
#include "recon/marching_cubes.h"
#include "recon/mesh_cleanup.h"
#include "recon/tsdf.h"

namespace footscan {

struct FusionOptions {
  TsdfOptions tsdf;                // voxel size, band, scan volume
  int mesh_step_voxels = 2;        // mesh the field on every voxel (1) or a 2x coarser lattice
                                   // (2: 4x fewer triangles, decimation 6x faster), {1, 2}
  GlassContactOptions contact;     // the surface exactly on the glass where the cameras under
                                   // it see the sole touch it (with tsdf.glass_floor only)
  GlassSnapOptions snap;           // the mesh's underside onto the glass up to the contact rim
                                   // (with tsdf.glass_floor only)
  MarchingCubesOptions marching;   // weight below which a voxel counts as unobserved
  MeshCleanupOptions cleanup;      // components, holes, decimation, glass clamp
  double cap_height_m = std::numeric_limits<double>::quiet_NaN();  // cut the mesh at this
                                   // world z and close the cut with a flat cap (the top of the
                                   // scan volume, where the leg leaves it), metres; NaN: no cut
  void Check() const;
};

struct FusionSummary {
  size_t num_depth_maps = 0;
  TsdfSummary tsdf;
  GlassContactSummary contact;
  MarchingCubesSummary marching;
  size_t skipped_faces = 0;  // marching triangles OpenMesh could not add (non-manifold)
  GlassSnapSummary snap;     // before and after decimation (its time: in marching and cleanup)
  size_t cut_faces = 0;      // triangles split by the cap plane (0 without a cap)
  size_t removed_above_cap = 0;  // triangles above it
  MeshCleanupSummary cleanup;
  double seconds = 0.0;      // the whole stage
  bool watertight() const { return cleanup.boundary_loops == 0; }
  // "fusion: 6 depth maps -> 79998 faces, watertight, 0.61 s (tsdf 0.35, marching 0.09, ...)"
  std::string BriefReport() const;
  std::string FullReport() const;
};

struct FusionResult {
  TriMesh mesh;
  FusionSummary summary;
};

// Throws InvalidArgument for bad options or a depth map naming no camera of the rig (NotFound)
// and NotFound when no depth map has a usable sample (e.g. the foot not in view).
FusionResult FuseDepthMaps(const Rig& rig, const std::vector<DepthMap>& depth_maps,
                           const FusionOptions& options);

// Checks that every depth map names a camera of the rig and that its samples are in the world
// frame the rig defines (glass top z = 0). Shared with the COLMAP backend.
void CheckDepthMapsAgainstRig(const Rig& rig, const std::vector<DepthMap>& depth_maps);

}  // namespace footscan
