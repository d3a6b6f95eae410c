#include "calib/view_consensus.h"

#include <algorithm>
#include <limits>
#include <map>

#include "calib/board.h"
#include "calib/pinhole_camera.h"

namespace footscan {
namespace {

double Median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::infinity();
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// Everything needed to score one view: its detection and its PnP pose (front frame).
struct ScoredView {
  int camera = 0;
  int pose = 0;
  const BoardDetection* detection = nullptr;
  Rigid3d cam_from_board;
};

class Scorer {
 public:
  Scorer(const CalibrationData& data, const BundleInput& input)
      : input_(input),
        corners_{BoardCornerPositions(data.board, BoardFace::kFront),
                 data.board.double_sided ? BoardCornerPositions(data.board, BoardFace::kBack)
                                         : std::vector<Eigen::Vector3d>{}} {}

  // Median corner error of a view for a given cam_from_board (pinhole projection).
  double ViewError(const ScoredView& view, const Rigid3d& cam_from_board) const {
    const std::array<double, kPinholeNumParams> k = input_.cameras[view.camera].intrinsics.ToArray();
    const auto& corners = corners_[view.detection->face == BoardFace::kFront ? 0 : 1];
    std::vector<double> errors;
    errors.reserve(view.detection->size());
    for (size_t i = 0; i < view.detection->size(); ++i) {
      const Eigen::Vector3d in_cam = cam_from_board * corners[view.detection->corner_ids[i]];
      Eigen::Vector2d pixel;
      if (in_cam.z() <= 0.0 || !PinholeProjectFromCam(k.data(), in_cam.data(), pixel.data())) {
        errors.push_back(1e6);
        continue;
      }
      errors.push_back((pixel - view.detection->pixels[i]).norm());
    }
    return Median(std::move(errors));
  }

 private:
  const BundleInput& input_;
  const std::vector<Eigen::Vector3d> corners_[2];
};

}  // namespace

ConsensusSummary RefineByConsensus(const CalibrationData& data,
                                   const std::vector<ViewGraphEdge>& edges, int rounds,
                                   BundleInput* input) {
  // The detections of every (camera, pose) edge; the face with the most corners if both.
  std::map<std::pair<int, int>, const BoardDetection*> detections;
  for (const CalibrationView& view : data.views) {
    const BoardDetection*& slot = detections[{view.camera_index, view.frame_index}];
    if (slot == nullptr || slot->size() < view.detection.size()) slot = &view.detection;
  }
  std::vector<ScoredView> views;
  for (const ViewGraphEdge& edge : edges) {
    const auto it = detections.find({edge.camera_index, edge.pose_index});
    if (it == detections.end() || it->second->size() != static_cast<size_t>(edge.num_corners)) continue;
    views.push_back({edge.camera_index, edge.pose_index, it->second, edge.cam_from_board});
  }
  std::vector<std::vector<const ScoredView*>> by_pose(input->world_from_board.size());
  std::vector<std::vector<const ScoredView*>> by_camera(input->cameras.size());
  for (const ScoredView& view : views) {
    by_pose[view.pose].push_back(&view);
    by_camera[view.camera].push_back(&view);
  }
  const Scorer scorer(data, *input);
  auto view_error = [&](const ScoredView& view, const Rigid3d& cam_from_world,
                        const Rigid3d& world_from_board) {
    return scorer.ViewError(view, cam_from_world * world_from_board);
  };
  auto median_all = [&] {
    std::vector<double> errors;
    for (const ScoredView& view : views) {
      errors.push_back(view_error(view, input->cameras[view.camera].cam_from_world,
                                  input->world_from_board[view.pose]));
    }
    return Median(std::move(errors));
  };
  ConsensusSummary summary;
  summary.initial_median_px = median_all();
  for (int round = 0; round < rounds; ++round) {
    int changed = 0;
    for (size_t p = 0; p < by_pose.size(); ++p) {
      if (static_cast<int>(p) == input->fixed_pose || by_pose[p].size() < 2) continue;
      auto score = [&](const Rigid3d& world_from_board) {
        std::vector<double> errors;
        for (const ScoredView* view : by_pose[p]) {
          errors.push_back(view_error(*view, input->cameras[view->camera].cam_from_world, world_from_board));
        }
        return Median(std::move(errors));
      };
      double best = score(input->world_from_board[p]);
      for (const ScoredView* candidate : by_pose[p]) {
        const Rigid3d pose =
            input->cameras[candidate->camera].cam_from_world.Inverse() * candidate->cam_from_board;
        const double error = score(pose);
        if (error < 0.999 * best) {
          best = error;
          input->world_from_board[p] = pose;
          ++changed;
        }
      }
    }
    for (size_t c = 0; c < by_camera.size(); ++c) {
      if (static_cast<int>(c) == input->fixed_camera || by_camera[c].empty()) continue;
      auto score = [&](const Rigid3d& cam_from_world) {
        std::vector<double> errors;
        for (const ScoredView* view : by_camera[c]) {
          errors.push_back(view_error(*view, cam_from_world, input->world_from_board[view->pose]));
        }
        return Median(std::move(errors));
      };
      double best = score(input->cameras[c].cam_from_world);
      for (const ScoredView* candidate : by_camera[c]) {
        const Rigid3d camera =
            candidate->cam_from_board * input->world_from_board[candidate->pose].Inverse();
        const double error = score(camera);
        if (error < 0.999 * best) {
          best = error;
          input->cameras[c].cam_from_world = camera;
          ++changed;
        }
      }
    }
    summary.num_changed += changed;
    if (changed == 0) break;
  }
  summary.final_median_px = median_all();
  return summary;
}

}  // namespace footscan
