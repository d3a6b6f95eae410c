#include "sim/deformation_heatmap.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/options.h"

namespace footscan {

void DeformationHeatmapOptions::Check() const {
  OptionChecker check("DeformationHeatmapOptions");
  check.InRange("pixels_per_mm", pixels_per_mm, 1e-3, 20.0);
  check.GreaterEqual("max_mm", max_mm, 0.0);
  check.GreaterEqual("margin_px", margin_px, 0);
}

namespace {

constexpr int kBarWidthPx = 18;
constexpr int kLabelWidthPx = 90;

// The displacement and contact fields rasterised over the triangles facing down, nearest to
// the glass first (z-buffer on the deformed z).
struct SoleRaster {
  cv::Mat1f displacement_mm;  // NaN outside the sole
  cv::Mat1b contact;          // 255 where the interpolated label >= 0.5
};

SoleRaster Rasterise(const VertexMatrix& deformed, const FaceMatrix& faces,
                     const Eigen::VectorXd& value_mm, const std::vector<uint8_t>& contact,
                     const Eigen::Vector2d& origin, double scale, cv::Size size) {
  SoleRaster raster{cv::Mat1f(size, std::numeric_limits<float>::quiet_NaN()),
                    cv::Mat1b(size, uint8_t{0})};
  cv::Mat1f depth(size, std::numeric_limits<float>::infinity());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = deformed.row(faces(f, 0)), b = deformed.row(faces(f, 1)),
                          c = deformed.row(faces(f, 2));
    if ((b - a).cross(c - a).z() >= 0.0) continue;  // faces up or sideways: not the sole
    Eigen::Vector2d p[3];
    const Eigen::Vector3d* v[3] = {&a, &b, &c};
    for (int k = 0; k < 3; ++k) p[k] = (v[k]->head<2>() - origin) * scale;
    const double area = (p[1] - p[0]).x() * (p[2] - p[0]).y() - (p[1] - p[0]).y() * (p[2] - p[0]).x();
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({p[0].x(), p[1].x(), p[2].x()}))));
    const int x1 = std::min(size.width - 1, static_cast<int>(std::ceil(std::max({p[0].x(), p[1].x(), p[2].x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({p[0].y(), p[1].y(), p[2].y()}))));
    const int y1 = std::min(size.height - 1, static_cast<int>(std::ceil(std::max({p[0].y(), p[1].y(), p[2].y()}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        // Barycentric weights of the pixel centre (edge functions over the signed area).
        const Eigen::Vector2d q(x, y);
        double w[3];
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector2d& e0 = p[(k + 1) % 3];
          const Eigen::Vector2d& e1 = p[(k + 2) % 3];
          w[k] = ((e1 - e0).x() * (q - e0).y() - (e1 - e0).y() * (q - e0).x()) / area;
        }
        if (w[0] < 0 || w[1] < 0 || w[2] < 0) continue;
        const double z = w[0] * a.z() + w[1] * b.z() + w[2] * c.z();
        if (z >= depth(y, x)) continue;
        depth(y, x) = static_cast<float>(z);
        double value = 0.0, label = 0.0;
        for (int k = 0; k < 3; ++k) {
          value += w[k] * value_mm(faces(f, k));
          label += w[k] * contact[static_cast<size_t>(faces(f, k))];
        }
        raster.displacement_mm(y, x) = static_cast<float>(value);
        raster.contact(y, x) = label >= 0.5 ? 255 : 0;
      }
    }
  }
  return raster;
}

void DrawColourBar(cv::Mat3b& canvas, int margin, double scale_max_mm) {
  const int x = canvas.cols - kLabelWidthPx - kBarWidthPx;
  const int top = margin, bottom = canvas.rows - margin - 1;
  cv::Mat1b ramp(bottom - top + 1, kBarWidthPx);
  for (int y = 0; y < ramp.rows; ++y) {
    ramp.row(y).setTo(static_cast<uint8_t>(255.0 * (ramp.rows - 1 - y) / std::max(1, ramp.rows - 1)));
  }
  cv::Mat3b colours;
  cv::applyColorMap(ramp, colours, cv::COLORMAP_TURBO);
  colours.copyTo(canvas(cv::Rect(x, top, kBarWidthPx, ramp.rows)));
  const cv::Scalar white(255, 255, 255);
  for (int i = 0; i <= 4; ++i) {
    const double mm = scale_max_mm * (4 - i) / 4.0;
    const int y = top + (bottom - top) * i / 4;
    cv::line(canvas, {x + kBarWidthPx, y}, {x + kBarWidthPx + 4, y}, white, 1);
    cv::putText(canvas, fmt::format("{:.1f} mm", mm), {x + kBarWidthPx + 7, y + 5},
                cv::FONT_HERSHEY_SIMPLEX, 0.42, white, 1, cv::LINE_AA);
  }
}

}  // namespace

