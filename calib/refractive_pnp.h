// Pose of a board from one view through the glass slab ("refractive PnP"). cv::solvePnP takes
// every view for a pinhole view; through a 12 mm slab of index 1.52 the board then appears
// about thickness (1 - 1/n) = 4.1 mm nearer along the normal, and more at steep incidence
// (REFRACTION.md), so the view graph chained through such views starts the cameras below (and
// every pose chained through a view through the glass) millimetres off, where the bundle
// adjustment settles in a wrong minimum (docs/calibration.md, session 6).
//
// A flat slab shifts every ray by an amount that depends only on its angle to the normal, the
// thickness and the index, not on where the slab lies between the camera and the point (the
// ray leaves parallel to itself). So one view determines its pose through the glass from the
// intrinsics and the plate normal in the camera frame alone, without the camera's position:
// the slab is placed half-way between the camera and the board, and the pinhole PnP pose is
// refined by Gauss-Newton on the exact refractive projection (calib/refractive_camera.h).
#pragma once

#include <Eigen/Core>

#include <optional>
#include <vector>

#include "calib/bundle.h"
#include "calib/calibrate.h"
#include "calib/rig.h"
#include "calib/view_graph.h"
#include "core/rigid3.h"

namespace footscan {

// The slab as a camera sees it: the unit normal in the camera frame, pointing away from the
// camera (towards the far side of the glass), its thickness and index.
struct SlabInCamera {
  Eigen::Vector3d normal_in_cam = Eigen::Vector3d::UnitZ();
  double thickness_m = 0.012;      // > 0
  double refractive_index = 1.52;  // > 1
};

// cam_from_board refined from `initial` (e.g. the pinhole PnP pose) so that the corners
// (board frame) project through the slab onto `pixels`; nullopt if the board is not beyond the
// slab at the start (nearer than twice the thickness) or the solve fails. Huber loss (1 px).
std::optional<Rigid3d> RefinePoseThroughSlab(const BrownConradyIntrinsics& intrinsics,
                                             const SlabInCamera& slab,
                                             const std::vector<Eigen::Vector3d>& corners_in_board,
                                             const std::vector<Eigen::Vector2d>& pixels,
                                             const Rigid3d& initial_cam_from_board);

struct GlassViewRefinement {
  int num_refined = 0;          // views through the glass whose pose was refined
  int num_failed = 0;           // views through the glass left at their pinhole pose
  double median_shift_mm = 0.0;  // median move of the board centre in the camera frame
};

// Refines the pose of every edge whose view crosses the plate: a camera below seeing a pose
// above the glass, or a camera above seeing one under it (`pose_below_glass`, from the
// chained poses). `cameras` hold the initial intrinsics and the chained cam_from_world; the
// plate normal in each camera's frame comes from that rotation and `plate` (the prior), the
// thickness from the prior too. `view_of_edge` gives, per edge, its index into data.views.
GlassViewRefinement RefineEdgesThroughGlass(const CalibrationData& data, const GlassPlate& plate,
                                            const std::vector<RigCamera>& cameras,
                                            const std::vector<bool>& pose_below_glass,
                                            const std::vector<int>& view_of_edge,
                                            std::vector<ViewGraphEdge>* edges);

}  // namespace footscan
