// The parametric lab rig: cameras around and under the glass plate from a handful of
// parameters (pods above and below, distances, elevations, baselines, image size, focal
// length, distortion, glass). With default options it is the default "lab" rig of
// ARCHITECTURE.md (MakeExampleLabRig(), tests/data/rigs/lab.json); the simulator adds its
// speckle projectors on top (sim/rig_layouts.h).
//
// Geometry. Above the glass, pod p of P sits at azimuth first_azimuth + p 360/P (from +x towards
// +y) and elevation e_p, `above_distance_m` from `above_target`; its two cameras are
// +-baseline/2 apart horizontally ("a" on the -side, i.e. clockwise seen from above) and both
// look at the target. Under the glass, P' pods at z = below_height_m are spread evenly along x
// over `below_span_x_m` (2 pods: under the heel and under the forefoot), cameras +-baseline/2
// apart along y, looking straight up with the foot's long axis along the image's long side.
// Camera ids count from 1, above first. Intrinsics vary slightly per camera as real lenses do:
// spread s = (id mod 5) - 2, fx = f + 6 s, fy = 1.0004 fx, cx = (w - 1)/2 + 1.5 s,
// cy = (h - 1)/2 - s, k1 = k1 + 0.004 s (vary_intrinsics = false: all equal).
#pragma once

#include "calib/rig.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace footscan {

struct LabRigOptions {
  std::string name = "lab";  // rig name
  // Above the glass.
  int above_pods = 4;              // stereo pods above, >= 0
  double above_distance_m = 0.50;  // pod centre to target, metres, > 0
  // Elevation of each pod, radians in (0, pi/2); empty: evenly from min to max.
  std::vector<double> above_elevations_rad = {0.349065850398866, 0.698131700797732,
                                              0.488692190558412, 0.593411945678072};
  double above_elevation_min_rad = 0.349065850398866;  // 20 deg, used when the list is empty
  double above_elevation_max_rad = 0.785398163397448;  // 45 deg
  double above_first_azimuth_rad = 0.785398163397448;  // 45 deg from +x
  double above_baseline_m = 0.10;                      // camera spacing within a pod, metres, >= 0
  Eigen::Vector3d above_target = Eigen::Vector3d(0.0, 0.0, 0.025);  // look-at point, world
  // Under the glass.
  int below_pods = 2;              // stereo pods under the glass, >= 0
  double below_height_m = -0.35;   // camera height, metres, < -glass thickness
  double below_baseline_m = 0.08;  // camera spacing along y, metres, >= 0
  double below_span_x_m = 0.15;    // first to last pod along x, metres, >= 0
  // Cameras.
  int width = 1280;                                                   // px, > 0
  int height = 1024;                                                  // px, > 0
  double focal_px = 1700.0;                                           // px, > 0
  double k1 = -0.06, k2 = 0.03, p1 = 0.0004, p2 = -0.0003, k3 = 0.0;  // Brown-Conrady
  bool vary_intrinsics = true;  // small per-camera spread (see above)
  double frame_rate_hz = 60.0;  // trigger rate, > 0
  // Glass plate (top at z = 0, normal +z).
  double glass_thickness_m = 0.012;  // > 0
  double glass_index = 1.52;         // > 1
  double glass_size_x_m = 0.45;      // > 0
  double glass_size_y_m = 0.30;      // > 0

  // Throws InvalidArgument naming the field ("LabRigOptions::above_pods = -1: ...").
  void Check() const;
};

// The rig the options describe (valid: Rig::Check() passes). Deterministic.
Rig MakeLabRig(const LabRigOptions& options = {});

// Unit vector from a target towards azimuth (from +x towards +y) and elevation, radians.
Eigen::Vector3d DirectionFromAzimuthElevation(double azimuth_rad, double elevation_rad);
// Position of item `index` of `count` spread evenly over `span` centred on 0.
double SpreadEvenly(int index, int count, double span);

}  // namespace footscan
