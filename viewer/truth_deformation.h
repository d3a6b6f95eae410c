// The simulator's ground-contact deformation, recovered from a ground-truth folder for the
// viewer's deformation colouring: the truth stores the deformed fine mesh and the model
// parameters and placement it was made from (sim/ground_truth.h), so the rigid fine mesh is the
// forward pass of the subject's model, subdivided and placed,
//   rigid = world_from_model * (S * M(pose, betas, trans))      (sim/contact_deformation.h)
// and the deformation magnitude of fine vertex u is |deformed_u - rigid_u| (the quantity of
// sim/deformation_heatmap.h). The model is the project's built-in foot (DefaultRightFootModel,
// mirrored for a left foot), the one `footscan sim record` uses.
#pragma once

#include <Eigen/Core>

#include <memory>

#include "sim/ground_truth.h"

namespace footscan {

class TruthDeformation {
 public:
  // Builds the subject's model and subdivision for `subject` (side, subdivision levels).
  // Throws InvalidArgument when the truth's model is not the built-in one (its vertex counts
  // differ), so the caller can show the truth without deformation.
  explicit TruthDeformation(const TruthSubject& subject);
  ~TruthDeformation();

  // Per fine vertex |deformed - rigid| in metres. Throws InvalidArgument when the frameset's
  // mesh does not have the subject's fine vertex count.
  Eigen::VectorXd Magnitude(const TruthFrameset& frameset) const;

 private:
  struct Model;
  std::unique_ptr<const Model> model_;
};

}  // namespace footscan
