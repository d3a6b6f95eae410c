// Simulated subjects: one foot of the project's own SUPR-Foot-structured model
// (fitting/foot_model_builder.h) with sampled shape coefficients (seeded), right or left, its
// Loop-subdivided high-resolution companion (fitting/subdivision.h) and its placement on the
// glass.
//
// Frames: the model frame is SMPL-X's (x across, y up, z heel to toe); the world is z up with
// the glass top at z = 0 and +x heel to toe. world_from_model = [WorldFromModelRotation() | t]
// with t chosen on the rest-pose shaped foot so that its lowest vertex touches the glass
// (z = 0) and its bounding box is centred on the plate's centre in x and y.
//
// Left feet: the model is the mirrored right model (MirrorFootModel), the shape coefficients
// are the same for the same seed, and poses are mirrored per joint (theta_x, -theta_y,
// -theta_z), so a left subject in a motion is the mirror image (world y -> -y) of the right one.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>

#include "core/rigid3.h"
#include "fitting/foot_model_builder.h"
#include "fitting/subdivision.h"
#include "fitting/supr_forward.h"
#include "fitting/supr_model.h"

namespace footscan {

struct SubjectOptions {
  FootSide side = FootSide::kRight;  // which foot
  uint64_t seed = 1;                 // shape coefficients
  int num_betas = 8;                 // sampled leading coefficients, [0, model's B]
  double beta_sigma = 1.0;           // standard deviation of each coefficient, >= 0
  double beta_clip = 2.5;            // |beta_k| <= beta_clip (keeps feet plausible), > 0
  int subdivision_levels = 2;        // Loop levels of the fine mesh, [0, 3] (2: 4,151 vertices)

  void Check() const;  // throws InvalidArgument naming the field
};

// The right model every subject comes from (built once per process with the default build
// options and cached; thread-safe).
std::shared_ptr<const SuprModel> DefaultRightFootModel();

struct Subject {
  std::string name;                           // e.g. "right-seed1"
  FootSide side = FootSide::kRight;
  std::shared_ptr<const SuprModel> model;     // the side's model
  std::shared_ptr<const SuprEvaluator> evaluator;
  Eigen::VectorXd betas;                      // num_betas coefficients
  std::shared_ptr<const SubdivisionMap> subdivision;  // fine from coarse
  Rigid3d world_from_model;                   // rest placement on the glass
  double foot_length_m = 0.0;                 // heel to toe tip of the rest shaped foot

  int num_vertices() const { return model->num_vertices(); }
  int num_fine_vertices() const { return subdivision->num_fine_vertices(); }
  // The pose of a right-foot motion for this side (mirrored for the left).
  Eigen::VectorXd SidePose(const Eigen::VectorXd& right_pose) const;
  // Model parameters for a (right-foot) pose: this subject's betas, no translation.
  SuprParams Params(const Eigen::VectorXd& right_pose) const;
  // Fractions along the foot (0 heel, 1 toe tip) of every model vertex in the rest shape.
  const Eigen::VectorXd& length_fraction() const { return length_fraction_; }

  Eigen::VectorXd length_fraction_;
};

// A subject from the given right-foot model (the left is mirrored from it).
Subject MakeSubject(std::shared_ptr<const SuprModel> right_model, const SubjectOptions& options);
// A subject from DefaultRightFootModel().
Subject MakeSubject(const SubjectOptions& options = {});

// Vertices of a model-frame vertex matrix in the world (rows transformed).
VertexMatrix TransformVertices(const Rigid3d& world_from_model, const VertexMatrix& vertices);

}  // namespace footscan
