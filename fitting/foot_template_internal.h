// Internals of the foot template shared by its geometry (foot_template.cc) and its rig
// (foot_template_rig.cc): where each vertex came from, which the skinning weights need.
#pragma once

#include "fitting/foot_template.h"

#include <Eigen/Core>

#include <array>
#include <vector>

namespace footscan::foot_internal {

// Where a vertex lies in the construction.
enum class FootRegion { kLeg, kBody, kWeb, kToe };

struct FootVertexInfo {
  FootRegion region = FootRegion::kBody;
  // kWeb and kToe: share of each toe (a web column between two toes is half each).
  std::array<double, 5> toe_share = {0, 0, 0, 0, 0};
  double toe_fraction = 0;  // kToe: position along the free toe, 0 at the web, 1 at the tip
};

// The geometry before rigging.
struct FootGeometry {
  VertexMatrix vertices;
  FaceMatrix faces;
  std::vector<FootVertexInfo> info;
  std::vector<int> leg_cut_loop;
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> joints;  // J x 3
  std::array<double, 5> toe_center_x = {0, 0, 0, 0, 0};              // toe axes at the web, m
};

FootGeometry BuildFootGeometry(const FootShapeParams& params);

// Smooth, sparse (<= 4 joints per vertex) weights from the construction (see the .cc).
Eigen::MatrixXd FootSkinningWeights(const FootShapeParams& params, const FootGeometry& geometry);

}  // namespace footscan::foot_internal
