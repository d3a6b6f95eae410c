// Cleanup of a fused mesh with OpenMesh: keep the largest connected component, fill small holes,
// decimate to a target size (Garland & Heckbert quadrics, OpenMesh::Decimater::ModQuadricT, with a
// normal-flip guard), nothing below the glass top, vertex normals. The result is watertight where
// the input allows it: holes larger than `max_hole_edges` are left open and counted.
#pragma once

#include <cstddef>
#include <limits>
#include <string>

#include "core/mesh.h"

namespace footscan {

struct MeshCleanupOptions {
  bool keep_largest_component = true;  // drop every other connected component
  double cap_height_m = std::numeric_limits<double>::quiet_NaN();  // close the border loops
                                // lying in the plane z = cap_height_m (a cut made by
                                // CutMeshAbove, recon/mesh_cap.h) with flat caps; NaN: none
  size_t max_hole_edges = 200;  // fill boundary loops of at most this many edges, 0 = none
  size_t target_faces = 80000;  // decimate to this many faces, 0 = keep all
  double max_normal_flip_deg = 60.0;  // collapses may not turn a face normal more, (0, 180]
  bool clamp_to_glass = true;  // move vertices below the glass top (z < glass_z_m) onto it
  double glass_z_m = 0.0;      // the glass top in the world frame, metres
  void Check() const;
};

struct MeshCleanupSummary {
  size_t input_vertices = 0;
  size_t input_faces = 0;
  size_t components = 0;         // connected components found
  size_t removed_faces = 0;      // in components other than the largest
  size_t caps = 0;               // border loops closed in the cap plane
  double cap_area_m2 = 0.0;
  size_t holes_filled = 0;
  size_t boundary_loops = 0;     // left open at the end (0 = watertight)
  size_t clamped_vertices = 0;   // moved up onto the glass top
  size_t output_vertices = 0;
  size_t output_faces = 0;
  double decimate_seconds = 0.0;  // of `seconds`
  double seconds = 0.0;
  std::string BriefReport() const;
};

struct CleanedMesh {
  TriMesh mesh;
  MeshCleanupSummary summary;
};

CleanedMesh CleanupMesh(TriMesh mesh, const MeshCleanupOptions& options);

// Builds a TriMesh from arrays, skipping triangles OpenMesh cannot add without breaking the
// manifold (counted in skipped_faces) instead of failing like MeshFromArrays.
struct BuiltMesh {
  TriMesh mesh;
  size_t skipped_faces = 0;
};
BuiltMesh BuildMesh(const VertexMatrix& vertices, const FaceMatrix& faces);

// The number of boundary loops (holes and open borders); 0 for a watertight mesh.
size_t CountBoundaryLoops(const TriMesh& mesh);

}  // namespace footscan
