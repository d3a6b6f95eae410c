// A truncated signed distance field (TSDF, Curless & Levoy, SIGGRAPH 1996) over the scan volume
// above the glass, fused from the depth stage's oriented world points (recon/depth_map.h).
//
// Layout: dense within the bounding box of the samples (clipped to `bounds_*`), voxel centres on
// a grid aligned to multiples of the voxel size in x and y; in z the first layer's centres lie
// at -voxel/2, so the glass top z = 0 is exactly half way between layers 0 and 1. Memory: 8 bytes
// per voxel (float distance + float weight) plus 4 bytes per (sample, tile) pair while
// integrating; `max_voxels` bounds it (default 64 M voxels = 512 MB; a foot at 1 mm is about
// 6 M voxels = 48 MB).
//
// Integration walks every sample's last ray segment through the truncation band around its point
// (3D DDA, Amanatides & Woo, Eurographics 1987). Each voxel visited gets the signed distance to
// the sample's tangent plane (positive in front, i.e. towards the camera; along the ray when the
// normal is unknown or grazing), clamped to the band, with weight confidence * cos(angle between
// normal and ray). The volume is cut into tiles; each tile is updated by one task from the
// samples whose band crosses it, so the result is deterministic and needs no atomics.
//
// The glass: the foot lies in z >= 0, so the field stored is that of the foot intersected with the
// half space z >= 0, max(d, -z) (Ricci's CSG on distance fields, 1973), and layer 0 (below the
// glass) is observed free space. Where the sole presses on the glass the zero crossing between
// layers 0 and 1 is then exactly z = 0 and marching closes the surface there.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

#include "recon/depth_map.h"

namespace footscan {

struct TsdfOptions {
  double voxel_size_m = 0.001;  // edge of a voxel, metres, [0.0002, 0.01]
  double truncation_voxels = 4.0;  // half width of the band around the surface, voxels, [1, 20]
  double min_cos_angle = 0.15;  // floor of cos(normal, ray) in the weight and for the plane
                                // distance (below it: distance along the ray), [0, 1]
  int tile_voxels = 16;         // tile edge for the parallel update, voxels, [4, 128]
  size_t max_voxels = 64u << 20;  // refuse volumes larger than this (memory bound), > 0
  bool glass_floor = true;        // treat z < 0 as free space and cut the field at z = 0
  Eigen::Vector3d bounds_min = Eigen::Vector3d(-0.30, -0.20, 0.0);  // scan volume, world, m
  Eigen::Vector3d bounds_max = Eigen::Vector3d(0.30, 0.20, 0.25);   // scan volume, world, m
  void Check() const;
};

struct TsdfSummary {
  size_t num_samples = 0;       // in the depth maps
  size_t num_used_samples = 0;  // finite, in the bounds, with a ray
  size_t num_voxels = 0;        // nx * ny * nz
  size_t num_observed_voxels = 0;  // weight > 0
  size_t voxel_updates = 0;
  size_t memory_bytes = 0;      // peak of the volume and the tile lists
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();
  double seconds = 0.0;
  std::string BriefReport() const;
};

// The fused field. Voxel (i, j, k) has its centre at origin + voxel_size * (i, j, k).
class TsdfVolume {
 public:
  TsdfVolume() = default;
  TsdfVolume(const Eigen::Vector3d& origin, double voxel_size_m, const Eigen::Vector3i& dims);

  const Eigen::Vector3d& origin() const { return origin_; }
  double voxel_size() const { return voxel_size_; }
  const Eigen::Vector3i& dims() const { return dims_; }
  size_t num_voxels() const { return distance_.size(); }
  size_t Index(int i, int j, int k) const {
    return (static_cast<size_t>(k) * dims_.y() + j) * dims_.x() + i;
  }
  Eigen::Vector3d Center(int i, int j, int k) const {
    return origin_ + voxel_size_ * Eigen::Vector3d(i, j, k);
  }
  // Signed distance, metres (positive outside), and accumulated weight (0 = never observed).
  float distance(size_t index) const { return distance_[index]; }
  float weight(size_t index) const { return weight_[index]; }
  std::vector<float>& distances() { return distance_; }
  std::vector<float>& weights() { return weight_; }
  const std::vector<float>& distances() const { return distance_; }
  const std::vector<float>& weights() const { return weight_; }

 private:
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double voxel_size_ = 0.001;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::vector<float> distance_;
  std::vector<float> weight_;
};

struct TsdfIntegration {
  TsdfVolume volume;
  TsdfSummary summary;
};

// Fuses the samples of all depth maps. Throws InvalidArgument for bad options, NotFound
// ("no usable depth samples ...") when no sample lies in the bounds, FailedPrecondition when the
// volume would exceed max_voxels.
TsdfIntegration IntegrateTsdf(const std::vector<DepthMap>& depth_maps, const TsdfOptions& options);

// The field on a lattice twice as coarse, for meshing: each coarse voxel is the weighted mean of
// 2 x 2 x 2 fine voxels (weight: their mean). With the glass floor the coarse layers are paired so
// that layer 0 again lies half a (coarse) voxel below the glass and the cut max(d, -z) is
// reapplied, so the contact patch stays exactly at z = 0.
TsdfVolume DownsampleTsdf(const TsdfVolume& fine, bool glass_floor);

}  // namespace footscan
