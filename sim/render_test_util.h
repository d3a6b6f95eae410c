// Helpers shared by the renderer's tests: small rigs of one camera, and sub-pixel measurements
// of rendered edges and blobs that are exact for box-filtered (area-sampled) images.
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>

#include <cmath>
#include <optional>

#include "calib/example_rigs.h"
#include "calib/rig.h"

namespace footscan::render_test {

// A small camera with lab-like mild distortion.
inline RigCamera SmallCamera(camera_id_t id, CameraRole role, const Rigid3d& cam_from_world,
                             int width = 160, int height = 128, double focal_px = 300.0) {
  RigCamera camera;
  camera.id = id;
  camera.name = "test-" + std::to_string(id);
  camera.role = role;
  camera.width = width;
  camera.height = height;
  camera.intrinsics.fx = focal_px;
  camera.intrinsics.fy = focal_px * 1.0004;
  camera.intrinsics.cx = 0.5 * (width - 1) + 1.3;
  camera.intrinsics.cy = 0.5 * (height - 1) - 0.8;
  camera.intrinsics.k1 = -0.06;
  camera.intrinsics.k2 = 0.03;
  camera.intrinsics.p1 = 0.0004;
  camera.intrinsics.p2 = -0.0003;
  camera.cam_from_world = cam_from_world;
  return camera;
}

inline Rig OneCameraRig(const RigCamera& camera, bool with_plate) {
  Rig rig;
  rig.name = "test";
  rig.cameras = {camera};
  if (with_plate) rig.plate = GlassPlate{};
  rig.Check();
  return rig;
}

// The position of a step edge in an area-sampled row or column: between samples `first` and
// `last` (inclusive) the signal goes from the plateau at `first` to the plateau at `last`;
// pixel i covers [i - 0.5, i + 0.5], so edge = first - 0.5 + sum_i (s_i - s_last) / (s_first -
// s_last), exact for a straight edge under a box filter.
template <typename Sample>
double StepEdge(int first, int last, const Sample& sample) {
  const double a = sample(first), b = sample(last);
  double sum = 0.0;
  for (int i = first; i <= last; ++i) sum += (sample(i) - b) / (a - b);
  return first - 0.5 + sum;
}

inline double RowEdge(const cv::Mat1f& image, int row, int first, int last) {
  return StepEdge(first, last, [&](int x) { return static_cast<double>(image(row, x)); });
}
inline double ColumnEdge(const cv::Mat1f& image, int column, int first, int last) {
  return StepEdge(first, last, [&](int y) { return static_cast<double>(image(y, column)); });
}

// Solves f(s) = 0 for s in [lo, hi] by bisection, given a sign change.
template <typename Function>
std::optional<double> Bisect(const Function& f, double lo, double hi) {
  double f_lo = f(lo);
  if (f_lo * f(hi) > 0.0) return std::nullopt;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi), f_mid = f(mid);
    if ((f_mid < 0.0) == (f_lo < 0.0)) {
      lo = mid;
      f_lo = f_mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

}  // namespace footscan::render_test
