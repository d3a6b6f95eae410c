// The project's own right-foot template in the SUPR-Foot topology sizes: 266 vertices, 515
// triangles, one opening (15 edges) at the lower-leg cut, 13 joints in the SUPR-Foot tree.
// The geometry is generated procedurally from a handful of anthropometric parameters
// (FootShapeParams), always with the same connectivity, so a population of feet is a set of
// vertex arrays over one mesh (the input of the shape PCA in foot_model_builder.h).
//
// Frame (SUPR / SMPL-X): x across (+x medial for the right foot, i.e. towards the body's left),
// y up, z forward. The sole rests on y = 0, the heel's back is at z = 0, and the foot axis
// (heel centre to second toe) is the line x = 0, y = 0. Metres.
//
// Construction (docs/foot-model.md has the picture): one tube of cross-section rings swept
// from the leg cut down the lower leg, around the heel (rings in half-planes that turn about
// a pivot in front of the ankle crease) and forward along the foot to the toe webs, where the
// last ring splits into five toe tubes closed at the tips.
#pragma once

#include "core/mesh.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace footscan {

inline constexpr int kFootNumVertices = 266;
inline constexpr int kFootNumFaces = 515;
inline constexpr int kFootNumJoints = 13;
inline constexpr int kFootLegCutEdges = 15;

// Joint ids of the SUPR-Foot tree: 0 root (lower leg), 1 ankle, 2 ball (midfoot), then for
// toe t = 0..4 (0 = big toe) the proximal joint 3 + 2t (metatarsophalangeal) and the distal
// joint 4 + 2t (interphalangeal).
inline constexpr int kFootRoot = 0;
inline constexpr int kFootAnkle = 1;
inline constexpr int kFootBall = 2;
constexpr int FootToeProximal(int toe) { return 3 + 2 * toe; }
constexpr int FootToeDistal(int toe) { return 4 + 2 * toe; }

// Anthropometric parameters of one foot. Ratios are relative to the foot length. Defaults
// are a mean adult foot (Kouchi 2003; Witana et al. 2006, "Foot measurements from
// three-dimensional scans").
struct FootShapeParams {
  double length_m = 0.26;             // heel to tip of the longest toe, m, in [0.15, 0.40]
  double ball_width_ratio = 0.39;     // maximum forefoot breadth / length, in [0.30, 0.48]
  double heel_width_ratio = 0.25;     // heel breadth at 16 % of the length / length, [0.18, 0.32]
  double arch_height_ratio = 0.06;    // medial plantar arch clearance / length, [0, 0.12]
  double instep_height_ratio = 0.25;  // dorsum height at 50 % of the length / length, [0.18, 0.32]
  double ball_height_ratio = 0.145;   // dorsum height over the ball (70 %) / length, [0.10, 0.20]
  // Tip of each toe (0 = big toe) as a fraction of the length, measured from the heel; the
  // longest toe defines the length, so the maximum is 1. Each in [0.70, 1].
  std::array<double, 5> toe_tip_ratio = {1.0, 0.975, 0.93, 0.875, 0.815};
  double toe_thickness_scale = 1.0;     // toe radii scale, [0.7, 1.4]
  double hallux_angle_rad = 0.10;       // big toe deviation towards the lateral side, [-0.1, 0.4]
  double toe_splay_rad = 0.04;          // fan-out of the lesser toes, [-0.1, 0.2]
  double ball_obliquity_ratio = 0.09;   // medial minus lateral MTP position / length, [0, 0.15]
  double leg_width_ratio = 0.26;        // lower-leg breadth at the malleoli / length, [0.18, 0.34]
  double leg_depth_ratio = 0.30;        // lower-leg depth (front to back) / length, [0.22, 0.38]
  double heel_protrusion_ratio = 0.07;  // heel behind the Achilles line / length, [0.02, 0.12]
  double medial_bulge_ratio = 0.0;      // extra medial midfoot breadth / length, [-0.03, 0.03]
  double foot_curve_ratio = 0.0;  // forefoot adduction (lateral shift at the ball), [-0.04, 0.04]

  // Throws InvalidArgument naming the field ("FootShapeParams::length_m = ...").
  void Check() const;
};

// The template mesh and its rig for one set of parameters.
struct FootTemplate {
  VertexMatrix vertices;  // V x 3, metres, model frame
  FaceMatrix faces;       // F x 3, outward (counter-clockwise seen from outside)
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> joints;  // J x 3 rest joints
  Eigen::MatrixXd weights;   // V x J skinning weights, rows sum to 1, <= 4 non-zeros
  std::vector<int> parents;  // J, parents[0] = -1
  std::vector<std::string> joint_names;
  std::vector<int> leg_cut_loop;  // the 15 vertices of the opening, in order
};

// Builds the template of a right foot. Deterministic; the connectivity (faces, the leg cut
// loop) does not depend on the parameters. Throws InvalidArgument for parameters out of range.
FootTemplate BuildFootTemplate(const FootShapeParams& params = {});

// The SUPR-Foot kinematic tree and joint names ("right_ankle", "left_toe1_distal", ...), the
// same for every foot of this model.
std::vector<int> FootJointParents();
std::vector<std::string> FootJointNames(std::string_view side = "right");

}  // namespace footscan