DeformationHeatmap MakeDeformationHeatmap(const VertexMatrix& rigid, const VertexMatrix& deformed,
                                          const FaceMatrix& faces,
                                          const std::vector<uint8_t>& contact,
                                          const DeformationHeatmapOptions& options) {
  options.Check();
  if (rigid.rows() == 0 || faces.rows() == 0 || rigid.rows() != deformed.rows() ||
      contact.size() != static_cast<size_t>(rigid.rows())) {
    throw InvalidArgument(fmt::format(
        "MakeDeformationHeatmap: {} rigid and {} deformed vertices, {} contact labels, {} faces: "
        "expected equal non-zero vertex counts and faces", rigid.rows(), deformed.rows(),
        contact.size(), faces.rows()));
  }
  const Eigen::VectorXd value_mm = 1e3 * (deformed - rigid).rowwise().norm();
  // Picture frame: world x to the right, world y downwards (the view from below the glass).
  const double scale = options.pixels_per_mm * 1e3;  // px per metre
  const Eigen::Vector2d lo = deformed.leftCols<2>().colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = deformed.leftCols<2>().colwise().maxCoeff().transpose();
  const int m = options.margin_px;
  const cv::Size sole_size(static_cast<int>(std::ceil((hi - lo).x() * scale)) + 1,
                           static_cast<int>(std::ceil((hi - lo).y() * scale)) + 1);
  const SoleRaster raster = Rasterise(deformed, faces, value_mm, contact, lo, scale, sole_size);

  DeformationHeatmap heatmap;
  double max_drawn = 0.0;
  for (int y = 0; y < raster.displacement_mm.rows; ++y) {
    for (int x = 0; x < raster.displacement_mm.cols; ++x) {
      if (!std::isnan(raster.displacement_mm(y, x))) {
        max_drawn = std::max(max_drawn, static_cast<double>(raster.displacement_mm(y, x)));
      }
    }
  }
  heatmap.max_displacement_mm = max_drawn;
  heatmap.scale_max_mm = options.max_mm > 0 ? options.max_mm : std::max(max_drawn, 1e-3);

  cv::Mat1b levels(sole_size, uint8_t{0});
  cv::Mat1b covered(sole_size, uint8_t{0});
  for (int y = 0; y < levels.rows; ++y) {
    for (int x = 0; x < levels.cols; ++x) {
      const float v = raster.displacement_mm(y, x);
      if (std::isnan(v)) continue;
      covered(y, x) = 255;
      levels(y, x) = cv::saturate_cast<uint8_t>(255.0 * std::min(1.0, v / heatmap.scale_max_mm));
    }
  }
  cv::Mat3b sole;
  cv::applyColorMap(levels, sole, cv::COLORMAP_TURBO);
  const int extra = options.colour_bar ? kBarWidthPx + kLabelWidthPx + m : 0;
  cv::Mat3b canvas(sole_size.height + 2 * m, sole_size.width + 2 * m + extra, cv::Vec3b(40, 40, 40));
  sole.copyTo(canvas(cv::Rect(m, m, sole_size.width, sole_size.height)), covered);
  std::vector<std::vector<cv::Point>> outline;
  cv::findContours(raster.contact.clone(), outline, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE,
                   cv::Point(m, m));
  cv::drawContours(canvas, outline, -1, cv::Scalar(255, 255, 255), 1, cv::LINE_8);
  if (options.colour_bar) DrawColourBar(canvas, m, heatmap.scale_max_mm);

  heatmap.image = Image(ImageFormat{canvas.cols, canvas.rows, 3, SampleType::kU8});
  for (int y = 0; y < canvas.rows; ++y) {
    std::copy_n(canvas.ptr<uint8_t>(y), static_cast<size_t>(canvas.cols) * 3, heatmap.image.Row(y));
  }
  return heatmap;
}

Image MakeDeformationHeatmapRow(const std::vector<HeatmapPanel>& panels, const FaceMatrix& faces,
                                const DeformationHeatmapOptions& options, double* scale_max_mm) {
  options.Check();
  if (panels.empty()) throw InvalidArgument("MakeDeformationHeatmapRow: no panels");
  double scale = options.max_mm;
  if (scale <= 0) {
    for (const HeatmapPanel& p : panels) {
      if (p.rigid.rows() != p.deformed.rows() || p.rigid.rows() == 0) continue;
      scale = std::max(scale, 1e3 * (p.deformed - p.rigid).rowwise().norm().maxCoeff());
    }
    scale = std::max(scale, 1e-3);
  }
  DeformationHeatmapOptions one = options;
  one.colour_bar = false;
  one.max_mm = scale;
  std::vector<cv::Mat3b> images;
  int height = 0, width = 0;
  for (const HeatmapPanel& p : panels) {
    const DeformationHeatmap map = MakeDeformationHeatmap(p.rigid, p.deformed, faces, p.contact, one);
    const cv::Mat view = ToCvMat(map.image);
    cv::Mat3b turned;
    cv::rotate(view, turned, cv::ROTATE_90_COUNTERCLOCKWISE);  // world +x (toes) up
    height = std::max(height, turned.rows);
    width += turned.cols;
    images.push_back(turned.clone());
  }
  constexpr int kCaptionPx = 24;
  const int m = options.margin_px;
  const int bar = options.colour_bar ? kBarWidthPx + kLabelWidthPx + m : 0;
  cv::Mat3b canvas(height + kCaptionPx + m, width + bar, cv::Vec3b(40, 40, 40));
  int x = 0;
  for (size_t i = 0; i < images.size(); ++i) {
    images[i].copyTo(canvas(cv::Rect(x, kCaptionPx + (height - images[i].rows), images[i].cols,
                                     images[i].rows)));
    cv::putText(canvas, panels[i].caption, {x + 6, kCaptionPx - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    x += images[i].cols;
  }
  if (options.colour_bar) DrawColourBar(canvas, m + kCaptionPx / 2, scale);
  if (scale_max_mm != nullptr) *scale_max_mm = scale;
  Image image(ImageFormat{canvas.cols, canvas.rows, 3, SampleType::kU8});
  for (int y = 0; y < canvas.rows; ++y) {
    std::copy_n(canvas.ptr<uint8_t>(y), static_cast<size_t>(canvas.cols) * 3, image.Row(y));
  }
  return image;
}

}  // namespace footscan
