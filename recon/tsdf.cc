#include "recon/tsdf.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {
namespace {

using Clock = std::chrono::steady_clock;

bool Usable(const DepthSample& s, const TsdfOptions& options) {
  if (!s.point_in_world.allFinite() || !s.ray_direction.allFinite()) return false;
  if (!(s.confidence > 0.0f)) return false;
  if (std::abs(s.ray_direction.squaredNorm() - 1.0f) > 1e-3f) return false;
  const Eigen::Vector3d p = s.point_in_world.cast<double>();
  const double slack = options.voxel_size_m;
  return (p.array() >= options.bounds_min.array() - slack).all() &&
         (p.array() <= options.bounds_max.array() + slack).all();
}

// The voxel grid covering the samples' bands, clipped to the bounds.
TsdfVolume MakeVolume(const std::vector<const DepthSample*>& samples, const TsdfOptions& options) {
  const double voxel = options.voxel_size_m;
  const double margin = (options.truncation_voxels + 2.0) * voxel;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector3d hi = -lo;
  for (const DepthSample* s : samples) {
    lo = lo.cwiseMin(s->point_in_world.cast<double>());
    hi = hi.cwiseMax(s->point_in_world.cast<double>());
  }
  lo = (lo.array() - margin).cwiseMax(options.bounds_min.array());
  hi = (hi.array() + margin).cwiseMin(options.bounds_max.array());
  Eigen::Vector3d origin;
  origin.x() = std::floor(lo.x() / voxel) * voxel;
  origin.y() = std::floor(lo.y() / voxel) * voxel;
  // Layer 0 straddles nothing: its centres are at -voxel/2, just below the glass top.
  origin.z() = options.glass_floor ? -0.5 * voxel : std::floor(lo.z() / voxel) * voxel;
  const Eigen::Vector3i dims = ((hi - origin) / voxel).array().ceil().cast<int>() + 1;
  const double count = static_cast<double>(dims.x()) * dims.y() * dims.z();
  if (count > static_cast<double>(options.max_voxels)) {
    throw FailedPrecondition(fmt::format(
        "TSDF volume of {} x {} x {} voxels ({:.0f} M) exceeds TsdfOptions::max_voxels = {}: "
        "the samples spread over [{:.3f}, {:.3f}] x [{:.3f}, {:.3f}] x [{:.3f}, {:.3f}] m; "
        "tighten bounds_min/bounds_max, mask the depth maps or raise voxel_size_m",
        dims.x(), dims.y(), dims.z(), count / 1e6, options.max_voxels, lo.x(), hi.x(), lo.y(),
        hi.y(), lo.z(), hi.z()));
  }
  return TsdfVolume(origin, voxel, dims);
}

// Updates the voxels of one tile [tile_lo, tile_hi) from one sample's band (3D DDA).
size_t IntegrateSample(const DepthSample& s, const TsdfOptions& options,
                       const Eigen::Vector3i& tile_lo, const Eigen::Vector3i& tile_hi,
                       TsdfVolume& volume) {
  const double voxel = volume.voxel_size();
  const double trunc = options.truncation_voxels * voxel;
  const Eigen::Vector3d p = s.point_in_world.cast<double>();
  const Eigen::Vector3d dir = s.ray_direction.cast<double>();
  const Eigen::Vector3d n = s.normal_in_world.cast<double>();
  const double cos_angle = n.squaredNorm() > 0.5 ? -n.dot(dir) : 0.0;
  const bool use_plane = cos_angle >= options.min_cos_angle;
  const float w = static_cast<float>(
      s.confidence * (n.squaredNorm() > 0.5 ? std::max(cos_angle, options.min_cos_angle) : 0.5));
  // Segment from the front of the band to its back, in voxel coordinates.
  const Eigen::Vector3d start = (p - trunc * dir - volume.origin()) / voxel;
  const double length = 2.0 * trunc / voxel;
  Eigen::Vector3i cell = (start.array() + 0.5).floor().cast<int>();
  Eigen::Vector3i step;
  Eigen::Vector3d t_max, t_delta;
  for (int a = 0; a < 3; ++a) {
    step[a] = dir[a] > 0 ? 1 : -1;
    const double boundary = cell[a] + (dir[a] > 0 ? 0.5 : -0.5);
    const double inv = std::abs(dir[a]) > 1e-12 ? 1.0 / std::abs(dir[a]) : 1e30;
    t_max[a] = std::abs(boundary - start[a]) * inv;
    t_delta[a] = inv;
  }
  size_t updates = 0;
  double t = 0.0;
  while (t <= length) {
    if ((cell.array() >= tile_lo.array()).all() && (cell.array() < tile_hi.array()).all()) {
      const Eigen::Vector3d c = volume.Center(cell.x(), cell.y(), cell.z());
      const double d = use_plane ? (c - p).dot(n) : (p - c).dot(dir);
      if (d >= -trunc) {
        const size_t index = volume.Index(cell.x(), cell.y(), cell.z());
        float& f = volume.distances()[index];
        float& weight = volume.weights()[index];
        const float dc = static_cast<float>(std::min(d, trunc));
        f = (f * weight + dc * w) / (weight + w);
        weight += w;
        ++updates;
      }
    }
    int a = 0;
    if (t_max[1] < t_max[a]) a = 1;
    if (t_max[2] < t_max[a]) a = 2;
    t = t_max[a];
    t_max[a] += t_delta[a];
    cell[a] += step[a];
  }
  return updates;
}

// The tiles a sample's band touches (tile coordinates, inclusive).
void TileRange(const DepthSample& s, const TsdfVolume& volume, const TsdfOptions& options,
               const Eigen::Vector3i& num_tiles, Eigen::Vector3i& lo, Eigen::Vector3i& hi) {
  const double voxel = volume.voxel_size();
  const double trunc = options.truncation_voxels * voxel;
  const Eigen::Vector3d p = s.point_in_world.cast<double>();
  const Eigen::Vector3d dir = s.ray_direction.cast<double>();
  const Eigen::Vector3d a = (p - trunc * dir - volume.origin()) / voxel;
  const Eigen::Vector3d b = (p + trunc * dir - volume.origin()) / voxel;
  const Eigen::Vector3d vlo = a.cwiseMin(b).array() - 1.0, vhi = a.cwiseMax(b).array() + 1.0;
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::clamp(static_cast<int>(std::floor(vlo[k] / options.tile_voxels)), 0,
                       num_tiles[k] - 1);
    hi[k] = std::clamp(static_cast<int>(std::floor(vhi[k] / options.tile_voxels)), 0,
                       num_tiles[k] - 1);
  }
}

