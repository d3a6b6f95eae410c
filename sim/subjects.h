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
//
// The shank: the model's surface ends at the ankle with an open leg cut (one boundary loop,
// docs/foot-model.md), which no real, solid leg has; cameras would look into the tube. So a
// subject has a closed shank: the fine mesh's leg-cut loop extruded along the shank's axis (the
// root joint's posed y axis, the frame the leg cut follows rigidly, so the shank leans with the
// ankle's motion) up to a height above the scan volume and every camera, closed there with a
// flat fan (MakeShankMesh). Ring 0 of the shank is the loop itself, so foot and shank weld
// into one watertight surface.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/mesh.h"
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
  bool shank = true;                 // close the leg cut with an extruded shank (see above)
  double shank_top_m = 0.45;         // world z the shank reaches everywhere, metres, > 0
  int shank_rings = 5;               // rings above the leg cut (the last one closed), [1, 32]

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
  bool shank = true;                          // from SubjectOptions
  double shank_top_m = 0.45;
  int shank_rings = 5;
  // Fine vertex ids of the leg cut (the fine mesh's one boundary loop), in the order of the
  // faces' boundary edges (loop[i] -> loop[i + 1] is an edge of a face).
  std::vector<int> leg_cut_loop;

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

// The one boundary loop of a triangle mesh (vertex ids in face-edge order); FailedPrecondition
// when the mesh has none or several.
std::vector<int> SingleBoundaryLoop(const FaceMatrix& faces);

// A closed shank on a leg-cut loop: ring 0 is `vertices` at `loop` (world), ring k > 0 that
// loop moved by s_k along `axis` (unit, pointing up: axis z > 0.1), s_k = s_top (k / rings)^2
// with s_top the least shift that puts every ring-`rings` vertex at z >= top_m, and the top
// ring closed by a fan around its centroid. Faces are oriented like the mesh the loop bounds
// (outward when it is outward): the shank's vertices are (rings + 1) * |loop| + 1, ring-major.
struct ShankMesh {
  VertexMatrix vertices;  // world, metres; the first |loop| rows are ring 0
  FaceMatrix faces;
};
ShankMesh MakeShankMesh(const VertexMatrix& vertices, const std::vector<int>& loop,
                        const Eigen::Vector3d& axis, double top_m, int rings);

// The foot mesh and the shank welded at the leg cut: shank ring 0 is replaced by the loop's own
// vertices (ids `loop`), the other shank vertices appended after the foot's.
void WeldShank(const VertexMatrix& foot_vertices, const FaceMatrix& foot_faces,
               const std::vector<int>& loop, const ShankMesh& shank, VertexMatrix& vertices,
               FaceMatrix& faces);

// Vertices of a model-frame vertex matrix in the world (rows transformed).
VertexMatrix TransformVertices(const Rigid3d& world_from_model, const VertexMatrix& vertices);

}  // namespace footscan
