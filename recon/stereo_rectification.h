// Rectification of one stereo pod: maps that resample both cameras' images into a pair of
// row-aligned virtual pinhole cameras (cv::stereoRectify), the disparity range the scan volume
// allows, and the exact viewing ray of any real pixel.
//
// Cameras above the glass are pinhole cameras with Brown-Conrady distortion; their maps are
// OpenCV's (cv::initUndistortRectifyMap) and exact. A camera under the glass is not a pinhole
// (REFRACTION.md). Its virtual pinhole has the real intrinsics and orientation and sits where
// the slab makes the camera appear paraxially: shifted along the plate normal by
// tau (1 - 1 / n_g) (about 4.1 mm for 12 mm of index 1.52). Its map sends a rectified pixel's
// virtual ray to the reference plane `reference_height_m` above the glass top and projects that
// point exactly through the slab (RefractiveProject), so rectification is exact on the
// reference plane and nearly so around it. The rectification only decides which pixels are
// compared: every match is re-triangulated from the real pixels with the exact model
// (CameraRay), so the residual model error of the virtual pinhole never reaches the points.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include <optional>
#include <string>

#include "calib/rig.h"
#include "core/types.h"

namespace footscan {

// An axis-aligned box in the world frame: where the foot can be.
struct ScanVolume {
  Eigen::Vector3d min = Eigen::Vector3d(-0.175, -0.10, 0.0);  // metres, world
  Eigen::Vector3d max = Eigen::Vector3d(0.175, 0.10, 0.25);   // metres, world
  bool Contains(const Eigen::Vector3d& point, double margin_m = 0.0) const;
  void Check() const;  // InvalidArgument unless min < max on every axis
};

struct RectificationOptions {
  ScanVolume volume;                 // bounds the disparity range
  double reference_height_m = 0.0;   // below-glass pods: exact plane, metres above the glass top
  bool refraction = true;            // false: treat cameras below as plain pinholes (wrong;
                                     // for comparisons)
  double disparity_margin = 0.05;    // relative margin on the disparity range, [0, 1]
  int refractive_map_grid_px = 4;    // below-glass maps: exact every n px, bilinear between,
                                     // [1, 32] (1 = exact everywhere)
  double max_size_factor = 1.5;      // rectified image at most this times the real one per
                                     // axis, [1, 4]
  void Check() const;
};

// The exact model of one real camera: the ray through a real pixel.
class CameraRayModel {
 public:
  CameraRayModel(const RigCamera& camera, const std::optional<GlassPlate>& plate,
                 bool refraction);
  // The last straight segment of the pixel's viewing ray (in air, above the glass for a camera
  // below it); nullopt where the model cannot invert the pixel.
  std::optional<WorldRay> Ray(const Eigen::Vector2d& pixel) const;
  bool refractive() const { return refractive_.has_value(); }

 private:
  PinholeCamera pinhole_;
  Rigid3d cam_from_world_;
  std::optional<RefractiveCamera> refractive_;
};

// One camera of a rectified pair.
struct RectifiedView {
  camera_id_t camera_id = 0;
  cv::Mat1f map_x, map_y;    // rectified pixel -> real pixel (-1 where nothing maps)
  Eigen::Matrix3d rect_from_world = Eigen::Matrix3d::Identity();  // rotation
  Eigen::Vector3d center_in_world = Eigen::Vector3d::Zero();      // (virtual) centre
  // This view's principal point is (cx + cx_shift_px, cy): the other view is shifted by the
  // smallest disparity of the scan volume so that its content lies in the rectified image
  // even for widely separated cameras (disparities of hundreds of pixels). 0 for view 0.
  double cx_shift_px = 0.0;
};

// A rectified pod: view 0 is the reference camera (first of the pod in rig order).
struct PodRectification {
  std::string pod;
  RectifiedView views[2];
  int width = 0, height = 0;   // rectified image size, px (covers both real images)
  double focal_px = 0.0;       // rectified focal length, px
  double cx = 0.0, cy = 0.0;   // rectified principal point of view 0, px (see cx_shift_px)
  // The rectified x axis points from the reference to the other camera, so the reference is
  // the left image: x_other = x_ref - disparity, disparity = focal_px * baseline_m / depth.
  double baseline_m = 0.0;     // between the (virtual) centres, metres
  int min_disparity = 0;       // px, from the scan volume
  int max_disparity = 0;       // px, exclusive
  bool refractive = false;     // pod under the glass with refraction on

  // Rectified pixel of a world point in view k through the virtual pinhole (approximate for
  // refractive views; used for the disparity range only).
  Eigen::Vector2d VirtualProject(int k, const Eigen::Vector3d& point_in_world) const;
  // The ray of rectified pixel (x, y) of view k through the virtual pinhole: for pods in air
  // this is exactly the real camera's ray (the maps are exact), for refractive pods only an
  // approximation (use CameraRayModel on the real pixel).
  WorldRay VirtualRay(int k, double x, double y) const;
};

// Rectifies the pod of cameras `ref_id` and `other_id` of `rig`.
PodRectification RectifyPod(const Rig& rig, camera_id_t ref_id, camera_id_t other_id,
                            const std::string& pod, const RectificationOptions& options);

// Bilinear lookup of a rectified->real map at a fractional rectified position; nullopt outside
// or where a corner does not map.
std::optional<Eigen::Vector2d> LookupMap(const RectifiedView& view, double x, double y);

}  // namespace footscan
