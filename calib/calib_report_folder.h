// The calibration report folder (`footscan calibrate --report DIR`): pictures and a readable
// summary for a person checking a calibration, written from the solved problem
// (CalibrationResult::input observations and BundleResult residuals):
//   <camera>_residuals.png  every corner at its detected position with its residual vector
//                           (detected - projected) magnified; outliers in red
//   <camera>_coverage.png   heat map of where board corners were seen (cells of
//                           `coverage_cell_px` image pixels; blue few, red many; grey none)
//   residual_histogram.png  histogram of the residual lengths of the inliers of all cameras
//   report.md               overall figures, one table row per camera, the plate, the images
//   report.html             the same summary as a standalone HTML page, the PNGs embedded by
//                           relative path (<img src="name.png">)
// The per-camera pictures have the camera's image size scaled down to at most
// `max_plot_width_px` wide (ReportPlotSize). Every file is written atomically.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "calib/calibrate.h"

namespace footscan {

struct CalibrationReportOptions {
  int max_plot_width_px = 1024;      // per-camera plots are scaled down to this width, px, >= 64
  int coverage_cell_px = 32;         // coverage heat map cell, image px, >= 1
  double residual_gain = 0.0;        // residual vector magnification; 0: automatic, >= 0
  int histogram_bins = 40;           // bins of the residual histogram, >= 2
  int histogram_width_px = 800;      // histogram picture size, px, >= 200
  int histogram_height_px = 480;     // px, >= 150
  std::string title = "Calibration report";  // Markdown title

  void Check() const;
};

// The size of the per-camera plots of a camera of `width` x `height` pixels.
cv::Size ReportPlotSize(int width, int height, const CalibrationReportOptions& options);

// Pictures (BGR 8-bit) of one camera, and the histogram over all cameras.
cv::Mat DrawResidualPlot(const CalibrationResult& result, int camera_index,
                         const CalibrationReportOptions& options);
cv::Mat DrawCoverageMap(const CalibrationResult& result, int camera_index,
                        const CalibrationReportOptions& options);
cv::Mat DrawResidualHistogram(const CalibrationResult& result,
                              const CalibrationReportOptions& options);

// Markdown summary; `images` are file names (relative to the folder) to link.
std::string CalibrationReportMarkdown(const CalibrationResult& result,
                                      const std::vector<std::string>& images,
                                      const CalibrationReportOptions& options);

// The same summary as an HTML page; `images` are embedded by relative path.
std::string CalibrationReportHtml(const CalibrationResult& result,
                                  const std::vector<std::string>& images,
                                  const CalibrationReportOptions& options);

// Writes all pictures, report.md and report.html into `folder` (created). Returns the files written.
// Throws IoError if a file cannot be written.
std::vector<std::filesystem::path> WriteCalibrationReport(
    const CalibrationResult& result, const std::filesystem::path& folder,
    const CalibrationReportOptions& options = {});

}  // namespace footscan