// Applies the glass: layer 0 is free space, the field above is max(d, -z).
void ApplyGlassFloor(TsdfVolume& volume, float floor_weight) {
  const Eigen::Vector3i& dims = volume.dims();
  const float half = static_cast<float>(0.5 * volume.voxel_size());
  ParallelFor(0, static_cast<size_t>(dims.z()), [&](size_t k) {
    for (int j = 0; j < dims.y(); ++j) {
      for (int i = 0; i < dims.x(); ++i) {
        const size_t index = volume.Index(i, j, static_cast<int>(k));
        if (k == 0) {
          volume.distances()[index] = half;
          volume.weights()[index] = std::max(volume.weights()[index], floor_weight);
        } else if (volume.weights()[index] > 0.0f) {
          const float z = static_cast<float>(volume.Center(i, j, static_cast<int>(k)).z());
          volume.distances()[index] = std::max(volume.distances()[index], -z);
        }
      }
    }
  });
}

}  // namespace

void TsdfOptions::Check() const {
  OptionChecker check("TsdfOptions");
  check.InRange("voxel_size_m", voxel_size_m, 0.0002, 0.01);
  check.InRange("truncation_voxels", truncation_voxels, 1.0, 20.0);
  check.InRange("min_cos_angle", min_cos_angle, 0.0, 1.0);
  check.InRange("tile_voxels", tile_voxels, 4, 128);
  check.Greater("max_voxels", max_voxels, size_t{0});
  check.That("bounds_max", fmt::format("({}, {}, {})", bounds_max.x(), bounds_max.y(),
                                       bounds_max.z()),
             (bounds_max.array() > bounds_min.array()).all(), "must exceed bounds_min on every axis");
  check.That("bounds_min.z", bounds_min.z(), !glass_floor || bounds_min.z() >= 0.0,
             "must be >= 0 with glass_floor (nothing of the foot is below the glass top)");
}

