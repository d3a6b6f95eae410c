// The fused mesh put onto the glass over the whole contact patch, up to its rim.
//
// Why: the glass contact vote (recon/glass_contact.h) makes the meshing lattice's contact columns
// flat at z = 0, but the lattice is 2 mm: between the last contact column and the first free one
// marching interpolates a ramp, so the flat part of the mesh ends up to 2 mm inside the true
// contact rim, and there the sole leaves the glass steeply. A true contact vertex at the rim
// then saw the scan 0.27 mm high (median, p95 1.17 mm) on the simulated rocking sequence
// (docs/reconstruction.md, "Contact height").
//
// What: a contact map on a fine x-y grid (0.25 mm cells) from the samples of the cameras under
// the glass, which see the sole directly: a point is in contact where, in the 3 x 3 cells around
// it, at least `min_samples` samples and no fewer than lie between `on_glass_m` and `window_m`
// are at most `on_glass_m` high (the depth noise on the glass). Then every mesh vertex at most
// `max_height_m` high, on the underside (vertex normal facing down) and in contact is moved
// straight down onto z = 0, and each edge from such a vertex to one whose x-y is not in contact
// is split where it leaves the contact map (bisection), the new vertex on the glass: the flat
// part then ends at the rim the cameras saw, not at a lattice node. A vertex whose move would
// turn one of its faces over is left where it was.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "recon/depth_map.h"

namespace footscan {

struct GlassSnapOptions {
  bool enabled = true;            // snap the underside onto the glass where the map says contact
  double cell_m = 0.00025;        // edge of a contact map cell, metres, [0.00005, 0.002]
  int neighbourhood_cells = 1;    // a query pools the (2n + 1)^2 cells around it, [0, 4]
  double on_glass_m = 0.00015;    // a sample at most this high (or below the glass) is on it,
                                  // metres, [0, 0.002]
  double window_m = 0.002;        // samples below this height vote, metres, > on_glass_m
  int min_samples = 4;            // a contact query needs this many samples on the glass, >= 1
  double max_height_m = 0.002;    // vertices at most this high may be snapped, metres, > 0
  bool split_rim = true;          // split edges leaving the contact map at the rim
  void Check() const;             // throws InvalidArgument naming the field
};

struct GlassSnapSummary {
  size_t samples = 0;           // samples of cameras under the glass in the window
  size_t contact_cells = 0;     // cells with more samples on the glass than lifted
  size_t snapped_vertices = 0;  // moved onto the glass
  size_t split_edges = 0;       // new vertices on the rim
  size_t kept_vertices = 0;     // in contact but left (a face would turn over)
  double seconds = 0.0;
  std::string BriefReport() const;
};

// Where the cameras under the glass see the sole on it (x-y grid over their samples).
class GlassContactMap {
 public:
  GlassContactMap() = default;
  GlassContactMap(const std::vector<DepthMap>& depth_maps, const GlassSnapOptions& options);

  bool InContact(double x, double y) const;
  size_t num_samples() const { return num_samples_; }
  size_t num_contact_cells() const;  // cells with on-glass samples outnumbering lifted ones
  bool empty() const { return on_glass_.empty(); }

 private:
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();  // centre of cell (0, 0), metres
  double cell_m_ = 0.00025;
  int nx_ = 0, ny_ = 0;
  int neighbourhood_ = 1;
  uint32_t min_samples_ = 4;
  size_t num_samples_ = 0;
  std::vector<uint32_t> on_glass_, lifted_;  // per cell, row-major (y then x)
};

// Snaps `mesh` (world frame, glass top z = 0, outward face and vertex normals up to date) onto
// the glass where `map` says contact (see above); splits rim edges when `split_rim` and
// options.split_rim. The normals of what moved are updated.
GlassSnapSummary SnapToGlassContact(TriMesh& mesh, const GlassContactMap& map,
                                    const GlassSnapOptions& options, bool split_rim);

}  // namespace footscan
