// Body part models cut out of a full SUPR model (SUPR paper, section 3.2, equations 4-5):
// SUPR-Foot, head and hand models are "separated" from the full body so that they load and
// evaluate with the same loader (supr_io.h) and forward pass (supr_forward.h) as any SUPR
// file.
//
//   PartSeparation part = SeparatePartWithSummary(full, foot_vertex_ids, {});
//   SaveSuprModel("foot.npz", part.model);
//   std::cout << FormatKinematicTree(part.model);
//
// What is derived from the full model (docs/models.md, "Part models"):
//  - the joint set (eq. 5): joint j is kept iff some part vertex has a non-zero skinning
//    weight on j or a non-zero posedirs entry in one of j's four quaternion features;
//    parents re-mapped to the nearest kept ancestor, kept joints in the full model's
//    (parents-first) order;
//  - skinning weights of the kept joints on the part vertices, renormalised per vertex;
//  - posedirs columns of the kept joints restricted to the part vertices;
//  - the faces whose three corners are part vertices, re-indexed;
//  - a local joint regressor: least squares over sampled shapes, each joint from its K
//    nearest part vertices plus a bias, with a small ridge towards their plain average;
//  - a local shape space: PCA of the part vertices over sampled shapes, unit variance.
#pragma once

#include "fitting/supr_model.h"

#include <cstdint>
#include <string>
#include <vector>

namespace footscan {

struct PartSeparationOptions {
  std::string name = "part";  // name of the part model (e.g. "supr-foot-right")
  // |weight| or |posedirs| above this counts as non-zero in eq. 5 (>= 0; 0 = exactly eq. 5).
  double nonzero_threshold = 0.0;
  int num_shape_samples = 200;    // beta ~ N(0, I) draws of the full model (>= 1)
  int num_shape_coeffs = 10;      // B_part kept PCA components (>= 0; capped at the rank)
  int regressor_neighbours = 16;  // K nearest part vertices per joint (>= 1)
  // Ridge weight relative to the mean squared vertex deviation (>= 0): pulls the regressor
  // towards the plain average of the K vertices where the samples do not determine it.
  double regressor_ridge = 1e-6;
  uint32_t seed = 1;  // of the shape samples

  void Check() const;
};

// What SeparatePart derived, for the CLI summary and the docs.
struct PartSeparationSummary {
  int num_part_vertices = 0;
  int num_part_faces = 0;
  std::vector<int> full_joint_ids;        // kept joints, full-model indices, part order
  std::vector<int> joints_by_weight;      // full ids with a non-zero weight on the part
  std::vector<int> joints_by_activation;  // full ids with a non-zero posedirs entry
  // Largest |1 - sum of the kept joints' weights| before renormalisation (round-off only
  // when the part is closed under eq. 5, see docs/models.md, "Part models").
  double max_weight_renormalisation = 0.0;
  // Rest-joint refit error of the local regressor over the shape samples (mm).
  double regressor_rms_mm = 0.0;
  double regressor_max_mm = 0.0;
  double regressor_mean_shape_max_mm = 0.0;  // at beta = 0
  int shape_rank = 0;                        // rank of the part's sampled shape space
  double shape_variance_kept = 0.0;          // fraction of the sampled variance the B_part keep
};

struct PartSeparation {
  SuprModel model;
  PartSeparationSummary summary;
};

// Separates the part given by its full-model vertex ids (distinct, in range; the part's
// vertex i is full vertex part_vertices[i]). Throws InvalidArgument for bad ids or options,
// NumericalError when a regressor system cannot be solved.
PartSeparation SeparatePartWithSummary(const SuprModel& full, const std::vector<int>& part_vertices,
                                       const PartSeparationOptions& options);

// The model only.
SuprModel SeparatePart(const SuprModel& full, const std::vector<int>& part_vertices,
                       const PartSeparationOptions& options);

// Eq. 5 alone: full-model ids of the joints of the part, ascending.
std::vector<int> PartJointSet(const SuprModel& full, const std::vector<int>& part_vertices,
                              double nonzero_threshold = 0.0);

// The kinematic tree as indented text, one joint a line ("3 name (parent 1)"), children
// under their parent in index order (as the paper's Figure 3 draws it).
std::string FormatKinematicTree(const SuprModel& model);

}  // namespace footscan
