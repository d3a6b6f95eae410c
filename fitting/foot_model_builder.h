// Builds footscan's own SUPR-Foot-structured model (the default model everywhere: the licensed
// SUPR-Foot weights cannot ship), deterministically from documented anthropometric rules:
//   1. a population of synthetic right feet: FootShapeParams sampled with realistic spreads
//      and correlations (length 220-300 mm, breadth 0.37-0.41 L, ...), each built with the
//      procedural template (foot_template.h), so all share one mesh;
//   2. v_template = the population mean; shapedirs = PCA of the population, scaled to unit
//      variance coefficients, sign- and order-fixed so that coefficient 1 means size (longer
//      for beta_1 > 0) and coefficient 2 breadth (wider for beta_2 > 0), as in SUPR;
//   3. J_regressor: each joint a sparse convex combination of nearby vertices plus a bias,
//      least squares over the population, so rest joints follow the shape;
//   4. posedirs: per bending joint, a corrective along the rest normals of the blended
//      vertices that restores the volume linear blend skinning loses, linear in the joint's
//      quaternion features (SUPR-FORMAT.md, step 4), zero away from the joint;
//   5. the left foot by mirroring x.
// docs/foot-model.md describes every rule and its numbers.
#pragma once

#include "fitting/foot_template.h"
#include "fitting/supr_model.h"

#include <cstdint>
#include <string>
#include <vector>

namespace footscan {

enum class FootSide { kRight, kLeft };

// "right" / "left" -> FootSide; throws InvalidArgument naming the value otherwise.
FootSide ParseFootSide(const std::string& text);
const char* FootSideName(FootSide side);

struct FootModelBuildOptions {
  FootSide side = FootSide::kRight;  // which foot; the left is the mirrored right
  uint64_t seed = 1;                 // population sampling seed; same seed, same model bytes
  int num_components = 20;           // shape components B, in [2, population_size - 1]
  int population_size = 300;         // synthetic feet in the PCA, in [20, 5000]
  int regressor_vertices = 16;       // candidate vertices per joint in J_regressor, [1, 64]
  bool pose_correctives = true;      // false: posedirs all zero

  void Check() const;  // throws InvalidArgument naming the field
};

struct FootModelBuildSummary {
  int num_vertices = 0, num_faces = 0, num_joints = 0, num_shape_coeffs = 0;
  int population_size = 0;
  double explained_variance = 0;         // share of the population's variance in the B components
  std::vector<double> component_rms_mm;  // RMS vertex displacement of beta_k = 1, mm
  double size_correlation = 0;           // corr(beta_1, foot length) over the population
  double width_correlation = 0;          // corr(beta_2, breadth ratio) over the population
  double regressor_rms_error_mm = 0;     // joints from J_regressor vs the rules, population RMS
  long posedirs_nonzeros = 0;
  double build_seconds = 0;

  std::string BriefReport() const;
};

struct FootModelBuild {
  SuprModel model;
  FootModelBuildSummary summary;
};

// Builds the model. Deterministic for given options (no clock, no global RNG state).
FootModelBuild BuildFootModel(const FootModelBuildOptions& options = {});

// Population sampling, exposed for tests and the measurement checks: the k-th synthetic foot
// of a seed (k >= 0), with the same draws BuildFootModel uses.
std::vector<FootShapeParams> SampleFootPopulation(uint64_t seed, int count);

// The left foot from a right one: x mirrored in every array, faces reversed, pose correctives
// and regressor transformed so that M_left(theta') = mirror(M_right(theta)) for the mirrored
// pose theta' = (theta_x, -theta_y, -theta_z) per joint; joint names "right_" -> "left_".
SuprModel MirrorFootModel(const SuprModel& model);

}  // namespace footscan
