// Initial extrinsics from the co-visibility graph of cameras and board poses. Nodes are the
// cameras and the board poses; an edge is one camera seeing one pose, carrying the relative
// pose cam_from_board estimated from that single view (PnP with the camera's initial
// intrinsics) and its number of corners. From the root (a board pose whose world_from_board is
// known, e.g. the board lying on the glass, or a camera taken as the world) the graph is
// traversed along a maximum spanning tree by corner count (Prim's algorithm), so each node is
// reached through the best-observed views; every camera then gets cam_from_world and every
// reachable pose world_from_board by chaining the relative poses. The bundle adjustment
// refines them all.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/rigid3.h"

namespace footscan {

struct ViewGraphEdge {
  int camera_index = 0;
  int pose_index = 0;
  Rigid3d cam_from_board;  // from this view alone
  int num_corners = 0;     // weight: more corners, more trusted
};

struct ViewGraphRoot {
  int pose_index = -1;        // a pose of known world_from_board (or -1)
  Rigid3d world_from_board;   // used if pose_index >= 0
  int camera_index = -1;      // else a camera taken as the world (cam_from_world = identity)
};

struct ViewGraphInitialization {
  std::vector<Rigid3d> cam_from_world;                  // per camera
  std::vector<std::optional<Rigid3d>> world_from_board;  // per pose; nullopt if unreachable
};

// Throws FailedPrecondition naming the cameras that cannot be reached from the root (and
// InvalidArgument for indices out of range or an unset root).
ViewGraphInitialization InitializeFromViewGraph(int num_cameras, int num_poses,
                                                const std::vector<ViewGraphEdge>& edges,
                                                const ViewGraphRoot& root,
                                                const std::vector<std::string>& camera_names);

}  // namespace footscan
