// Loop subdivision of the foot model as a fixed linear map: after `levels` rounds every fine
// vertex is a fixed linear combination of the coarse vertices, so a posed or deformed coarse
// mesh (e.g. the SUPR forward pass) maps to the smooth fine mesh by one sparse product,
//   fine = fine_from_coarse * coarse          (V_fine x 3 = (V_fine x V) (V x 3)).
// The simulator renders the fine mesh; ground truth can be compared on either.
//
// The map is taken from OpenMesh's Loop subdivider (OpenMesh/Tools/Subdivider/Uniform/
// LoopT.hh, Loop 1987; boundary edges use the 1-6-1 curve rule), which is linear in the vertex
// positions: subdividing a mesh whose points are the unit vectors of three coarse vertices
// gives three columns of the map at once. The first V fine vertices are the (smoothed)
// coarse vertices, in order. Sizes for the 266-vertex foot: 1 level 1,046 vertices,
// 2 levels 4,151, 3 levels 16,541.
#pragma once

#include "core/mesh.h"

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace footscan {

struct SubdivisionMap {
  int levels = 0;
  int num_coarse_vertices = 0;
  Eigen::SparseMatrix<double, Eigen::RowMajor> fine_from_coarse;  // V_fine x V
  FaceMatrix fine_faces;                                          // F x 4^levels triangles

  int num_fine_vertices() const { return static_cast<int>(fine_from_coarse.rows()); }
  // Fine vertices of coarse vertices (V x 3). Throws InvalidArgument for a wrong row count.
  VertexMatrix Apply(const VertexMatrix& coarse) const;
  // The fine mesh of coarse vertices, normals computed.
  TriMesh FineMesh(const VertexMatrix& coarse) const;
};

// Builds the map for a triangle mesh with the given connectivity (manifold, possibly with
// boundaries). levels in [0, 4]. Throws InvalidArgument for bad levels or faces.
SubdivisionMap BuildLoopSubdivision(const FaceMatrix& faces, int num_vertices, int levels);

}  // namespace footscan
