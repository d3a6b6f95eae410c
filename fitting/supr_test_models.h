// Random but valid SUPR-structured models of any size, for tests and benchmarks: a joint tree
// with parents before children, vertices scattered around the joints, sparse skinning weights
// (at most max_joints_per_vertex per vertex, rows summing to 1), posedirs non-zero only for
// the joints that skin a vertex, a J_regressor with the (3J, 3V+1) layout (per-axis averages
// of nearby vertices plus a bias column) and triangles with valid indices. Deterministic for a
// given seed. Not a foot: the project's own foot model is built by foot_model_builder.
#pragma once

#include <cstdint>

#include "fitting/supr_model.h"

namespace footscan {

struct RandomSuprModelOptions {
  int num_vertices = 266;         // V >= 3
  int num_joints = 13;            // J >= 1
  int num_shape_coeffs = 10;      // B >= 0
  int max_joints_per_vertex = 4;  // skinning weights per vertex, 1..J
  double extent_m = 0.1;          // size of the point cloud (metres)
  double shape_scale_m = 0.005;   // typical displacement per unit shape coefficient
  double pose_scale_m = 0.002;    // typical displacement per unit pose feature
  // Fraction of a vertex's skinning joints whose 4 features get posedirs entries (0..1).
  double posedirs_fraction = 1.0;
  uint32_t seed = 1;
};

SuprModel MakeRandomSuprModel(const RandomSuprModelOptions& options);

}  // namespace footscan
