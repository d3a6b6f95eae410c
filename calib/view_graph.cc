#include "calib/view_graph.h"

#include <fmt/format.h>

#include <queue>
#include <tuple>

#include "core/error.h"

namespace footscan {

ViewGraphInitialization InitializeFromViewGraph(int num_cameras, int num_poses,
                                                const std::vector<ViewGraphEdge>& edges,
                                                const ViewGraphRoot& root,
                                                const std::vector<std::string>& camera_names) {
  if (static_cast<int>(camera_names.size()) != num_cameras) {
    throw InvalidArgument("InitializeFromViewGraph: one name per camera expected");
  }
  const bool pose_root = root.pose_index >= 0;
  if ((pose_root && root.pose_index >= num_poses) ||
      (!pose_root && (root.camera_index < 0 || root.camera_index >= num_cameras))) {
    throw InvalidArgument("InitializeFromViewGraph: the root is not a valid pose or camera");
  }
  // Adjacency: node ids 0..num_cameras-1 are cameras, num_cameras.. are poses.
  std::vector<std::vector<int>> adjacency(num_cameras + num_poses);
  for (size_t e = 0; e < edges.size(); ++e) {
    const ViewGraphEdge& edge = edges[e];
    if (edge.camera_index < 0 || edge.camera_index >= num_cameras || edge.pose_index < 0 ||
        edge.pose_index >= num_poses) {
      throw InvalidArgument(fmt::format("InitializeFromViewGraph: edge {} is out of range", e));
    }
    adjacency[edge.camera_index].push_back(static_cast<int>(e));
    adjacency[num_cameras + edge.pose_index].push_back(static_cast<int>(e));
  }
  std::vector<std::optional<Rigid3d>> world_from_node(num_cameras + num_poses);
  const int root_node = pose_root ? num_cameras + root.pose_index : root.camera_index;
  world_from_node[root_node] = pose_root ? root.world_from_board : Rigid3d::Identity();
  // Prim's algorithm on -corners: always expand along the heaviest edge leaving the tree.
  std::priority_queue<std::tuple<int, int, int>> frontier;  // corners, edge, from-node
  auto push_edges = [&](int node) {
    for (int e : adjacency[node]) frontier.emplace(edges[e].num_corners, e, node);
  };
  push_edges(root_node);
  while (!frontier.empty()) {
    const auto [corners, e, from] = frontier.top();
    frontier.pop();
    const ViewGraphEdge& edge = edges[e];
    const int camera_node = edge.camera_index;
    const int pose_node = num_cameras + edge.pose_index;
    const int to = from == camera_node ? pose_node : camera_node;
    if (world_from_node[to]) continue;
    // world_from_cam = world_from_board * board_from_cam; world_from_board the other way.
    if (to == camera_node) {
      world_from_node[to] = *world_from_node[from] * edge.cam_from_board.Inverse();
    } else {
      world_from_node[to] = *world_from_node[from] * edge.cam_from_board;
    }
    push_edges(to);
  }
  std::string missing;
  for (int c = 0; c < num_cameras; ++c) {
    if (!world_from_node[c]) missing += (missing.empty() ? "" : ", ") + camera_names[c];
  }
  if (!missing.empty()) {
    throw FailedPrecondition(fmt::format(
        "calibration: cameras not connected to the world frame: {}. No board pose links them to "
        "the other cameras (or to the board on the glass); record framesets where the board is "
        "seen by one of them and by a connected camera at the same time",
        missing));
  }
  ViewGraphInitialization result;
  for (int c = 0; c < num_cameras; ++c) result.cam_from_world.push_back(world_from_node[c]->Inverse());
  for (int p = 0; p < num_poses; ++p) result.world_from_board.push_back(world_from_node[num_cameras + p]);
  return result;
}

}  // namespace footscan
