// The zero level set of a TSDF as a triangle mesh with shared vertices.
//
// Each cube of 8 voxel centres is split into the 6 tetrahedra of Kuhn's (Freudenthal's)
// triangulation around its main diagonal, and the surface is cut from every tetrahedron (marching
// tetrahedra, Doi & Koide, IEICE 1991). Neighbouring cubes share the triangulation of their common
// faces, so the result is a closed 2-manifold wherever the field is observed: unlike the 15-case
// marching-cubes table there is no ambiguous face to resolve. A vertex lies on one of the 7 grid
// edges leaving a voxel (the 3 axes, 3 face diagonals and the cube diagonal) and is created once,
// so no vertex is duplicated. Tetrahedra with a corner below `min_weight` (unobserved) are skipped,
// which leaves holes where no camera looked. Parallel over z layers (core/parallel.h).
#pragma once

#include <cstddef>
#include <string>

#include "core/mesh.h"
#include "recon/tsdf.h"

namespace footscan {

struct MarchingCubesOptions {
  float min_weight = 0.5f;  // voxels with less accumulated weight count as unobserved, >= 0
  void Check() const;
};

struct MarchingCubesSummary {
  size_t num_vertices = 0;
  size_t num_faces = 0;
  double seconds = 0.0;
  std::string BriefReport() const;
};

struct IsoSurface {
  VertexMatrix vertices;  // world, metres
  FaceMatrix faces;       // counter-clockwise seen from outside (normals point to d > 0)
  MarchingCubesSummary summary;
};

IsoSurface ExtractIsoSurface(const TsdfVolume& volume, const MarchingCubesOptions& options);

}  // namespace footscan
