#include "calib/calib_report_folder.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <system_error>

#include "core/error.h"
#include "core/file_util.h"
#include "core/options.h"

namespace footscan {
namespace {

const cv::Scalar kBackground(255, 255, 255);
const cv::Scalar kFrame(90, 90, 90);
const cv::Scalar kInlier(160, 90, 0);
const cv::Scalar kOutlier(0, 0, 220);
const cv::Scalar kText(20, 20, 20);

double PlotScale(const RigCamera& camera, const CalibrationReportOptions& options) {
  const cv::Size size = ReportPlotSize(camera.width, camera.height, options);
  return static_cast<double>(size.width) / std::max(camera.width, 1);
}

void PutLabel(cv::Mat& image, const std::string& text, cv::Point origin, double scale = 0.5) {
  cv::putText(image, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, kText, 1, cv::LINE_AA);
}

// Residual lengths of the inliers of one camera (or of all, camera_index < 0).
std::vector<double> InlierErrors(const CalibrationResult& result, int camera_index) {
  std::vector<double> errors;
  const auto& observations = result.input.observations;
  for (size_t i = 0; i < observations.size() && i < result.bundle.residuals_px.size(); ++i) {
    if (camera_index >= 0 && observations[i].camera_index != camera_index) continue;
    if (!result.bundle.inlier[i] || !result.bundle.residuals_px[i].allFinite()) continue;
    errors.push_back(result.bundle.residuals_px[i].norm());
  }
  return errors;
}

void CheckCamera(const CalibrationResult& result, int camera_index) {
  if (camera_index < 0 || camera_index >= static_cast<int>(result.rig.cameras.size())) {
    throw InvalidArgument(fmt::format("calibration report: camera index {} not in [0, {})",
                                      camera_index, result.rig.cameras.size()));
  }
}

void WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", image, bytes)) {
    throw IoError(fmt::format("{}: PNG encoding failed", path.string()));
  }
  WriteFileAtomic(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace

void CalibrationReportOptions::Check() const {
  OptionChecker check("CalibrationReportOptions");
  check.GreaterEqual("max_plot_width_px", max_plot_width_px, 64);
  check.GreaterEqual("coverage_cell_px", coverage_cell_px, 1);
  check.GreaterEqual("residual_gain", residual_gain, 0.0);
  check.GreaterEqual("histogram_bins", histogram_bins, 2);
  check.GreaterEqual("histogram_width_px", histogram_width_px, 200);
  check.GreaterEqual("histogram_height_px", histogram_height_px, 150);
}

cv::Size ReportPlotSize(int width, int height, const CalibrationReportOptions& options) {
  if (width <= 0 || height <= 0) return {options.max_plot_width_px, options.max_plot_width_px * 3 / 4};
  if (width <= options.max_plot_width_px) return {width, height};
  const double scale = static_cast<double>(options.max_plot_width_px) / width;
  return {options.max_plot_width_px, std::max(1, static_cast<int>(std::lround(height * scale)))};
}

cv::Mat DrawResidualPlot(const CalibrationResult& result, int camera_index,
                         const CalibrationReportOptions& options) {
  CheckCamera(result, camera_index);
  const RigCamera& camera = result.rig.cameras[camera_index];
  const cv::Size size = ReportPlotSize(camera.width, camera.height, options);
  const double scale = PlotScale(camera, options);
  cv::Mat plot(size, CV_8UC3, kBackground);
  cv::rectangle(plot, {0, 0}, {size.width - 1, size.height - 1}, kFrame);
  // Automatic gain: the camera's RMS residual is drawn 2.5 % of the plot width long.
  const std::vector<double> errors = InlierErrors(result, camera_index);
  double rms = 0.0;
  for (double e : errors) rms += e * e;
  rms = errors.empty() ? 0.0 : std::sqrt(rms / static_cast<double>(errors.size()));
  const double gain = options.residual_gain > 0.0 ? options.residual_gain
                      : rms > 0.0                  ? 0.025 * size.width / (rms * scale)
                                                   : 1.0;
  const auto& observations = result.input.observations;
  for (size_t i = 0; i < observations.size() && i < result.bundle.residuals_px.size(); ++i) {
    if (observations[i].camera_index != camera_index) continue;
    const Eigen::Vector2d& r = result.bundle.residuals_px[i];
    if (!r.allFinite()) continue;
    const Eigen::Vector2d p = observations[i].pixel * scale;
    const Eigen::Vector2d q = p + r * gain * scale;
    const cv::Scalar color = result.bundle.inlier[i] ? kInlier : kOutlier;
    cv::line(plot, cv::Point2d(p.x(), p.y()), cv::Point2d(q.x(), q.y()), color, 1, cv::LINE_AA);
    cv::circle(plot, cv::Point2d(p.x(), p.y()), 1, color, cv::FILLED);
  }
  PutLabel(plot, fmt::format("{}: residuals x{:.0f}, RMS {:.3f} px, {} corners", camera.name,
                             gain, rms, errors.size()),
           {8, 20});
  return plot;
}

cv::Mat DrawCoverageMap(const CalibrationResult& result, int camera_index,
                        const CalibrationReportOptions& options) {
  CheckCamera(result, camera_index);
  const RigCamera& camera = result.rig.cameras[camera_index];
  const int cell = options.coverage_cell_px;
  const int cols = std::max(1, (camera.width + cell - 1) / cell);
  const int rows = std::max(1, (camera.height + cell - 1) / cell);
  cv::Mat counts(rows, cols, CV_32F, cv::Scalar(0));
  int total = 0;
  for (const CornerObservation& observation : result.input.observations) {
    if (observation.camera_index != camera_index) continue;
    const int x = std::clamp(static_cast<int>(std::floor(observation.pixel.x() / cell)), 0, cols - 1);
    const int y = std::clamp(static_cast<int>(std::floor(observation.pixel.y() / cell)), 0, rows - 1);
    counts.at<float>(y, x) += 1.0f;
    ++total;
  }
  double max_count = 0.0;
  cv::minMaxLoc(counts, nullptr, &max_count);
  cv::Mat normalized;
  counts.convertTo(normalized, CV_8U, max_count > 0.0 ? 255.0 / max_count : 0.0);
  cv::Mat colored;
  cv::applyColorMap(normalized, colored, cv::COLORMAP_JET);
  colored.setTo(cv::Scalar(200, 200, 200), counts == 0);
  const cv::Size size = ReportPlotSize(camera.width, camera.height, options);
  cv::Mat map;
  cv::resize(colored, map, size, 0, 0, cv::INTER_NEAREST);
  const int covered = cv::countNonZero(counts);
  PutLabel(map, fmt::format("{}: {} corners, {:.0f} % of {} px cells seen, max {:.0f}", camera.name,
                            total, 100.0 * covered / (rows * cols), cell, max_count),
           {8, 20});
  return map;
}

cv::Mat DrawResidualHistogram(const CalibrationResult& result,
                              const CalibrationReportOptions& options) {
  const std::vector<double> errors = InlierErrors(result, -1);
  const int bins = options.histogram_bins;
  double max_error = 0.0;
  for (double e : errors) max_error = std::max(max_error, e);
  const double bin_width = max_error > 0.0 ? max_error / bins * (1.0 + 1e-9) : 1.0 / bins;
  std::vector<int> counts(bins, 0);
  for (double e : errors) ++counts[std::min(bins - 1, static_cast<int>(e / bin_width))];
  const int peak = std::max(1, *std::max_element(counts.begin(), counts.end()));
  cv::Mat plot(options.histogram_height_px, options.histogram_width_px, CV_8UC3, kBackground);
  const int left = 60, right = options.histogram_width_px - 20;
  const int top = 40, bottom = options.histogram_height_px - 50;
  const double bar = static_cast<double>(right - left) / bins;
  for (int b = 0; b < bins; ++b) {
    const int height = static_cast<int>(std::lround(static_cast<double>(counts[b]) / peak * (bottom - top)));
    cv::rectangle(plot, cv::Point(left + static_cast<int>(b * bar), bottom - height),
                  cv::Point(left + static_cast<int>((b + 1) * bar) - 1, bottom), kInlier, cv::FILLED);
  }
  cv::line(plot, {left, bottom}, {right, bottom}, kFrame);
  cv::line(plot, {left, bottom}, {left, top}, kFrame);
  for (int tick = 0; tick <= 4; ++tick) {
    const int x = left + (right - left) * tick / 4;
    cv::line(plot, {x, bottom}, {x, bottom + 5}, kFrame);
    PutLabel(plot, fmt::format("{:.2f}", bin_width * bins * tick / 4), {x - 15, bottom + 22}, 0.45);
  }
  PutLabel(plot, fmt::format("{}", peak), {8, top + 5}, 0.45);
  PutLabel(plot, "residual length, px", {(left + right) / 2 - 80, bottom + 44}, 0.5);
  PutLabel(plot, fmt::format("residuals of {} inlier corners, all cameras (RMS {:.3f} px)",
                             errors.size(), result.bundle.summary.final_rms_px),
           {left, 24});
  return plot;
}

std::string CalibrationReportMarkdown(const CalibrationResult& result,
                                      const std::vector<std::string>& images,
                                      const CalibrationReportOptions& options) {
  const BundleSummary& summary = result.bundle.summary;
  std::string md = fmt::format("# {}\n\n", options.title);
  md += fmt::format("- Reprojection RMS: {:.4f} px (initial {:.4f} px)\n", summary.final_rms_px,
                    summary.initial_rms_px);
  md += fmt::format("- Corners: {} used, {} dropped as outliers\n", summary.num_observations,
                    summary.num_outliers);
  md += fmt::format("- Solver: {} iterations, {:.2f} s; covariance {}\n\n", summary.num_iterations,
                    summary.solve_time_s, summary.covariance_ok ? "ok" : summary.covariance_message);
  md += "## Cameras\n\n";
  md += "| camera | id | role | size | corners | outliers | RMS px | fx | fy | cx | cy | k1 | k2 |\n";
  md += "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (size_t c = 0; c < result.rig.cameras.size(); ++c) {
    const RigCamera& camera = result.rig.cameras[c];
    const BundleCameraSummary& s = summary.cameras.at(c);
    const BrownConradyIntrinsics& k = camera.intrinsics;
    const auto& sd = s.intrinsics_stddev;
    md += fmt::format(
        "| {} | {} | {} | {}x{} | {} | {} | {:.3f} | {:.2f} ± {:.2f} | {:.2f} ± {:.2f} | "
        "{:.2f} ± {:.2f} | {:.2f} ± {:.2f} | {:.4f} | {:.4f} |\n",
        camera.name, camera.id, CameraRoleName(camera.role), camera.width, camera.height,
        s.num_observations, s.num_outliers, s.rms_px, k.fx, sd[0], k.fy, sd[1], k.cx, sd[2],
        k.cy, sd[3], k.k1, k.k2);
  }
  md += "\n## Glass plate\n\n";
  if (result.rig.plate) {
    const GlassPlate& plate = *result.rig.plate;
    md += fmt::format("- Normal: ({:.5f}, {:.5f}, {:.5f}) ± {:.4f}°\n", plate.normal.x(),
                      plate.normal.y(), plate.normal.z(),
                      summary.plate_normal_stddev_rad * 180.0 / M_PI);
    md += fmt::format("- Thickness: {:.3f} ± {:.3f} mm; offset {:.4f} m (held); index {} (fixed)\n",
                      plate.thickness_m * 1e3, summary.plate_thickness_stddev_m * 1e3,
                      plate.offset_m, plate.refractive_index);
  } else {
    md += "No plate (plain image set).\n";
  }
  md += "\n## Pictures\n\n";
  for (const std::string& image : images) md += fmt::format("![{}]({})\n\n", image, image);
  return md;
}

namespace {

// Escapes the HTML special characters of a text.
std::string HtmlEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace

std::string CalibrationReportHtml(const CalibrationResult& result,
                                  const std::vector<std::string>& images,
                                  const CalibrationReportOptions& options) {
  const BundleSummary& summary = result.bundle.summary;
  std::string html = fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{0}</title>\n"
      "<style>body{{font-family:sans-serif;margin:2em}}table{{border-collapse:collapse}}"
      "td,th{{border:1px solid #999;padding:2px 6px;text-align:right}}"
      "td:first-child{{text-align:left}}img{{max-width:100%;border:1px solid #ccc}}</style>\n"
      "</head>\n<body>\n<h1>{0}</h1>\n<ul>\n",
      HtmlEscape(options.title));
  html += fmt::format("<li>Reprojection RMS: {:.4f} px (initial {:.4f} px)</li>\n",
                      summary.final_rms_px, summary.initial_rms_px);
  html += fmt::format("<li>Corners: {} used, {} dropped as outliers</li>\n",
                      summary.num_observations, summary.num_outliers);
  html += fmt::format("<li>Solver: {} iterations, {:.2f} s; covariance {}</li>\n</ul>\n",
                      summary.num_iterations, summary.solve_time_s,
                      HtmlEscape(summary.covariance_ok ? "ok" : summary.covariance_message));
  html += "<h2>Cameras</h2>\n<table>\n<tr><th>camera</th><th>id</th><th>role</th><th>size</th>"
          "<th>corners</th><th>outliers</th><th>RMS px</th><th>fx</th><th>fy</th><th>cx</th>"
          "<th>cy</th><th>k1</th><th>k2</th></tr>\n";
  for (size_t c = 0; c < result.rig.cameras.size(); ++c) {
    const RigCamera& camera = result.rig.cameras[c];
    const BundleCameraSummary& s = summary.cameras.at(c);
    const BrownConradyIntrinsics& k = camera.intrinsics;
    const auto& sd = s.intrinsics_stddev;
    html += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}x{}</td><td>{}</td><td>{}</td><td>{:.3f}</td>"
        "<td>{:.2f} &plusmn; {:.2f}</td><td>{:.2f} &plusmn; {:.2f}</td><td>{:.2f} &plusmn; {:.2f}</td>"
        "<td>{:.2f} &plusmn; {:.2f}</td><td>{:.4f}</td><td>{:.4f}</td></tr>\n",
        HtmlEscape(camera.name), camera.id, CameraRoleName(camera.role), camera.width,
        camera.height, s.num_observations, s.num_outliers, s.rms_px, k.fx, sd[0], k.fy, sd[1],
        k.cx, sd[2], k.cy, sd[3], k.k1, k.k2);
  }
  html += "</table>\n<h2>Glass plate</h2>\n";
  if (result.rig.plate) {
    const GlassPlate& plate = *result.rig.plate;
    html += fmt::format("<ul>\n<li>Normal: ({:.5f}, {:.5f}, {:.5f}) &plusmn; {:.4f}&deg;</li>\n",
                        plate.normal.x(), plate.normal.y(), plate.normal.z(),
                        summary.plate_normal_stddev_rad * 180.0 / M_PI);
    html += fmt::format("<li>Thickness: {:.3f} &plusmn; {:.3f} mm; offset {:.4f} m (held); index {} "
                        "(fixed)</li>\n</ul>\n",
                        plate.thickness_m * 1e3, summary.plate_thickness_stddev_m * 1e3,
                        plate.offset_m, plate.refractive_index);
  } else {
    html += "<p>No plate (plain image set).</p>\n";
  }
  html += "<h2>Pictures</h2>\n";
  for (const std::string& image : images) {
    html += fmt::format("<figure><img src=\"{0}\" alt=\"{0}\"><figcaption>{0}</figcaption></figure>\n",
                        HtmlEscape(image));
  }
  html += "</body>\n</html>\n";
  return html;
}

std::vector<std::filesystem::path> WriteCalibrationReport(const CalibrationResult& result,
                                                          const std::filesystem::path& folder,
                                                          const CalibrationReportOptions& options) {
  options.Check();
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) throw IoError(fmt::format("{}: cannot create folder: {}", folder.string(), error.message()));
  std::vector<std::filesystem::path> written;
  std::vector<std::string> images;
  auto write = [&](const std::string& name, const cv::Mat& image) {
    WritePng(folder / name, image);
    written.push_back(folder / name);
    images.push_back(name);
  };
  for (size_t c = 0; c < result.rig.cameras.size(); ++c) {
    const std::string& name = result.rig.cameras[c].name;
    write(name + "_residuals.png", DrawResidualPlot(result, static_cast<int>(c), options));
    write(name + "_coverage.png", DrawCoverageMap(result, static_cast<int>(c), options));
  }
  write("residual_histogram.png", DrawResidualHistogram(result, options));
  WriteFileAtomic(folder / "report.md", CalibrationReportMarkdown(result, images, options));
  written.push_back(folder / "report.md");
  WriteFileAtomic(folder / "report.html", CalibrationReportHtml(result, images, options));
  written.push_back(folder / "report.html");
  return written;
}

}  // namespace footscan