std::string TsdfSummary::BriefReport() const {
  return fmt::format(
      "TSDF {}x{}x{} voxels ({:.1f} M, {:.1f} M observed, {:.0f} MB) from {} of {} samples, "
      "{:.1f} M updates in {:.3f} s",
      dims.x(), dims.y(), dims.z(), num_voxels / 1e6, num_observed_voxels / 1e6,
      memory_bytes / 1048576.0, num_used_samples, num_samples, voxel_updates / 1e6, seconds);
}

TsdfVolume::TsdfVolume(const Eigen::Vector3d& origin, double voxel_size_m,
                       const Eigen::Vector3i& dims)
    : origin_(origin), voxel_size_(voxel_size_m), dims_(dims) {
  const size_t count = static_cast<size_t>(dims.x()) * dims.y() * dims.z();
  distance_.assign(count, 0.0f);
  weight_.assign(count, 0.0f);
}

TsdfIntegration IntegrateTsdf(const std::vector<DepthMap>& depth_maps,
                              const TsdfOptions& options) {
  options.Check();
  const auto t0 = Clock::now();
  TsdfIntegration result;
  TsdfSummary& summary = result.summary;
  std::vector<const DepthSample*> samples;
  for (const DepthMap& map : depth_maps) {
    summary.num_samples += map.samples.size();
    for (const DepthSample& s : map.samples) {
      if (Usable(s, options)) samples.push_back(&s);
    }
  }
  summary.num_used_samples = samples.size();
  if (samples.empty()) {
    throw NotFound(fmt::format(
        "no usable depth samples among {} in {} depth maps: none is finite, has a unit ray "
        "direction and confidence > 0 and lies in the scan volume TsdfOptions::bounds_min/max; "
        "is the foot in view and the depth stage's mask right?",
        summary.num_samples, depth_maps.size()));
  }
  result.volume = MakeVolume(samples, options);
  TsdfVolume& volume = result.volume;

  // Bin samples into tiles: count, prefix sum, fill, then sort each tile for determinism.
  const Eigen::Vector3i num_tiles =
      (volume.dims().array() + options.tile_voxels - 1) / options.tile_voxels;
  const size_t tile_count = static_cast<size_t>(num_tiles.prod());
  auto tile_index = [&](int x, int y, int z) {
    return (static_cast<size_t>(z) * num_tiles.y() + y) * num_tiles.x() + x;
  };
  std::vector<std::atomic<uint32_t>> counts(tile_count + 1);
  auto for_each_tile = [&](size_t s, const auto& function) {
    Eigen::Vector3i lo, hi;
    TileRange(*samples[s], volume, options, num_tiles, lo, hi);
    for (int z = lo.z(); z <= hi.z(); ++z)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int x = lo.x(); x <= hi.x(); ++x) function(tile_index(x, y, z));
  };
  ParallelFor(0, samples.size(), [&](size_t s) {
    for_each_tile(s, [&](size_t t) { counts[t + 1].fetch_add(1, std::memory_order_relaxed); });
  }, 4096);
  std::vector<size_t> offsets(tile_count + 1, 0);
  for (size_t t = 0; t < tile_count; ++t) offsets[t + 1] = offsets[t] + counts[t + 1].load();
  std::vector<uint32_t> binned(offsets.back());
  for (size_t t = 0; t < tile_count; ++t) counts[t].store(static_cast<uint32_t>(offsets[t]));
  ParallelFor(0, samples.size(), [&](size_t s) {
    for_each_tile(s, [&](size_t t) { binned[counts[t].fetch_add(1)] = static_cast<uint32_t>(s); });
  }, 4096);
  summary.memory_bytes = volume.num_voxels() * 2 * sizeof(float) +
                         binned.size() * sizeof(uint32_t) + tile_count * 2 * sizeof(size_t);

  std::atomic<size_t> updates{0};
  ParallelFor(0, tile_count, [&](size_t t) {
    std::sort(binned.begin() + offsets[t], binned.begin() + offsets[t + 1]);
    const int tx = static_cast<int>(t % num_tiles.x());
    const int ty = static_cast<int>((t / num_tiles.x()) % num_tiles.y());
    const int tz = static_cast<int>(t / (static_cast<size_t>(num_tiles.x()) * num_tiles.y()));
    const Eigen::Vector3i lo = Eigen::Vector3i(tx, ty, tz) * options.tile_voxels;
    const Eigen::Vector3i hi = (lo.array() + options.tile_voxels).cwiseMin(volume.dims().array());
    size_t local = 0;
    for (size_t b = offsets[t]; b < offsets[t + 1]; ++b) {
      local += IntegrateSample(*samples[binned[b]], options, lo, hi, volume);
    }
    updates.fetch_add(local, std::memory_order_relaxed);
  });
  summary.voxel_updates = updates.load();
  if (options.glass_floor) ApplyGlassFloor(volume, 1.0f);

  summary.dims = volume.dims();
  summary.num_voxels = volume.num_voxels();
  summary.num_observed_voxels = static_cast<size_t>(
      std::count_if(volume.weights().begin(), volume.weights().end(),
                    [](float w) { return w > 0.0f; }));
  summary.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  FOOTSCAN_LOG_DEBUG("recon", "{}", summary.BriefReport());
  return result;
}

