#include "sim/calib_scene_observations.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <fmt/format.h>

#include "core/error.h"
#include "core/options.h"

namespace footscan {
namespace {

// The angle between a face's outward normal and the direction from its centre to `camera`.
double ViewAngle(const BoardDefinition& board, BoardFace face, const Rigid3d& world_from_board,
                 const Eigen::Vector3d& camera) {
  const bool front = face == BoardFace::kFront;
  const Eigen::Vector3d outward = world_from_board.rotation * Eigen::Vector3d(0, 0, front ? -1 : 1);
  const Eigen::Vector3d center = world_from_board * Eigen::Vector3d(
      0.5 * board.PatternWidth(), 0.5 * board.PatternHeight(), front ? 0.0 : board.Thickness());
  return std::acos(std::clamp(outward.dot((camera - center).normalized()), -1.0, 1.0));
}

}  // namespace

void CalibObservationOptions::Check() const {
  OptionChecker check("CalibObservationOptions");
  check.GreaterEqual("noise_px", noise_px, 0.0);
  check.GreaterEqual("min_corners", min_corners, 4);
  check.GreaterEqual("margin_px", margin_px, 0.0);
  check.InRange("max_view_angle_deg", max_view_angle_deg, 1e-3, 90.0);
}

CalibObservations ObserveCalibScene(const Rig& truth, const CalibScene& scene,
                                    const CalibObservationOptions& options) {
  options.Check();
  if (scene.boards.size() != 1) {
    throw InvalidArgument(fmt::format("ObserveCalibScene: the scene has {} boards, expected 1",
                                      scene.boards.size()));
  }
  const BoardDefinition& board = scene.boards.front();
  CalibObservations result;
  CalibrationData& data = result.data;
  data.board = board;
  data.plate = truth.plate;
  data.num_frames = static_cast<int>(scene.poses.size());
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> noise(0.0, options.noise_px);
  double sum2 = 0.0;
  int count = 0;
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    RigCamera start = truth.cameras[c];
    start.cam_from_world = Rigid3d::Identity();
    data.cameras.push_back(start);
    for (const CalibBoardPose& pose : scene.poses) {
      for (BoardFace face : {BoardFace::kFront, BoardFace::kBack}) {
        if (ViewAngle(board, face, pose.world_from_board, truth.cameras[c].center_in_world()) >
            options.max_view_angle_deg * std::numbers::pi / 180.0) {
          continue;
        }
        std::vector<Eigen::Vector2d> pixels;
        std::vector<int> ids;
        CornersInView(truth, truth.cameras[c], board, face, pose.world_from_board,
                      options.margin_px, &pixels, &ids);
        if (static_cast<int>(pixels.size()) < options.min_corners) continue;
        CalibrationView view{static_cast<int>(c), pose.frameset, BoardDetection{face, {}, {}}};
        for (size_t i = 0; i < pixels.size(); ++i) {
          const Eigen::Vector2d offset(noise(rng), noise(rng));
          sum2 += offset.squaredNorm();
          ++count;
          view.detection.corner_ids.push_back(ids[i]);
          view.detection.pixels.push_back(pixels[i] + offset);
        }
        data.views.push_back(std::move(view));
      }
    }
  }
  result.noise_rms_px = count > 0 ? std::sqrt(sum2 / count) : 0.0;
  return result;
}

}  // namespace footscan
