// Consensus re-selection of the initial extrinsics: the view graph (calib/view_graph.h) chains
// every board pose and camera through one view each (the best-observed edge of a spanning
// tree), so a single bad view (a planar PnP in its mirrored solution at an oblique angle, or a
// view through the glass that PnP takes for a pinhole view) puts the pose, and every camera
// chained through it, pixels off; Levenberg-Marquardt from there can settle in a wrong
// minimum. Here every pose takes, among the candidates its views give
// (world_from_cam * cam_from_board of each view), the one whose pinhole reprojection is best
// over all its views (median of the views' median corner errors), then every camera likewise
// among the candidates of its views of the poses, alternately for a few rounds. Views through
// the glass are scored like the others; their bias is the same for every candidate.
#pragma once

#include <vector>

#include "calib/bundle.h"
#include "calib/calibrate.h"
#include "calib/view_graph.h"

namespace footscan {

struct ConsensusSummary {
  double initial_median_px = 0.0;  // median view error of the chained start
  double final_median_px = 0.0;    // after the re-selection
  int num_changed = 0;             // poses and cameras whose transform was replaced
};

// `input` holds the cameras (intrinsics, cam_from_world) and world_from_board of the view
// graph; `edges` the per-view PnP poses. The fixed pose / fixed camera of `input` are kept.
ConsensusSummary RefineByConsensus(const CalibrationData& data,
                                   const std::vector<ViewGraphEdge>& edges, int rounds,
                                   BundleInput* input);

}  // namespace footscan