TsdfVolume DownsampleTsdf(const TsdfVolume& fine, bool glass_floor) {
  const double h = fine.voxel_size();
  const Eigen::Vector3i& n = fine.dims();
  // Fine layers 2K - 1 and 2K make coarse layer K with the floor (z centre (2K - 1) h);
  // without the floor, fine layers 2K and 2K + 1.
  const int shift = glass_floor ? 1 : 0;
  const Eigen::Vector3i dims(n.x() / 2, n.y() / 2, (n.z() + shift) / 2);
  const Eigen::Vector3d origin =
      fine.origin() + Eigen::Vector3d(0.5 * h, 0.5 * h, glass_floor ? -0.5 * h : 0.5 * h);
  TsdfVolume coarse(origin, 2.0 * h, dims.cwiseMax(1));
  ParallelFor(0, static_cast<size_t>(dims.z()), [&](size_t kk) {
    const int K = static_cast<int>(kk);
    for (int J = 0; J < dims.y(); ++J) {
      for (int I = 0; I < dims.x(); ++I) {
        double sum_wd = 0.0, sum_w = 0.0;
        for (int c = 0; c < 8; ++c) {
          const int i = 2 * I + (c & 1), j = 2 * J + ((c >> 1) & 1);
          const int k = 2 * K - shift + (c >> 2);
          if (k < 0 || k >= n.z()) continue;
          const size_t index = fine.Index(i, j, k);
          sum_wd += static_cast<double>(fine.weight(index)) * fine.distance(index);
          sum_w += fine.weight(index);
        }
        const size_t index = coarse.Index(I, J, K);
        if (glass_floor && K == 0) {
          coarse.distances()[index] = static_cast<float>(h);  // half a coarse voxel below
          coarse.weights()[index] = std::max(static_cast<float>(sum_w / 8.0), 1.0f);
        } else if (sum_w > 0.0) {
          double d = sum_wd / sum_w;
          if (glass_floor) d = std::max(d, -coarse.Center(I, J, K).z());
          coarse.distances()[index] = static_cast<float>(d);
          coarse.weights()[index] = static_cast<float>(sum_w / 8.0);
        }
      }
    }
  });
  return coarse;
}

}  // namespace footscan
