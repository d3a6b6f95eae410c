// The SUPR / SUPR-Foot linear model's data, as stored in a model file (SUPR-FORMAT.md), in
// double precision and in the model's own frame (SMPL-X: y up, z forward, x across; metres).
// The loader (supr_io.h) fills it from .npz files; the project's own foot model builder
// produces it; the forward pass (supr_forward.h) evaluates it.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "core/mesh.h"

namespace footscan {

struct SuprModel {
  std::string name;  // e.g. "footscan-foot-right", or the file stem of a loaded file

  VertexMatrix v_template;  // V x 3, mean shape in metres
  // (3V) x B shape blend shapes; row 3*v + axis, column = coefficient (unit variance).
  Eigen::MatrixXd shapedirs;
  // (3V) x 4J pose correctives driven by quaternion features; row 3*v + axis.
  Eigen::MatrixXd posedirs;
  Eigen::MatrixXd weights;  // V x J skinning weights, rows sum to 1
  std::vector<int> parents;  // J; parents[0] = -1 (root); parents before children
  // 3J x (3V + 1): flattened joints from flattened shaped vertices plus a bias column.
  Eigen::MatrixXd j_regressor;
  FaceMatrix faces;  // F x 3 triangles
  std::vector<std::string> joint_names;  // optional, J names when known

  int num_vertices() const { return static_cast<int>(v_template.rows()); }
  int num_joints() const { return static_cast<int>(parents.size()); }
  int num_shape_coeffs() const { return static_cast<int>(shapedirs.cols()); }
  int num_faces() const { return static_cast<int>(faces.rows()); }
};

// The rotation world_from_model that maps the model frame (x across, y up, z forward, heel to
// toe) to the world frame (x heel to toe, y = z x x, z up): model z -> world x, model x ->
// world y, model y -> world z. The fitting and sim code add the placement on the glass.
inline Eigen::Matrix3d WorldFromModelRotation() {
  Eigen::Matrix3d rotation;
  rotation << 0, 0, 1,  //
      1, 0, 0,          //
      0, 1, 0;
  return rotation;
}

}  // namespace footscan
