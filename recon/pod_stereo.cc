#include "recon/pod_stereo.h"

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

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
  check.GreaterEqual("below_glass_tolerance_m", below_glass_tolerance_m, 0.0);
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kMinAboveGlass = 1e-6;  // clamped points sit 1 um above the glass top
constexpr int kRoiScale = 4;              // the ROI is found on the mask at 1/4 resolution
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
  const cv::Rect crop(x0, y0, width, height);
  const cv::Rect inside = crop & cv::Rect(0, 0, view.map_x.cols, view.map_x.rows);
  cv::Mat out;
  if (inside == crop) {
    cv::remap(source, out, view.map_x(crop), view.map_y(crop), interpolation,
              cv::BORDER_CONSTANT, cv::Scalar(0));
    return out;
  }
  cv::Mat1f map_x(height, width, -1.f), map_y(height, width, -1.f);
  if (inside.area() > 0) {
    const cv::Rect target(inside.x - x0, inside.y - y0, inside.width, inside.height);
    view.map_x(inside).copyTo(map_x(target));
    view.map_y(inside).copyTo(map_y(target));
  }
  cv::remap(source, out, map_x, map_y, interpolation, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

// Closest points of two rays: parameters along each (least squares midpoint of the pair).
// False for (nearly) parallel rays or rays meeting more than 1 cm behind their origins.
bool ClosestParameters(const WorldRay& a, const WorldRay& b, double* ta, double* tb) {
  const Eigen::Vector3d w = a.origin - b.origin;
  const double ab = a.direction.dot(b.direction);
  const double denominator = 1.0 - ab * ab;
  if (denominator < 1e-8) return false;
  const double aw = a.direction.dot(w), bw = b.direction.dot(w);
  *ta = (ab * bw - aw) / denominator;
  *tb = (bw - ab * aw) / denominator;
  return *ta > -0.01 && *tb > -0.01;
}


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
  const cv::Size small((rect_.width + kRoiScale - 1) / kRoiScale,
                       (rect_.height + kRoiScale - 1) / kRoiScale);
  cv::resize(rect_.views[0].map_x, roi_map_x_, small, 0, 0, cv::INTER_NEAREST);
  cv::resize(rect_.views[0].map_y, roi_map_y_, small, 0, 0, cv::INTER_NEAREST);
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
  cv::Mat small_mask;
  cv::remap(ref_mask, small_mask, roi_map_x_, roi_map_y_, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
            cv::Scalar(0));
  std::vector<cv::Point> nonzero;
  cv::findNonZero(small_mask, nonzero);
  if (nonzero.empty()) {
    summary.note = "empty mask: no foreground in the reference camera";
    summary.rectify_seconds = Seconds(start);
    return result;
  }
  const cv::Rect small_box = cv::boundingRect(nonzero);
  const int margin = options_.roi_margin_px + options_.match.zncc_window_px + kRoiScale;
  const int x0 = std::max(0, small_box.x * kRoiScale - margin);
  const int y0 = std::max(0, small_box.y * kRoiScale - margin);
  const int x1 = std::min(rect_.width, (small_box.x + small_box.width) * kRoiScale + margin);
  const int y1 = std::min(rect_.height, (small_box.y + small_box.height) * kRoiScale + margin);
  const cv::Mat roi_mask =
      RemapCrop(ref_mask, rect_.views[0], x0, y0, x1 - x0, y1 - y0, cv::INTER_NEAREST);
  summary.roi_width = x1 - x0;
  summary.roi_height = y1 - y0;
  const cv::Mat ref_full = ToCvMat(images.ref_image), other_full = ToCvMat(images.other_image);
  // Crops for disparities [min_disparity, min_disparity + num_disparities): the left crop
  // starts `pad` columns before the ROI (SGBM leaves its first columns unmatched), the right
  // crop is shifted by min_disparity so that the matcher searches [0, num_disparities).
  int min_disparity = rect_.min_disparity;
  int num_disparities = rect_.max_disparity - rect_.min_disparity;
  int crop_x = 0, width = 0;
  const int height = y1 - y0;
  cv::Mat left, right, crop_mask;
  const auto make_crops = [&]() {
    const int pad = num_disparities + 2 * options_.match.zncc_window_px;
    crop_x = x0 - pad;
    width = x1 - crop_x;
    left = RemapCrop(ref_full, rect_.views[0], crop_x, y0, width, height, cv::INTER_LINEAR);
    right = RemapCrop(other_full, rect_.views[1], crop_x - min_disparity, y0, width, height,
                      cv::INTER_LINEAR);
    crop_mask = cv::Mat(height, width, CV_8UC1, cv::Scalar(0));
    roi_mask.copyTo(crop_mask(cv::Rect(x0 - crop_x, 0, x1 - x0, height)));
  };
  make_crops();
  summary.rectify_seconds = Seconds(start);
  start = Clock::now();
  const std::optional<DisparityRange> disparity_range =
      EstimateDisparityRange(left, right, crop_mask, num_disparities, options_.match);
  summary.range_seconds = Seconds(start);
  start = Clock::now();
  if (disparity_range) {
    min_disparity += disparity_range->first;
    num_disparities = disparity_range->last - disparity_range->first;
    make_crops();
  }
  summary.min_disparity = min_disparity;
  summary.num_disparities = num_disparities;
  summary.mask_pixels = static_cast<size_t>(cv::countNonZero(crop_mask));
  summary.rectify_seconds += Seconds(start);

  const DisparityResult match =
      MatchRectifiedPair(left, right, crop_mask, num_disparities, options_.match);
  summary.sgbm_seconds = match.sgbm_seconds;
  summary.refine_seconds = match.refine_seconds;

  start = Clock::now();
  const cv::Mat other_mask = images.other_mask.empty() ? cv::Mat() : ToCvMat(images.other_mask);
  // Per ROI row: its samples, their distance from the reference (virtual) centre for the
  // normals' depth-jump test, and the ROI grid's index into the row.
  const int roi_width = x1 - x0;
  std::vector<std::vector<DepthSample>> rows(static_cast<size_t>(height));
  std::vector<std::vector<float>> ranges(static_cast<size_t>(height));
  cv::Mat1i index(height, roi_width, -1);
  std::vector<PodRejections> rejections(static_cast<size_t>(height));
  const Eigen::Vector3d center = rect_.views[0].center_in_world;
  ParallelFor(0, static_cast<size_t>(height), [&](size_t row) {
    const int i = static_cast<int>(row);
    const int y = y0 + i;
    PodRejections& rejected = rejections[row];
    for (int c = 0; c < roi_width; ++c) {
      const int j = c + x0 - crop_x;
      const float d = match.disparity(i, j);
      if (std::isnan(d)) continue;
      ++rejected.matched;
      const int x_ref = x0 + c;
      const double x_other = x_ref - (min_disparity + static_cast<double>(d));
      const std::optional<Eigen::Vector2d> ref_pixel = LookupMap(rect_.views[0], x_ref, y);
      const std::optional<Eigen::Vector2d> other_pixel = LookupMap(rect_.views[1], x_other, y);
      if (!ref_pixel || !other_pixel) {
        ++rejected.outside;
        continue;
      }
      if (!other_mask.empty()) {
        const int u = static_cast<int>(std::lround(other_pixel->x()));
        const int v = static_cast<int>(std::lround(other_pixel->y()));
        if (u < 0 || v < 0 || u >= other_mask.cols || v >= other_mask.rows ||
            other_mask.at<uint8_t>(v, u) == 0) {
          ++rejected.other_mask;
          continue;
        }
      }
      // In air the rectified rays are the real distorted pinhole rays (exact maps); through
      // the glass the real pixels are unprojected with the refractive model.
      const std::optional<WorldRay> ref_ray =
          rect_.refractive ? ref_model_.Ray(*ref_pixel) : rect_.VirtualRay(0, x_ref, y);
      const std::optional<WorldRay> other_ray =
          rect_.refractive ? other_model_.Ray(*other_pixel) : rect_.VirtualRay(1, x_other, y);
      double t_ref = 0.0, t_other = 0.0;
      if (!ref_ray || !other_ray || !ClosestParameters(*ref_ray, *other_ray, &t_ref, &t_other)) {
        ++rejected.outside;
        continue;
      }
      Eigen::Vector3d point = ref_ray->origin + t_ref * ref_ray->direction;
      const Eigen::Vector3d other_point = other_ray->origin + t_other * other_ray->direction;
      if ((point - other_point).norm() > options_.max_ray_gap_m) {
        ++rejected.ray_gap;
        continue;
      }
      if (rect_.refractive) {
        // The ray starts on the glass top, so t is the height along the ray: noise puts half
        // of the sole in contact a little below the glass, where nothing can be.
        if (t_ref < -options_.below_glass_tolerance_m) {
          ++rejected.below_glass;
          continue;
        }
        if (t_ref < kMinAboveGlass && options_.clamp_to_glass) {
          ++rejected.clamped_to_glass;
          point = ref_ray->origin + kMinAboveGlass * ref_ray->direction;
        }
      } else if (t_ref <= 0.0) {
        ++rejected.outside;
        continue;
      }
      if (!volume_.Contains(point, options_.volume_margin_m)) {
        ++rejected.volume;
        continue;
      }
      DepthSample sample;
      sample.point_in_world = point.cast<float>();
      sample.ray_origin_in_world = ref_ray->origin.cast<float>();
      sample.ray_direction = ref_ray->direction.cast<float>();
      sample.pixel = ref_pixel->cast<float>();
      sample.confidence = match.confidence(i, j);
      index(i, c) = static_cast<int>(rows[row].size());
      rows[row].push_back(sample);
      ranges[row].push_back(static_cast<float>((point - center).norm()));
    }
  });
  for (const PodRejections& r : rejections) {
    summary.matched_pixels += r.matched;
    summary.rejected.outside += r.outside;
    summary.rejected.other_mask += r.other_mask;
    summary.rejected.ray_gap += r.ray_gap;
    summary.rejected.volume += r.volume;
    summary.rejected.below_glass += r.below_glass;
    summary.rejected.clamped_to_glass += r.clamped_to_glass;
  }

  // Normals from the grid: (P(x + s) - P(x - s)) x (P(y + s) - P(y - s)), facing the camera.
  const int s = options_.normal_step_px;
  const auto at = [&](int i, int c) -> std::pair<const DepthSample*, float> {
    if (i < 0 || c < 0 || i >= height || c >= roi_width || index(i, c) < 0) return {nullptr, 0.f};
    const size_t k = static_cast<size_t>(index(i, c));
    return {&rows[static_cast<size_t>(i)][k], ranges[static_cast<size_t>(i)][k]};
  };
  ParallelFor(0, static_cast<size_t>(height), [&](size_t row) {
    const int i = static_cast<int>(row);
    for (int c = 0; c < roi_width; ++c) {
      if (index(i, c) < 0) continue;
      DepthSample& sample = rows[row][static_cast<size_t>(index(i, c))];
      const float range = ranges[row][static_cast<size_t>(index(i, c))];
      const std::pair<const DepthSample*, float> n[4] = {at(i, c - s), at(i, c + s),
                                                         at(i - s, c), at(i + s, c)};
      bool usable = true;
      for (const auto& [neighbour, neighbour_range] : n) {
        usable = usable && neighbour != nullptr &&
                 std::abs(neighbour_range - range) < options_.max_depth_jump * range;
      }
      if (!usable) continue;
      Eigen::Vector3f normal = (n[1].first->point_in_world - n[0].first->point_in_world)
                                   .cross(n[3].first->point_in_world - n[2].first->point_in_world);
      if (!(normal.norm() > 0.f)) continue;
      normal.normalize();
      if (normal.dot(sample.ray_direction) > 0.f) normal = -normal;
      sample.normal_in_world = normal;
    }
  });
  size_t total = 0;
  for (const auto& row : rows) total += row.size();
  depth.samples.reserve(total);
  for (const auto& row : rows) depth.samples.insert(depth.samples.end(), row.begin(), row.end());
  summary.samples = depth.samples.size();
  if (depth.samples.empty()) summary.note = "no match survived the checks";
  summary.triangulate_seconds = Seconds(start);
  return result;
}

}  // namespace footscan
