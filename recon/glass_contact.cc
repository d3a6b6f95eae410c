#include "recon/glass_contact.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>

#include "core/error.h"
#include "core/options.h"

namespace footscan {

void GlassContactOptions::Check() const {
  OptionChecker check("GlassContactOptions");
  check.InRange("max_height_m", max_height_m, 0.0, 0.002);
  check.Greater("window_m", window_m, max_height_m);
  check.GreaterEqual("min_samples", min_samples, 1);
}

std::string GlassContactSummary::BriefReport() const {
  return fmt::format("glass contact: {} columns ({:.1f} cm2) from {} samples near the glass, {} "
                     "voxels lowered",
                     contact_columns, 1e4 * contact_area_m2, glass_samples, changed_voxels);
}

bool IsUnderGlassSample(const DepthSample& sample) {
  return std::abs(sample.ray_origin_in_world.z()) < 1e-5f && sample.ray_direction.z() > 0.0f;
}

GlassContactSummary ApplyGlassContact(const std::vector<DepthMap>& depth_maps,
                                      const GlassContactOptions& options, TsdfVolume& volume) {
  options.Check();
  GlassContactSummary summary;
  const double voxel = volume.voxel_size();
  const Eigen::Vector3i& dims = volume.dims();
  if (std::abs(volume.origin().z() + 0.5 * voxel) > 1e-9 || dims.z() < 2) {
    throw InvalidArgument(fmt::format(
        "ApplyGlassContact: the volume's layer 0 must be centred half a voxel below the glass "
        "top (z = {:.6f} m) with at least 2 layers, got z = {:.6f} m and {} layers",
        -0.5 * voxel, volume.origin().z(), dims.z()));
  }
  if (!options.enabled) return summary;
  // Per column: samples on the glass (|z| <= max_height) and lifted (max_height < z < window).
  const size_t columns = static_cast<size_t>(dims.x()) * dims.y();
  std::vector<uint32_t> on_glass(columns, 0), lifted(columns, 0);
  for (const DepthMap& map : depth_maps) {
    for (const DepthSample& s : map.samples) {
      const float z = s.point_in_world.z();
      if (!(z < options.window_m) || !s.point_in_world.allFinite() || !IsUnderGlassSample(s)) {
        continue;
      }
      const long i = std::lround((s.point_in_world.x() - volume.origin().x()) / voxel);
      const long j = std::lround((s.point_in_world.y() - volume.origin().y()) / voxel);
      if (i < 0 || j < 0 || i >= dims.x() || j >= dims.y()) continue;
      ++summary.glass_samples;
      const size_t c = static_cast<size_t>(j) * dims.x() + static_cast<size_t>(i);
      // Noise puts half the samples of a sole in contact a little below the glass (the depth
      // stage moves them onto it or keeps them there): all of them are evidence of contact.
      if (z <= options.max_height_m) {
        ++on_glass[c];
      } else {
        ++lifted[c];
      }
    }
  }
  // Layer 1's centre lies half a voxel above the glass: the glass top's field there is -voxel/2.
  const float glass_value = static_cast<float>(-(volume.Center(0, 0, 1).z()));
  for (int j = 0; j < dims.y(); ++j) {
    for (int i = 0; i < dims.x(); ++i) {
      const size_t c = static_cast<size_t>(j) * dims.x() + static_cast<size_t>(i);
      if (on_glass[c] < static_cast<uint32_t>(options.min_samples) || on_glass[c] < lifted[c]) {
        continue;
      }
      ++summary.contact_columns;
      const size_t index = volume.Index(i, j, 1);
      if (volume.distances()[index] > glass_value || volume.weights()[index] <= 0.0f) {
        ++summary.changed_voxels;
      }
      volume.distances()[index] = glass_value;
      volume.weights()[index] = std::max(volume.weights()[index], 1.0f);
    }
  }
  summary.contact_area_m2 = static_cast<double>(summary.contact_columns) * voxel * voxel;
  return summary;
}

}  // namespace footscan
