// Depth maps of a known mesh as the depth stage would deliver them (recon/depth_map.h): for each
// pod's reference camera, the pixel rays (through the glass with the exact refractive model for
// cameras below it) are cast against the mesh; the hit, the last straight ray segment and the face
// normal become a DepthSample, with Gaussian noise along the ray and on the normal. Used by the
// fusion tests and benchmark, and by anyone who needs depth with a known truth.
#pragma once

#include <cstdint>
#include <vector>

#include "calib/rig.h"
#include "core/mesh.h"
#include "recon/depth_map.h"
#include "recon/mesh_distance.h"

namespace footscan {

struct SyntheticDepthOptions {
  int pixel_stride = 1;          // every n-th pixel in x and y, [1, 64]
  double depth_noise_m = 0.0;    // standard deviation along the ray, metres, >= 0
  double normal_noise_rad = 0.0;  // standard deviation of the normal's tilt, radians, >= 0
  double min_cos_angle = 0.1;    // drop grazing samples (cos(normal, ray) below), [0, 1)
  uint64_t seed = 1;             // noise
  void Check() const;
};

// A closed test surface: the ellipsoid with these semi-axes centred at (0, 0, centre_z), every
// vertex below the glass moved onto it, so it has a flat contact patch at z = 0 like a pressed
// sole (a foot-sized proxy is semi-axes (0.13, 0.05, 0.045) at centre_z 0.035). A UV mesh of
// `rings` x `segments` quads.
TriMesh PressedEllipsoid(const Eigen::Vector3d& semi_axes_m, double centre_z_m, int rings = 160,
                         int segments = 320);

// One DepthMap per pod (its first camera in rig order); cameras without a pod are skipped.
// Throws InvalidArgument for bad options or a camera below the glass in a rig without a plate.
std::vector<DepthMap> SyntheticDepthMaps(const Rig& rig, const MeshDistanceQuery& truth,
                                         const SyntheticDepthOptions& options);

}  // namespace footscan
