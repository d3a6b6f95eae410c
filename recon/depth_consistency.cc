#include "recon/depth_consistency.h"

#include <fmt/format.h>
#include <opencv2/core/mat.hpp>

#include <atomic>
#include <chrono>
#include <cmath>

#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {

void DepthConsistencyOptions::Check() const {
  OptionChecker check("DepthConsistencyOptions");
  check.Greater("depth_tolerance_m", depth_tolerance_m, 0.0);
  check.GreaterEqual("relative_tolerance", relative_tolerance, 0.0);
  check.Greater("max_reprojection_px", max_reprojection_px, 0.0);
  check.GreaterEqual("min_agreeing_views", min_agreeing_views, 0);
}

std::string DepthConsistencySummary::BriefReport() const {
  return fmt::format(
      "kept {} of {} samples ({} disagreeing and {} unjudged dropped, {} kept unjudged) in "
      "{:.3f} s", kept_samples, input_samples, dropped_disagreeing, dropped_unjudged,
      kept_unjudged, seconds);
}

namespace {

// Sample index per reference-camera pixel (nearest pixel of the sample), -1 where none.
cv::Mat1i IndexImage(const DepthMap& map) {
  cv::Mat1i index(map.height, map.width, -1);
  for (size_t s = 0; s < map.samples.size(); ++s) {
    const int u = static_cast<int>(std::lround(map.samples[s].pixel.x()));
    const int v = static_cast<int>(std::lround(map.samples[s].pixel.y()));
    if (u >= 0 && v >= 0 && u < map.width && v < map.height) index(v, u) = static_cast<int>(s);
  }
  return index;
}

enum class Verdict { kAgree, kDisagree, kCannotJudge };

// Rig::Project refuses points below the glass top; a reconstructed sole point a fraction of a
// millimetre below it is judged where it touches the glass.
Eigen::Vector3d OntoTop(const Rig& rig, const Eigen::Vector3d& point) {
  if (!rig.plate) return point;
  const double below = rig.plate->offset_m - rig.plate->normal.dot(point);
  return below > 0.0 ? Eigen::Vector3d(point + below * rig.plate->normal) : point;
}

Verdict Judge(const Rig& rig, const DepthMap& own, const DepthSample& sample, const DepthMap& other,
              const cv::Mat1i& other_index, const DepthConsistencyOptions& options) {
  const Eigen::Vector3d x = sample.point_in_world.cast<double>();
  const ProjectionResult projected = rig.Project(other.camera_id, OntoTop(rig, x));
  if (!projected.ok()) return Verdict::kCannotJudge;
  const int u = static_cast<int>(std::lround(projected.pixel.x()));
  const int v = static_cast<int>(std::lround(projected.pixel.y()));
  if (u < 0 || v < 0 || u >= other.width || v >= other.height) return Verdict::kCannotJudge;
  const int k = other_index(v, u);
  if (k < 0) return Verdict::kCannotJudge;
  const DepthSample& y = other.samples[static_cast<size_t>(k)];
  const Eigen::Vector3d origin = y.ray_origin_in_world.cast<double>();
  const Eigen::Vector3d direction = y.ray_direction.cast<double>();
  const double t_x = (x - origin).dot(direction);
  const double t_y = (y.point_in_world.cast<double>() - origin).dot(direction);
  const double tolerance = options.depth_tolerance_m + options.relative_tolerance * t_y;
  if (t_x < t_y - tolerance) return Verdict::kDisagree;
  if (t_x > t_y + tolerance) return Verdict::kCannotJudge;
  const ProjectionResult back =
      rig.Project(own.camera_id, OntoTop(rig, y.point_in_world.cast<double>()));
  if (!back.ok()) return Verdict::kCannotJudge;
  // A sample j sees at a grazing angle may reproject far from X's pixel although both lie on
  // one surface: that is no evidence either way.
  return (back.pixel - sample.pixel.cast<double>()).norm() <= options.max_reprojection_px
             ? Verdict::kAgree
             : Verdict::kCannotJudge;
}

}  // namespace

DepthConsistencySummary FilterConsistentDepth(const Rig& rig, std::vector<DepthMap>& maps,
                                              const DepthConsistencyOptions& options) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  DepthConsistencySummary summary;
  std::vector<cv::Mat1i> indices;
  for (const DepthMap& map : maps) {
    rig.Camera(map.camera_id);  // NotFound for a camera the rig does not have
    indices.push_back(IndexImage(map));
    summary.input_samples += map.samples.size();
  }
  std::vector<std::vector<uint8_t>> keep(maps.size());
  std::atomic<size_t> disagreeing{0}, unjudged_dropped{0}, unjudged_kept{0};
  for (size_t i = 0; i < maps.size(); ++i) {
    keep[i].assign(maps[i].samples.size(), 0);
    ParallelFor(0, maps[i].samples.size(), [&](size_t s) {
      int agree = 0, judged = 0;
      for (size_t j = 0; j < maps.size(); ++j) {
        if (j == i || maps[j].samples.empty()) continue;
        const Verdict verdict =
            Judge(rig, maps[i], maps[i].samples[s], maps[j], indices[j], options);
        if (verdict == Verdict::kCannotJudge) continue;
        ++judged;
        if (verdict == Verdict::kAgree) ++agree;
      }
      if (judged == 0) {
        if (options.drop_unjudged) {
          ++unjudged_dropped;
          return;
        }
        ++unjudged_kept;
        keep[i][s] = 1;
        return;
      }
      if (agree >= std::min(options.min_agreeing_views, judged)) {
        keep[i][s] = 1;
      } else {
        ++disagreeing;
      }
    }, 256);
  }
  for (size_t i = 0; i < maps.size(); ++i) {
    std::vector<DepthSample> kept;
    kept.reserve(maps[i].samples.size());
    for (size_t s = 0; s < maps[i].samples.size(); ++s) {
      if (keep[i][s]) kept.push_back(maps[i].samples[s]);
    }
    summary.kept_samples += kept.size();
    maps[i].samples = std::move(kept);
  }
  summary.dropped_disagreeing = disagreeing.load();
  summary.dropped_unjudged = unjudged_dropped.load();
  summary.kept_unjudged = unjudged_kept.load();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace footscan
