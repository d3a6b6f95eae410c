#include "recon/pod_stereo.h"

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {

void PodStereoOptions::Check() const {
  match.Check();
  OptionChecker check("PodStereoOptions");
  check.Greater("max_ray_gap_m", max_ray_gap_m, 0.0);
  check.GreaterEqual("volume_margin_m", volume_margin_m, 0.0);
  check.InRange("normal_step_px", normal_step_px, 1, 8);
  check.That("max_depth_jump", max_depth_jump, max_depth_jump > 0.0 && max_depth_jump <= 1.0,
             "must be in (0, 1]");
  check.GreaterEqual("roi_margin_px", roi_margin_px, 0);
}

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

void CheckImage(const ImageView& image, const RigCamera& camera, const char* what,
                const std::string& pod) {
  if (image.width() != camera.width || image.height() != camera.height ||
      image.channels() != 1 || image.format().sample != SampleType::kU8) {
    throw InvalidArgument(fmt::format(
        "pod '{}': the {} of camera {} ('{}') is {}x{} with {} channel(s); expected 8-bit mono "
        "{}x{} as in the rig", pod, what, camera.id, camera.name, image.width(), image.height(),
        image.channels(), camera.width, camera.height));
  }
}

// Resamples `source` into a crop of the rectified image: crop pixel (i, j) is rectified pixel
// (x0 + j, y0 + i); nothing maps outside the rectified image.
cv::Mat RemapCrop(const cv::Mat& source, const RectifiedView& view, int x0, int y0, int width,
                  int height, int interpolation) {
  cv::Mat1f map_x(height, width, -1.f), map_y(height, width, -1.f);
  for (int i = 0; i < height; ++i) {
    const int y = y0 + i;
    if (y < 0 || y >= view.map_x.rows) continue;
    for (int j = 0; j < width; ++j) {
      const int x = x0 + j;
      if (x < 0 || x >= view.map_x.cols) continue;
      map_x(i, j) = view.map_x(y, x);
      map_y(i, j) = view.map_y(y, x);
    }
  }
  cv::Mat out;
  cv::remap(source, out, map_x, map_y, interpolation, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

// Closest points of two rays: parameters along each (least squares midpoint of the pair).
bool ClosestParameters(const WorldRay& a, const WorldRay& b, double* ta, double* tb) {
  const Eigen::Vector3d w = a.origin - b.origin;
  const double ab = a.direction.dot(b.direction);
  const double denominator = 1.0 - ab * ab;
  if (denominator < 1e-8) return false;
  const double aw = a.direction.dot(w), bw = b.direction.dot(w);
  *ta = (ab * bw - aw) / denominator;
  *tb = (bw - ab * aw) / denominator;
  return *ta > 0.0 && *tb > 0.0;
}

struct GridSample {
  bool valid = false;
  double t = 0.0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  WorldRay ray;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  float confidence = 0.f;
};

}  // namespace

PodStereo::PodStereo(const Rig& rig, PodRectification rect, const ScanVolume& volume,
                     const PodStereoOptions& options, bool refraction)
    : rect_(std::move(rect)),
      ref_model_(rig.Camera(rect_.views[0].camera_id), rig.plate, refraction),
      other_model_(rig.Camera(rect_.views[1].camera_id), rig.plate, refraction),
      cameras_{rig.Camera(rect_.views[0].camera_id), rig.Camera(rect_.views[1].camera_id)},
      volume_(volume),
      options_(options) {
  options_.Check();
  volume_.Check();
}

PodDepthResult PodStereo::Compute(const PodImages& images) const {
  PodDepthResult result;
  PodDepthSummary& summary = result.summary;
  summary.pod = rect_.pod;
  summary.ref_camera = cameras_[0].id;
  summary.other_camera = cameras_[1].id;
  DepthMap& depth = result.depth;
  depth.camera_id = cameras_[0].id;
  depth.pod = rect_.pod;
  depth.width = cameras_[0].width;
  depth.height = cameras_[0].height;
  CheckImage(images.ref_image, cameras_[0], "image", rect_.pod);
  CheckImage(images.other_image, cameras_[1], "image", rect_.pod);
  if (!images.ref_mask.empty()) CheckImage(images.ref_mask, cameras_[0], "mask", rect_.pod);
  if (!images.other_mask.empty()) CheckImage(images.other_mask, cameras_[1], "mask", rect_.pod);

  Clock::time_point start = Clock::now();
  // Region of interest: the reference mask (or the whole image) in rectified coordinates.
  const cv::Mat ref_mask = images.ref_mask.empty()
                               ? cv::Mat(cameras_[0].height, cameras_[0].width, CV_8UC1,
                                         cv::Scalar(255))
                               : ToCvMat(images.ref_mask);
  const cv::Mat full_mask =
      RemapCrop(ref_mask, rect_.views[0], 0, 0, rect_.width, rect_.height, cv::INTER_NEAREST);
  std::vector<cv::Point> nonzero;
  cv::findNonZero(full_mask, nonzero);
  if (nonzero.empty()) {
    summary.note = "empty mask: no foreground in the reference camera";
    summary.rectify_seconds = Seconds(start);
    return result;
  }
  const cv::Rect box = cv::boundingRect(nonzero);
  const int margin = options_.roi_margin_px + options_.match.zncc_window_px;
  const int x0 = std::max(0, box.x - margin), y0 = std::max(0, box.y - margin);
  const int x1 = std::min(rect_.width, box.x + box.width + margin);
  const int y1 = std::min(rect_.height, box.y + box.height + margin);
  const int num_disparities = rect_.max_disparity - rect_.min_disparity;
  const int pad = num_disparities + 2 * options_.match.zncc_window_px;
  const int crop_x = x0 - pad, width = x1 - crop_x, height = y1 - y0;
  summary.roi_width = x1 - x0;
  summary.roi_height = height;
  summary.min_disparity = rect_.min_disparity;
  summary.num_disparities = num_disparities;
  const cv::Mat left = RemapCrop(ToCvMat(images.ref_image), rect_.views[0], crop_x, y0, width,
                                 height, cv::INTER_LINEAR);
  const cv::Mat right = RemapCrop(ToCvMat(images.other_image), rect_.views[1],
                                  crop_x - rect_.min_disparity, y0, width, height,
                                  cv::INTER_LINEAR);
  cv::Mat mask = full_mask(cv::Rect(x0, y0, x1 - x0, height)).clone();
  cv::Mat crop_mask(height, width, CV_8UC1, cv::Scalar(0));
  mask.copyTo(crop_mask(cv::Rect(x0 - crop_x, 0, x1 - x0, height)));
  summary.mask_pixels = static_cast<size_t>(cv::countNonZero(crop_mask));
  summary.rectify_seconds = Seconds(start);

  const DisparityResult match =
      MatchRectifiedPair(left, right, crop_mask, num_disparities, options_.match);
  summary.sgbm_seconds = match.sgbm_seconds;
  summary.refine_seconds = match.refine_seconds;

  start = Clock::now();
  const cv::Mat other_mask = images.other_mask.empty() ? cv::Mat() : ToCvMat(images.other_mask);
  std::vector<GridSample> grid(static_cast<size_t>(width) * height);
  std::atomic<size_t> matched{0};
  ParallelFor(0, static_cast<size_t>(height), [&](size_t row) {
    const int i = static_cast<int>(row);
    const int y = y0 + i;
    for (int j = x0 - crop_x; j < width; ++j) {
      const float d = match.disparity(i, j);
      if (std::isnan(d)) continue;
      ++matched;
      const int x_ref = crop_x + j;
      const double x_other = x_ref - (rect_.min_disparity + static_cast<double>(d));
      const std::optional<Eigen::Vector2d> ref_pixel = LookupMap(rect_.views[0], x_ref, y);
      const std::optional<Eigen::Vector2d> other_pixel = LookupMap(rect_.views[1], x_other, y);
      if (!ref_pixel || !other_pixel) continue;
      if (!other_mask.empty()) {
        const int u = static_cast<int>(std::lround(other_pixel->x()));
        const int v = static_cast<int>(std::lround(other_pixel->y()));
        if (u < 0 || v < 0 || u >= other_mask.cols || v >= other_mask.rows ||
            other_mask.at<uint8_t>(v, u) == 0) {
          continue;
        }
      }
      const std::optional<WorldRay> ref_ray = ref_model_.Ray(*ref_pixel);
      const std::optional<WorldRay> other_ray = other_model_.Ray(*other_pixel);
      double t_ref = 0.0, t_other = 0.0;
      if (!ref_ray || !other_ray || !ClosestParameters(*ref_ray, *other_ray, &t_ref, &t_other)) {
        continue;
      }
      const Eigen::Vector3d point = ref_ray->origin + t_ref * ref_ray->direction;
      const Eigen::Vector3d other_point = other_ray->origin + t_other * other_ray->direction;
      if ((point - other_point).norm() > options_.max_ray_gap_m) continue;
      if (!volume_.Contains(point, options_.volume_margin_m)) continue;
      GridSample& sample = grid[static_cast<size_t>(i) * width + j];
      sample.valid = true;
      sample.t = t_ref;
      sample.point = point;
      sample.ray = *ref_ray;
      sample.pixel = *ref_pixel;
      sample.confidence = match.confidence(i, j);
    }
  });
  summary.matched_pixels = matched.load();

  // Normals from the grid: (P(x + s) - P(x - s)) x (P(y + s) - P(y - s)), facing the camera.
  const int s = options_.normal_step_px;
  const auto at = [&](int i, int j) -> const GridSample* {
    if (i < 0 || j < 0 || i >= height || j >= width) return nullptr;
    const GridSample& g = grid[static_cast<size_t>(i) * width + j];
    return g.valid ? &g : nullptr;
  };
  for (int i = 0; i < height; ++i) {
    for (int j = 0; j < width; ++j) {
      const GridSample* g = at(i, j);
      if (g == nullptr) continue;
      DepthSample out;
      out.point_in_world = g->point.cast<float>();
      out.ray_origin_in_world = g->ray.origin.cast<float>();
      out.ray_direction = g->ray.direction.cast<float>();
      out.pixel = g->pixel.cast<float>();
      out.confidence = g->confidence;
      const GridSample* neighbours[4] = {at(i, j - s), at(i, j + s), at(i - s, j), at(i + s, j)};
      bool usable = true;
      for (const GridSample* n : neighbours) {
        usable = usable && n != nullptr && std::abs(n->t - g->t) < options_.max_depth_jump * g->t;
      }
      if (usable) {
        Eigen::Vector3d normal = (neighbours[1]->point - neighbours[0]->point)
                                     .cross(neighbours[3]->point - neighbours[2]->point);
        if (normal.norm() > 0.0) {
          normal.normalize();
          if (normal.dot(g->ray.direction) > 0.0) normal = -normal;
          out.normal_in_world = normal.cast<float>();
        }
      }
      depth.samples.push_back(out);
    }
  }
  summary.samples = depth.samples.size();
  if (depth.samples.empty()) summary.note = "no match survived the checks";
  summary.triangulate_seconds = Seconds(start);
  return result;
}

}  // namespace footscan
