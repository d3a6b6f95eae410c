// Cutting a mesh with a horizontal plane and closing the cut with flat caps.
//
// The scan volume ends at a height (the leg leaves it at the top), so a fused mesh has an open,
// ragged border there. CutMeshAbove clips it exactly at a plane z = h a little below that border
// (triangles crossing the plane are split, the intersection vertices shared between neighbours,
// so the new border is a set of closed polygons in the plane), and CapPlanarLoops closes every
// border loop lying in the plane with an ear-clipping triangulation (Meisters 1975, "Polygons
// have ears") of its projection onto the plane. A border loop only partly in the plane (a side
// gap of the scan that reaches the cut: the loop runs along the cut, down one side of the gap
// and back up the other) is capped over its vertices in the plane, in loop order (chords close
// the cap across each gap's mouth), and what is left of the loop, each gap closed by its chord,
// is filled by ear clipping its projection onto its least-squares plane. The evaluation
// (sim/recon_eval.h) measures below the cap. Loops nested in another loop of the same plane (a
// hole in a cap) are left open and counted.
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
  size_t loops_capped = 0;    // border loops in the plane closed with a cap (wholly or partly)
  size_t loops_partial = 0;   // of those, loops only partly in the plane (a gap reaching it)
  size_t gaps_filled = 0;     // remainders of partial loops (gap + chord) filled
  size_t gaps_open = 0;       // remainders left open (more than max_gap_edges edges)
  size_t loops_nested = 0;    // loops inside another one of the plane (left open)
  size_t faces_added = 0;
  double area_m2 = 0.0;       // of the caps (not of the gap fills)
};

// Closes every boundary loop whose vertices all lie within `tolerance_m` of the plane
// z = height_m with a flat triangulation, oriented like the mesh around it; a loop with at
// least 3 (but not all) vertices in the plane gets the cap over those and its remainders (at
// most `max_gap_edges` edges each) filled, as described above.
CapSummary CapPlanarLoops(TriMesh& mesh, double height_m, double tolerance_m = 1e-6,
                          size_t max_gap_edges = 2000);

}  // namespace footscan
