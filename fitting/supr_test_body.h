// A synthetic full-body model with the full SUPR model's structure, for the part-model tests
// and benchmarks (the real SUPR weights are licensed and never in the repository):
// 10475 vertices, 75 joints in SUPR's order and kinematic tree (SMPL-X's 55 joints, then ten
// toe joints per foot: a proximal and a distal joint for each toe, hanging off the foot's ball
// joint), joint names, a J_regressor with the (3J, 3V+1) layout, shape directions and sparse
// pose correctives on the quaternion features.
//
// The body is crude but has plausible sizes (1.8 m tall, feet 26 cm long): a tapered tube
// around every bone (and one past every leaf joint: toe tips, finger tips, the top of the head,
// the heel), triangulated ring to ring. Skinning follows SMPL's convention: a bone's vertices
// belong to the bone's parent joint, blended with the joint above near the bone's start and
// with the joint below near its end (at most three joints per vertex, rows summing to 1).
// Pose correctives follow SUPR's sparse form (paper eq. 3): the corrective of joint j acts on
// the vertices within a radius of j's rest position (its activation A_j) and is driven by the
// quaternion features of j's direct neighbours (parent, j, children); the root has none.
// Shape directions: overall size, girth, leg, arm and foot length, foot width, then smooth
// random fields. Joint j is regressed as the mean of the vertex rings centred on it, so the
// regressor reproduces the rest joints exactly. Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fitting/supr_model.h"

namespace footscan {

inline constexpr int kSuprBodyVertices = 10475;
inline constexpr int kSuprBodyJoints = 75;

struct SuprTestBodyOptions {
  int num_shape_coeffs = 10;       // B >= 0 (the first 6 are the named directions above)
  double corrective_scale_m = 0.01;  // typical pose-corrective offset per unit feature (>= 0)
  uint32_t seed = 1;               // of the corrective values and the random shape fields
};

SuprModel MakeSuprTestBody(const SuprTestBodyOptions& options = {});

// The 75 joint names in order: "pelvis", "left_hip", ..., "right_wrist", "jaw", ...,
// "right_thumb3" (SMPL-X), then "left_toe1_proximal", "left_toe1_distal", ...,
// "right_toe5_distal".
const std::vector<std::string>& SuprBodyJointNames();
// Parent of each joint (-1 for the pelvis); parents before children.
const std::vector<int>& SuprBodyJointParents();

}  // namespace footscan
