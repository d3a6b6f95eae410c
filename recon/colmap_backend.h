// The COLMAP backend (docs/reconstruction-fusion.md): the depth stage's samples written as a COLMAP
// 3.8 dense workspace, fused with `colmap stereo_fusion` and meshed with `colmap poisson_mesher`
// (both run on the CPU as subprocesses), the mesh read back. For comparison with our own fusion and
// for interop (the workspace opens in COLMAP's GUI).
//
// Workspace (COLMAP's layout, "undistorted" dense format):
//   images/<pod>.png                      mid-grey 8-bit images (fusion only takes colours from them)
//   sparse/cameras.txt images.txt points3D.txt   PINHOLE cameras, one image per pod, no points
//   stereo/depth_maps/<pod>.png.geometric.bin    float32 depth (z in the view), 0 = none
//   stereo/normal_maps/<pod>.png.geometric.bin   float32 unit normals in the view's frame
//   stereo/fusion.cfg                     the image names to fuse
// Each view is a virtual pinhole: the reference camera's pose and undistorted focal lengths and
// principal point, without distortion and, for cameras under the glass, without the plate. Every
// sample is splatted into its view: the world point is projected with the virtual pinhole, and the
// depth stored at the nearest pixel is the one whose back-projection through that pixel's centre
// lands on the sample's tangent plane, so COLMAP's back-projection reproduces the world surface
// exactly, refraction included. The .bin arrays are COLMAP's mvs::Mat: an ASCII header
// "width&height&channels&" followed by little-endian float32 values, channel after channel, each
// channel row after row.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "core/mesh.h"
#include "recon/depth_map.h"
#include "recon/mesh_cleanup.h"

namespace footscan {

// A float array in COLMAP's mvs::Mat layout.
struct ColmapArray {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<float> data;  // (channel * height + row) * width + col
  float& at(int row, int col, int channel = 0) {
    return data[(static_cast<size_t>(channel) * height + row) * width + col];
  }
  float at(int row, int col, int channel = 0) const {
    return data[(static_cast<size_t>(channel) * height + row) * width + col];
  }
};
void WriteColmapArray(const std::filesystem::path& path, const ColmapArray& array);
// Throws IoError (cannot open) or ParseError naming the file (bad header, short data).
ColmapArray ReadColmapArray(const std::filesystem::path& path);

struct ColmapBackendOptions {
  std::string colmap_executable = "colmap";  // found on PATH unless a path is given
  std::filesystem::path workspace_dir;  // empty: a fresh temporary directory, removed afterwards
  bool keep_workspace = false;          // keep the temporary workspace (for inspection)
  int min_num_pixels = 1;        // StereoFusion.min_num_pixels: one view per pod, >= 1
  double max_reproj_error_px = 2.0;    // StereoFusion.max_reproj_error, > 0
  double max_depth_error = 0.01;       // StereoFusion.max_depth_error (relative), > 0
  double max_normal_error_deg = 10.0;  // StereoFusion.max_normal_error, > 0
  int poisson_depth = 11;              // PoissonMeshing.depth (octree levels), [5, 16]
  double poisson_trim = 7.0;           // PoissonMeshing.trim (density), >= 0
  MeshCleanupOptions cleanup;          // applied to COLMAP's mesh as to ours
  void Check() const;
};

struct ColmapBackendSummary {
  size_t num_views = 0;
  size_t splatted_pixels = 0;
  size_t fused_points = 0;       // in COLMAP's fused.ply
  size_t poisson_faces = 0;      // before cleanup
  MeshCleanupSummary cleanup;
  double write_seconds = 0.0;    // workspace
  double fusion_seconds = 0.0;   // colmap stereo_fusion
  double poisson_seconds = 0.0;  // colmap poisson_mesher
  double read_seconds = 0.0;     // mesh read and cleanup
  double seconds = 0.0;          // all of it
  std::filesystem::path workspace;  // where it ran (gone unless kept)
  std::string BriefReport() const;
};

struct ColmapResult {
  TriMesh mesh;
  ColmapBackendSummary summary;
};

// Writes the workspace for the depth maps into `dir` (created). Returns the number of splatted
// pixels. Throws NotFound for a depth map naming no camera of the rig.
size_t WriteColmapWorkspace(const Rig& rig, const std::vector<DepthMap>& depth_maps,
                            const std::filesystem::path& dir);

// The whole backend. Throws Error with the command, its exit status and the end of its log when
// COLMAP fails or is missing ("install it with tools/install-deps.sh"), NotFound when there are no
// samples or COLMAP fuses no point.
ColmapResult RunColmapBackend(const Rig& rig, const std::vector<DepthMap>& depth_maps,
                              const ColmapBackendOptions& options);

}  // namespace footscan
