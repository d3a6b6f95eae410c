#include "report/mesh_render.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/options.h"

namespace footscan {

void MeshRenderOptions::Check() const {
  OptionChecker check("MeshRenderOptions");
  check.InRange("pixels_per_mm", pixels_per_mm, 1e-3, 20.0);
  check.GreaterEqual("margin_px", margin_px, 0);
  check.InRange("ambient", ambient, 0.0, 1.0);
}

namespace {

// Picture coordinates (u right, v down, depth towards the viewer smaller) of a world point.
struct ViewAxes {
  int u_axis, v_axis, depth_axis;
  double v_sign, depth_sign;
};

ViewAxes AxesOf(MeshView view) {
  // Sole: v = +y (down in the picture), nearest to the glass = smallest z.
  if (view == MeshView::kSole) return {0, 1, 2, 1.0, 1.0};
  // Side from -y: v = -z (z up), nearest = smallest y.
  return {0, 2, 1, -1.0, 1.0};
}

struct Projected {
  double u, v, depth;
};

}  // namespace

cv::Vec3b ColourMapValue(double value) {
  static const cv::Mat lut = [] {
    cv::Mat ramp(1, 256, CV_8UC1);
    for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(0, i) = static_cast<uint8_t>(i);
    cv::Mat coloured;
    cv::applyColorMap(ramp, coloured, cv::COLORMAP_VIRIDIS);
    return coloured;
  }();
  const double clamped = std::isfinite(value) ? std::clamp(value, 0.0, 1.0) : 0.0;
  return lut.at<cv::Vec3b>(0, static_cast<int>(std::lround(clamped * 255.0)));
}

cv::Mat ColourBar(int height_px, double max_value, const char* unit) {
  constexpr int kBarWidth = 16, kLabelWidth = 70, kPad = 8;
  cv::Mat bar(height_px + 2 * kPad, kBarWidth + kLabelWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int y = 0; y < height_px; ++y) {
    const cv::Vec3b colour = ColourMapValue(1.0 - static_cast<double>(y) / std::max(1, height_px - 1));
    cv::line(bar, {0, y + kPad}, {kBarWidth - 1, y + kPad}, cv::Scalar(colour[0], colour[1], colour[2]));
  }
  for (int k = 0; k <= 4; ++k) {
    const int y = kPad + (height_px - 1) * (4 - k) / 4;
    cv::line(bar, {kBarWidth, y}, {kBarWidth + 4, y}, cv::Scalar(0, 0, 0));
    cv::putText(bar, fmt::format("{:.2g} {}", max_value * k / 4.0, unit), {kBarWidth + 6, y + 4},
                cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  return bar;
}

cv::Mat RenderMesh(const VertexMatrix& vertices, const FaceMatrix& faces,
                   const std::vector<cv::Vec3b>& colours, MeshView view,
                   const MeshRenderOptions& options) {
  options.Check();
  if (vertices.rows() == 0 || faces.rows() == 0) {
    throw InvalidArgument("RenderMesh: the mesh is empty (no vertices or no faces)");
  }
  if (colours.size() != static_cast<size_t>(vertices.rows())) {
    throw InvalidArgument(fmt::format("RenderMesh: {} colours for {} vertices", colours.size(),
                                      vertices.rows()));
  }
  Eigen::AlignedBox3d box = options.bounds;
  if (box.isEmpty()) {
    for (Eigen::Index i = 0; i < vertices.rows(); ++i) box.extend(Eigen::Vector3d(vertices.row(i)));
  }
  const ViewAxes axes = AxesOf(view);
  const double scale = options.pixels_per_mm * 1000.0;  // px per metre
  const double u0 = box.min()(axes.u_axis);
  const double v0 = axes.v_sign > 0 ? box.min()(axes.v_axis) : -box.max()(axes.v_axis);
  const int width = static_cast<int>(std::ceil(box.sizes()(axes.u_axis) * scale - 1e-6)) + 2 * options.margin_px;
  const int height = static_cast<int>(std::ceil(box.sizes()(axes.v_axis) * scale - 1e-6)) + 2 * options.margin_px;
  if (width > 8000 || height > 8000) {
    throw InvalidArgument(fmt::format("RenderMesh: picture of {} x {} px is too large (mesh of {:.3f} m "
                                      "at {} px/mm)", width, height, box.sizes().maxCoeff(),
                                      options.pixels_per_mm));
  }
  std::vector<Projected> points(static_cast<size_t>(vertices.rows()));
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    points[static_cast<size_t>(i)] = {
        (vertices(i, axes.u_axis) - u0) * scale + options.margin_px,
        (axes.v_sign * vertices(i, axes.v_axis) - v0) * scale + options.margin_px,
        axes.depth_sign * vertices(i, axes.depth_axis)};
  }
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat1f depth(height, width, std::numeric_limits<float>::infinity());
  Eigen::Vector3d view_direction = Eigen::Vector3d::Zero();
  view_direction(axes.depth_axis) = 1.0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int ids[3] = {faces(f, 0), faces(f, 1), faces(f, 2)};
    const Eigen::Vector3d a = vertices.row(ids[0]), b = vertices.row(ids[1]), c = vertices.row(ids[2]);
    const Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
    // Two-sided Lambert shading against the viewing direction.
    const double shade = options.ambient + (1.0 - options.ambient) *
                         (normal.allFinite() ? std::abs(normal.dot(view_direction)) : 0.0);
    const Projected& p0 = points[static_cast<size_t>(ids[0])];
    const Projected& p1 = points[static_cast<size_t>(ids[1])];
    const Projected& p2 = points[static_cast<size_t>(ids[2])];
    const double area = (p1.u - p0.u) * (p2.v - p0.v) - (p1.v - p0.v) * (p2.u - p0.u);
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({p0.u, p1.u, p2.u}))));
    const int x1 = std::min(width - 1, static_cast<int>(std::ceil(std::max({p0.u, p1.u, p2.u}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({p0.v, p1.v, p2.v}))));
    const int y1 = std::min(height - 1, static_cast<int>(std::ceil(std::max({p0.v, p1.v, p2.v}))));
    const Projected* p[3] = {&p0, &p1, &p2};
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        // Barycentric weights of the pixel centre: edge functions over the signed area.
        double w[3];
        for (int k = 0; k < 3; ++k) {
          const Projected& e0 = *p[(k + 1) % 3];
          const Projected& e1 = *p[(k + 2) % 3];
          w[k] = ((e1.u - e0.u) * (y - e0.v) - (e1.v - e0.v) * (x - e0.u)) / area;
        }
        if (w[0] < 0 || w[1] < 0 || w[2] < 0) continue;
        const double z = w[0] * p0.depth + w[1] * p1.depth + w[2] * p2.depth;
        if (z >= depth(y, x)) continue;
        depth(y, x) = static_cast<float>(z);
        cv::Vec3b& pixel = image.at<cv::Vec3b>(y, x);
        for (int channel = 0; channel < 3; ++channel) {
          double value = 0.0;
          for (int k = 0; k < 3; ++k) value += w[k] * colours[static_cast<size_t>(ids[k])][channel];
          pixel[channel] = static_cast<uint8_t>(std::clamp(std::lround(value * shade), 0L, 255L));
        }
      }
    }
  }
  return image;
}

}  // namespace footscan
