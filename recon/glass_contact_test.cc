// ApplyGlassContact (recon/glass_contact.h): the columns where the cameras under the glass see
// the sole on the glass get the glass top's field in layer 1; the others keep theirs.
#include "recon/glass_contact.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace footscan {
namespace {

constexpr double kVoxel = 0.002;

// A 6 x 4 x 3 glass-floor lattice (layer 0 at -voxel/2) with a rounded-off first layer.
TsdfVolume RoundedVolume() {
  TsdfVolume volume(Eigen::Vector3d(0.0, 0.0, -0.5 * kVoxel), kVoxel, Eigen::Vector3i(6, 4, 3));
  for (size_t i = 0; i < volume.num_voxels(); ++i) {
    volume.distances()[i] = -0.0004f;
    volume.weights()[i] = 2.0f;
  }
  return volume;
}

DepthSample Sample(double x, double y, double z, bool under_glass) {
  DepthSample s;
  s.point_in_world = Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y),
                                     static_cast<float>(z));
  s.ray_direction = under_glass ? Eigen::Vector3f(0, 0, 1) : Eigen::Vector3f(0, 0, -1);
  s.ray_origin_in_world = under_glass ? Eigen::Vector3f(s.point_in_world.x(), s.point_in_world.y(), 0)
                                      : Eigen::Vector3f(0, 0, 0.5f);
  return s;
}

// n samples at column (i, j) at height z.
void AddSamples(DepthMap& map, int i, int j, double z, int n, bool under_glass = true) {
  for (int k = 0; k < n; ++k) {
    map.samples.push_back(Sample(i * kVoxel + 0.00009 * k, j * kVoxel - 0.00009 * k, z, under_glass));
  }
}

TEST(GlassContactTest, ContactColumnsGetTheGlassField) {
  TsdfVolume volume = RoundedVolume();
  DepthMap map;
  AddSamples(map, 1, 1, 0.00005, 5);   // on the glass: contact
  AddSamples(map, 2, 1, -0.0005, 5);   // noise 0.5 mm below the glass: contact
  AddSamples(map, 3, 1, 0.00005, 3);   // too few
  AddSamples(map, 4, 2, 0.00005, 4);   // 4 on the glass against 6 lifted: not
  AddSamples(map, 4, 2, 0.0008, 6);
  AddSamples(map, 5, 3, 0.00005, 8, /*under_glass=*/false);  // seen from above: no vote
  const GlassContactSummary summary = ApplyGlassContact({map}, GlassContactOptions{}, volume);
  EXPECT_EQ(summary.contact_columns, 2u);
  EXPECT_EQ(summary.changed_voxels, 2u);
  EXPECT_EQ(summary.glass_samples, 5u + 5u + 3u + 10u);
  EXPECT_NEAR(summary.contact_area_m2, 2 * kVoxel * kVoxel, 1e-12);
  for (int j = 0; j < 4; ++j) {
    for (int i = 0; i < 6; ++i) {
      const bool contact = j == 1 && (i == 1 || i == 2);
      // Layer 1 at z = +1 mm: the glass top's field there is -1 mm; layer 0 at +1 mm below.
      EXPECT_FLOAT_EQ(volume.distance(volume.Index(i, j, 1)), contact ? -0.001f : -0.0004f)
          << i << " " << j;
      EXPECT_FLOAT_EQ(volume.distance(volume.Index(i, j, 2)), -0.0004f);
    }
  }
}

TEST(GlassContactTest, DisabledChangesNothingAndBadInputIsRefused) {
  TsdfVolume volume = RoundedVolume();
  DepthMap map;
  AddSamples(map, 1, 1, 0.0, 10);
  GlassContactOptions off;
  off.enabled = false;
  EXPECT_EQ(ApplyGlassContact({map}, off, volume).contact_columns, 0u);
  EXPECT_FLOAT_EQ(volume.distance(volume.Index(1, 1, 1)), -0.0004f);

  GlassContactOptions bad;
  bad.window_m = bad.max_height_m;
  EXPECT_THROW(ApplyGlassContact({map}, bad, volume), InvalidArgument);
  TsdfVolume no_floor(Eigen::Vector3d::Zero(), kVoxel, Eigen::Vector3i(4, 4, 3));
  EXPECT_THROW(ApplyGlassContact({map}, GlassContactOptions{}, no_floor), InvalidArgument);
}

}  // namespace
}  // namespace footscan
