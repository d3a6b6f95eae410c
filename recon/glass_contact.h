// Where the sole touches the glass, the fused surface is put exactly on the glass top.
//
// Why: the TSDF averages the tangent-plane distances of every sample near a voxel. At the rim of
// a contact patch the sole lifts off the glass at an angle (a convex edge of the foot), and the
// voxels just above the glass there take distances from both the flat sole (-z) and the rising
// sole (smaller in magnitude). Their mean is less negative than -z, so the zero crossing between
// the layer below the glass and the first layer above it lies above z = 0: marching rounds the
// rim off. On the simulated rocking sequence the true contact vertices within 2 mm of the rim
// had the scan at |z| median 0.13-0.44 mm, p95 0.53-1.10 mm (docs/reconstruction.md), the
// interior 0.07 mm (the clamp of noise onto the glass biases it up).
//
// What: the cameras under the glass see the sole directly. Their samples near the glass are
// binned into the x-y columns of the meshing lattice; a column where most of them lie within
// `max_height_m` of the glass top (the depth noise there: |z| median 0.13 mm) is in contact, and
// its first layer above the glass is given the value -z of that layer's centre, the field of a
// surface exactly on the glass top (with layer 0, half a voxel below the glass, at +z, the
// crossing is then at z = 0). Columns without such evidence keep the fused field.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "recon/depth_map.h"
#include "recon/tsdf.h"

namespace footscan {

struct GlassContactOptions {
  bool enabled = true;           // put the surface on the glass where the sole touches it
  double max_height_m = 0.00015;  // a sample at most this high (or below the glass top) is
                                 // on it, metres, [0, 0.002]
  double window_m = 0.002;       // samples below this height take part in the vote, metres,
                                 // > max_height_m
  int min_samples = 4;           // a column needs this many samples on the glass, >= 1
  void Check() const;            // throws InvalidArgument naming the field
};

struct GlassContactSummary {
  size_t glass_samples = 0;    // samples of cameras under the glass within window_m of it
  size_t contact_columns = 0;  // lattice columns voted in contact
  size_t changed_voxels = 0;   // first-layer voxels whose value was lowered
  double contact_area_m2 = 0.0;  // contact_columns x cell area
  std::string BriefReport() const;
};

// True for a sample of a camera under the glass: its last ray segment starts on the glass top
// (z = 0, recon/depth_map.h) and goes up.
bool IsUnderGlassSample(const DepthSample& sample);

// Votes contact per x-y column of `volume` (a glass-floor lattice: layer 0 centred half a voxel
// below the glass top) from the samples of the cameras under the glass and writes the glass
// surface into layer 1 of the contact columns. Throws InvalidArgument for bad options or a
// volume whose layer 0 is not centred at -voxel/2.
GlassContactSummary ApplyGlassContact(const std::vector<DepthMap>& depth_maps,
                                      const GlassContactOptions& options, TsdfVolume& volume);

}  // namespace footscan
