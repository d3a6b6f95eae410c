// Cutting a mesh with a horizontal plane and closing the cut with flat caps.
//
// The scan volume ends at a height (the leg leaves it at the top), so a fused mesh has an open,
// ragged border there. CutMeshAbove clips it exactly at a plane z = h a little below that border
// (triangles crossing the plane are split, the intersection vertices shared between neighbours,
// so the new border is a set of closed polygons in the plane), and CapPlanarLoops closes every
// border loop lying in the plane with an ear-clipping triangulation (Meisters 1975, "Polygons
// have ears") of its projection onto the plane. The evaluation (sim/recon_eval.h) applies the
// same two functions to the true surface at the same height, so the cap is compared with the
// truth cut the same way. Loops nested in another loop of the same plane (a hole in a cap) are
// left open and counted.
#pragma once

#include <cstddef>

#include "core/mesh.h"

namespace footscan {

struct CutMesh {
  VertexMatrix vertices;
  FaceMatrix faces;
  size_t cut_faces = 0;      // triangles that crossed the plane (split)
  size_t removed_faces = 0;  // triangles wholly above it
};

// The part of the mesh with z <= height_m. Vertices within `snap_m` of the plane are moved onto
// it, so no sliver triangle is made; unused vertices are dropped.
CutMesh CutMeshAbove(const VertexMatrix& vertices, const FaceMatrix& faces, double height_m,
                     double snap_m = 1e-7);

struct CapSummary {
  size_t loops_capped = 0;    // border loops in the plane closed with a cap
  size_t loops_nested = 0;    // loops inside another one of the plane (left open)
  size_t faces_added = 0;
  double area_m2 = 0.0;       // of the caps
};

// Closes every boundary loop whose vertices all lie within `tolerance_m` of the plane
// z = height_m with a flat triangulation, oriented like the mesh around it.
CapSummary CapPlanarLoops(TriMesh& mesh, double height_m, double tolerance_m = 1e-6);

}  // namespace footscan
