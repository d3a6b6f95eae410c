#include "calib/detection_truth.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "calib/plate_crossing.h"
#include "core/error.h"

namespace footscan {
namespace {

// Errors (detected - true) of one kind, summarised.
DetectionErrorStats Summarize(const std::vector<Eigen::Vector2d>& errors) {
  DetectionErrorStats stats;
  stats.num_corners = static_cast<int>(errors.size());
  if (errors.empty()) return stats;
  std::vector<double> norms;
  double sum2 = 0.0, sum2_near = 0.0;
  int near = 0;
  for (const Eigen::Vector2d& error : errors) {
    stats.mean_px += error / static_cast<double>(errors.size());
    const double norm = error.norm();
    norms.push_back(norm);
    sum2 += norm * norm;
    stats.max_px = std::max(stats.max_px, norm);
    if (norm > 1.0) {
      ++stats.num_far;
    } else {
      sum2_near += norm * norm;
      ++near;
    }
  }
  std::nth_element(norms.begin(), norms.begin() + norms.size() / 2, norms.end());
  stats.median_px = norms[norms.size() / 2];
  stats.rms_all_px = std::sqrt(sum2 / errors.size());
  stats.rms_px = near > 0 ? std::sqrt(sum2_near / near) : 0.0;
  return stats;
}

// The true pixel of a board point, or nullopt. A back-face corner of the board lying on the
// glass is on the top surface: rounding may put it a hair below, so it is lifted by 1 nm.
std::optional<Eigen::Vector2d> TruePixel(const RigCamera& camera, const GlassPlate* plate,
                                         const Eigen::Vector3d& point) {
  ProjectionResult projected = ProjectAcrossPlate(camera, plate, point);
  if (!projected.ok() && plate) {
    projected = ProjectAcrossPlate(camera, plate, point + 1e-9 * plate->normal.normalized());
  }
  if (!projected.ok()) return std::nullopt;
  return projected.pixel;
}

const RigCamera& TruthCamera(const Rig& truth, const std::string& name) {
  for (const RigCamera& camera : truth.cameras) {
    if (camera.name == name) return camera;
  }
  throw InvalidArgument(
      fmt::format("CompareDetectionsWithTruth: camera \"{}\" is not in the true rig", name));
}

}  // namespace

DetectionTruthReport CompareDetectionsWithTruth(
    const CalibrationData& data, const Rig& truth,
    const std::vector<std::optional<Rigid3d>>& world_from_board) {
  if (static_cast<int>(world_from_board.size()) != data.num_frames) {
    throw InvalidArgument(fmt::format("CompareDetectionsWithTruth: {} true poses for {} frames",
                                      world_from_board.size(), data.num_frames));
  }
  const GlassPlate* plate = truth.plate ? &*truth.plate : nullptr;
  const size_t num_cameras = data.cameras.size();
  std::vector<const RigCamera*> cameras;
  for (const RigCamera& camera : data.cameras) cameras.push_back(&TruthCamera(truth, camera.name));
  const std::vector<Eigen::Vector3d> corners[2] = {
      BoardCornerPositions(data.board, BoardFace::kFront),
      data.board.double_sided ? BoardCornerPositions(data.board, BoardFace::kBack)
                              : std::vector<Eigen::Vector3d>{}};
  std::vector<Eigen::Vector2d> all, direct, upward, downward;
  std::vector<std::vector<Eigen::Vector2d>> per_camera(num_cameras), per_direct(num_cameras),
      per_through(num_cameras);
  DetectionTruthReport report;
  report.cameras.resize(num_cameras);
  for (const CalibrationView& view : data.views) {
    const auto& pose = world_from_board[static_cast<size_t>(view.frame_index)];
    if (!pose) continue;
    const RigCamera& camera = *cameras[static_cast<size_t>(view.camera_index)];
    const bool below = plate && BelowGlassMiddle(*plate, *pose * corners[0][0]);
    const PlateCrossing crossing = plate ? CrossingFor(camera.role, below) : PlateCrossing::kNone;
    Eigen::Vector2d view_mean = Eigen::Vector2d::Zero();
    int view_count = 0;
    const auto& face_corners = corners[view.detection.face == BoardFace::kFront ? 0 : 1];
    for (size_t i = 0; i < view.detection.size(); ++i) {
      const Eigen::Vector3d point =
          *pose * face_corners[static_cast<size_t>(view.detection.corner_ids[i])];
      const std::optional<Eigen::Vector2d> pixel = TruePixel(camera, plate, point);
      if (!pixel) continue;
      const Eigen::Vector2d error = view.detection.pixels[i] - *pixel;
      all.push_back(error);
      per_camera[view.camera_index].push_back(error);
      (crossing == PlateCrossing::kNone ? per_direct : per_through)[view.camera_index].push_back(error);
      if (crossing == PlateCrossing::kNone) direct.push_back(error);
      if (crossing == PlateCrossing::kUpward) upward.push_back(error);
      if (crossing == PlateCrossing::kDownward) downward.push_back(error);
      view_mean += error;
      ++view_count;
    }
    ++report.num_views;
    if (view_count >= 6) {
      double& worst = report.cameras[view.camera_index].max_view_bias_px;
      worst = std::max(worst, (view_mean / view_count).norm());
    }
  }
  report.all = Summarize(all);
  report.direct = Summarize(direct);
  report.upward = Summarize(upward);
  report.downward = Summarize(downward);
  for (size_t c = 0; c < num_cameras; ++c) {
    DetectionCameraTruth& camera = report.cameras[c];
    camera.name = data.cameras[c].name;
    camera.all = Summarize(per_camera[c]);
    camera.direct = Summarize(per_direct[c]);
    camera.through = Summarize(per_through[c]);
  }
  return report;
}

namespace {

nlohmann::json StatsJson(const DetectionErrorStats& stats) {
  return {{"num_corners", stats.num_corners}, {"mean_px", {stats.mean_px.x(), stats.mean_px.y()}},
          {"rms_px", stats.rms_px},           {"rms_all_px", stats.rms_all_px},
          {"median_px", stats.median_px},     {"max_px", stats.max_px},
          {"num_far", stats.num_far}};
}

std::string StatsText(const DetectionErrorStats& stats) {
  if (stats.num_corners == 0) return "-";
  return fmt::format("{:5d} corners, mean ({:+.3f}, {:+.3f}), RMS {:.3f} px ({} > 1 px)",
                     stats.num_corners, stats.mean_px.x(), stats.mean_px.y(), stats.rms_px,
                     stats.num_far);
}

}  // namespace

nlohmann::json DetectionTruthJson(const DetectionTruthReport& report) {
  nlohmann::json cameras = nlohmann::json::array();
  for (const DetectionCameraTruth& camera : report.cameras) {
    cameras.push_back({{"name", camera.name},
                       {"all", StatsJson(camera.all)},
                       {"direct", StatsJson(camera.direct)},
                       {"through", StatsJson(camera.through)},
                       {"max_view_bias_px", camera.max_view_bias_px}});
  }
  return {{"all", StatsJson(report.all)},           {"direct", StatsJson(report.direct)},
          {"upward", StatsJson(report.upward)},     {"downward", StatsJson(report.downward)},
          {"num_views", report.num_views},          {"cameras", cameras}};
}

std::string DetectionTruthText(const DetectionTruthReport& report) {
  std::string text = fmt::format("detector against the truth ({} views):\n", report.num_views);
  text += fmt::format("  all:      {}\n  direct:   {}\n  upward:   {}\n  downward: {}\n",
                      StatsText(report.all), StatsText(report.direct), StatsText(report.upward),
                      StatsText(report.downward));
  for (const DetectionCameraTruth& camera : report.cameras) {
    text += fmt::format("  {:>16}: {}; worst view bias {:.3f} px\n", camera.name,
                        StatsText(camera.all), camera.max_view_bias_px);
  }
  return text;
}

}  // namespace footscan
