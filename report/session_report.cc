#include "report/session_report.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/file_util.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "core/options.h"
#include "report/report_sections.h"
#include "report/svg_plot.h"

namespace footscan {

namespace fs = std::filesystem;

void SessionReportOptions::Check() const {
  OptionChecker check("SessionReportOptions");
  check.GreaterEqual("max_render_frames", max_render_frames, 0);
  check.InRange("render_pixels_per_mm", render_pixels_per_mm, 1e-3, 10.0);
  check.GreaterEqual("frame_rate_hz", frame_rate_hz, 0.0);
  if (session.empty() && recon.empty() && fit.empty() && calib_report.empty()) {
    throw InvalidArgument(
        "SessionReportOptions: no input: give at least one of session, recon, fit, calib_report");
  }
  if (!truth.empty() && recon.empty() && fit.empty()) {
    throw InvalidArgument("SessionReportOptions::truth: needs a recon or a fit folder to evaluate");
  }
}

std::string ReportContext::WritePng(const std::string& name, const cv::Mat& image) {
  std::vector<uchar> bytes;
  if (image.empty() || !cv::imencode(".png", image, bytes)) {
    throw IoError(fmt::format("{}: could not encode the picture as PNG", (dir / "images" / name).string()));
  }
  const std::string relative = "images/" + name;
  WriteFileAtomic(dir / relative, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  images.push_back(relative);
  return relative;
}

std::string ReportContext::Figure(const std::string& svg, const std::string& caption) {
  ++num_plots;
  return fmt::format("<figure class=\"plot\">{}<figcaption>{}</figcaption></figure>\n", svg,
                     EscapeXml(caption));
}

double ReportContext::TimeOf(frameset_id_t frameset) const {
  if (fit) {
    for (size_t i = 0; i < fit->records.size(); ++i) {
      if (fit->records[i].frameset == frameset) return fit_times.at(i);
    }
  }
  if (recon) {
    if (const ReconFrameRecord* record = recon->Find(frameset)) return record->time_s;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

std::string HtmlTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows) {
  std::string html = "<table>\n<tr>";
  for (const std::string& cell : header) html += "<th>" + EscapeXml(cell) + "</th>";
  html += "</tr>\n";
  for (const auto& row : rows) {
    html += "<tr>";
    for (const std::string& cell : row) html += "<td>" + EscapeXml(cell) + "</td>";
    html += "</tr>\n";
  }
  return html + "</table>\n";
}

std::string Mm(double metres, int digits) {
  if (!std::isfinite(metres)) return "";
  return fmt::format("{:.{}f}", metres * 1e3, digits);
}

namespace {

constexpr const char* kStyle =
    "body{font-family:sans-serif;margin:0 auto;max-width:1400px;padding:1em 2em;color:#222}"
    "nav a{margin-right:1em}table{border-collapse:collapse;margin:0.5em 0}"
    "td,th{border:1px solid #bbb;padding:2px 6px;text-align:right;font-size:13px}"
    "th{background:#f0f0f0}td:first-child{text-align:left}"
    "figure{display:inline-block;margin:0.5em;vertical-align:top}"
    "figcaption{font-size:12px;color:#555;max-width:640px}"
    "img{max-width:100%;border:1px solid #ccc}.note{color:#a60}"
    "section{border-top:1px solid #ddd;margin-top:1.5em}";

void LoadInputs(const SessionReportOptions& options, ReportContext& context) {
  if (!options.fit.empty()) context.fit = ReadFitRun(options.fit);
  if (!options.recon.empty()) context.recon = ReadReconRun(options.recon);
  double rate = options.frame_rate_hz;
  if (rate <= 0.0 && !options.session.empty()) rate = FrameRateOfSession(options.session).value_or(0.0);
  if (rate <= 0.0) rate = 60.0;
  if (context.fit) {
    context.fit_times = FitFrameTimes(*context.fit, context.recon ? &*context.recon : nullptr, rate);
  }
  if (!options.truth.empty()) {
    if (context.fit) context.fit_eval = EvaluateFit(options.fit, options.truth);
    if (context.recon) context.recon_eval = EvaluateReconOutput(options.recon, options.truth);
  }
}

std::string PageHtml(const SessionReportOptions& options, const std::vector<HtmlSection>& sections,
                     const ReportContext& context) {
  std::string html = fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta name=\"generator\" content=\"footscan report\">\n<title>{0}</title>\n<style>{1}</style>\n"
      "</head>\n<body>\n<h1>{0}</h1>\n",
      EscapeXml(options.title), kStyle);
  std::vector<std::vector<std::string>> inputs;
  const auto input = [&](const char* name, const fs::path& path) {
    inputs.push_back({name, path.empty() ? "(none)" : path.string()});
  };
  input("session", options.session);
  input("reconstruction", options.recon);
  input("fit", options.fit);
  input("calibration report", options.calib_report);
  input("truth", options.truth);
  html += HtmlTable({"input", "folder"}, inputs);
  html += "<nav>";
  for (const HtmlSection& section : sections) {
    html += fmt::format("<a href=\"#{}\">{}</a>", section.id, EscapeXml(section.title));
  }
  html += "</nav>\n";
  for (const std::string& note : context.notes) {
    html += "<p class=\"note\">" + EscapeXml(note) + "</p>\n";
  }
  for (const HtmlSection& section : sections) {
    html += fmt::format("<section id=\"{}\">\n<h2>{}</h2>\n{}</section>\n", section.id,
                        EscapeXml(section.title), section.html);
  }
  return html + "</body>\n</html>\n";
}

}  // namespace

SessionReportSummary WriteSessionReport(const SessionReportOptions& options,
                                        const fs::path& report_dir) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  ReportContext context;
  context.options = &options;
  context.dir = report_dir;
  LoadInputs(options, context);
  fs::create_directories(report_dir / "images");

  std::vector<HtmlSection> sections;
  const auto add = [&](HtmlSection section) {
    if (!section.html.empty()) sections.push_back(std::move(section));
  };
  if (!options.session.empty()) add(SessionSection(context));
  if (!options.calib_report.empty()) add(CalibrationSection(context));
  if (context.recon) add(ReconSection(context));
  if (context.fit) {
    add(FitSection(context));
    add(MeasurementSection(context));
    add(RenderSection(context));
  }
  add(TimingSection(context));

  SessionReportSummary summary;
  summary.folder = report_dir;
  summary.index_html = report_dir / "index.html";
  for (const HtmlSection& section : sections) summary.sections.push_back(section.title);
  summary.images = context.images;
  summary.num_plots = context.num_plots;
  summary.num_recon_frames = context.recon ? static_cast<int>(context.recon->records.size()) : 0;
  summary.num_fit_frames = context.fit ? static_cast<int>(context.fit->records.size()) : 0;
  summary.num_rendered_frames = context.num_rendered_frames;
  summary.evaluated_against_truth = context.fit_eval.has_value() || context.recon_eval.has_value();
  summary.notes = context.notes;

  WriteFileAtomic(summary.index_html, PageHtml(options, sections, context));
  context.data["format"] = "footscan-report";
  context.data["version"] = 1;
  context.data["title"] = options.title;
  context.data["images"] = context.images;
  context.data["notes"] = context.notes;
  WriteJsonFileAtomic(report_dir / "report.json", context.data);
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  FOOTSCAN_LOG_INFO("report", "wrote {} ({} sections, {} pictures, {} plots) in {:.2f} s",
                    summary.index_html.string(), summary.sections.size(), summary.images.size(),
                    summary.num_plots, summary.seconds);
  return summary;
}

std::string SessionReportSummary::BriefReport() const {
  std::string text = fmt::format("report {}: {} sections ({}), {} pictures, {} plots\n",
                                 index_html.string(), sections.size(), fmt::join(sections, ", "),
                                 images.size(), num_plots);
  text += fmt::format("frames: {} reconstructed, {} fitted, {} rendered{}; {:.2f} s\n", num_recon_frames,
                      num_fit_frames, num_rendered_frames,
                      evaluated_against_truth ? "; errors against the truth" : "", seconds);
  for (const std::string& note : notes) text += "note: " + note + "\n";
  return text;
}

nlohmann::json SessionReportSummary::ToJson() const {
  return {{"folder", folder.string()}, {"index_html", index_html.string()}, {"sections", sections},
          {"images", images}, {"num_plots", num_plots}, {"num_recon_frames", num_recon_frames},
          {"num_fit_frames", num_fit_frames}, {"num_rendered_frames", num_rendered_frames},
          {"evaluated_against_truth", evaluated_against_truth}, {"notes", notes},
          {"seconds", seconds}};
}

}  // namespace footscan
