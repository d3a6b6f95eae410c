// Internal to the session report (report/session_report.cc): the state the sections share
// and one function per section. Each section returns its HTML fragment; pictures are written
// into the report folder through the context, which records every file the page references.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report/session_data.h"
#include "report/session_report.h"
#include "sim/fit_eval.h"
#include "sim/recon_eval.h"

namespace footscan {

struct HtmlSection {
  std::string id;     // anchor
  std::string title;  // heading
  std::string html;   // body
};

struct ReportContext {
  const SessionReportOptions* options = nullptr;
  std::filesystem::path dir;             // the report folder
  std::optional<FitRun> fit;
  std::optional<ReconRun> recon;
  std::optional<FitEvaluation> fit_eval;   // with --truth and a fit
  std::optional<ReconEval> recon_eval;     // with --truth and a recon
  std::vector<double> fit_times;           // one per fit record, seconds
  nlohmann::json data = nlohmann::json::object();  // report.json
  std::vector<std::string> images;         // relative paths, in page order
  std::vector<std::string> notes;
  int num_plots = 0;
  int num_rendered_frames = 0;

  // Writes images/<name> (PNG, atomically) and returns the path relative to the folder.
  std::string WritePng(const std::string& name, const cv::Mat& image);
  // Counts an SVG plot and wraps it in a figure with a caption.
  std::string Figure(const std::string& svg, const std::string& caption);
  // The time of a frameset: from the fit's frames or the recon's records (NaN if unknown).
  double TimeOf(frameset_id_t frameset) const;
};

HtmlSection SessionSection(ReportContext& context);
HtmlSection CalibrationSection(ReportContext& context);
HtmlSection ReconSection(ReportContext& context);
HtmlSection FitSection(ReportContext& context);
HtmlSection MeasurementSection(ReportContext& context);
HtmlSection RenderSection(ReportContext& context);
HtmlSection TimingSection(ReportContext& context);

// "<table>" of a header row and string cells (escaped).
std::string HtmlTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows);
std::string Mm(double metres, int digits = 2);  // "12.34" (millimetres), "" for NaN

}  // namespace footscan
