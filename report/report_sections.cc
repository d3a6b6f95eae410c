// The tabular and plotted sections of the session report: session, calibration,
// reconstruction, fit, measurements, timings (the renders are in report_renders.cc).
#include "report/report_sections.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "capture/session_reader.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/json_io.h"
#include "report/svg_plot.h"

namespace footscan {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Fixed(double value, int digits) {
  return std::isfinite(value) ? fmt::format("{:.{}f}", value, digits) : "";
}

// Thumbnails of the first frameset's images on a grid, each labelled with its camera.
cv::Mat FramesetThumbnails(const SessionReader& reader, const Frameset& frameset) {
  constexpr int kThumbWidth = 256, kColumns = 4;
  std::vector<cv::Mat> tiles;
  for (size_t slot = 0; slot < frameset.frames.size(); ++slot) {
    if (!frameset.frames[slot]) continue;
    cv::Mat image = ToCvMat(frameset.frames[slot]->image), bgr;
    if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 256.0);
    if (image.channels() == 1) cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR); else bgr = image.clone();
    cv::Mat tile;
    cv::resize(bgr, tile, {kThumbWidth, std::max(1, bgr.rows * kThumbWidth / std::max(1, bgr.cols))}, 0, 0,
               cv::INTER_AREA);
    cv::putText(tile, reader.cameras()[slot].name, {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(0, 200, 255), 1, cv::LINE_AA);
    tiles.push_back(tile);
  }
  if (tiles.empty()) return {};
  int tile_height = 0;
  for (const cv::Mat& tile : tiles) tile_height = std::max(tile_height, tile.rows);
  const int columns = std::min<int>(kColumns, static_cast<int>(tiles.size()));
  const int rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
  cv::Mat sheet(rows * tile_height, columns * kThumbWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < tiles.size(); ++i) {
    const int r = static_cast<int>(i) / columns, c = static_cast<int>(i) % columns;
    tiles[i].copyTo(sheet(cv::Rect(c * kThumbWidth, r * tile_height, tiles[i].cols, tiles[i].rows)));
  }
  return sheet;
}

// The per-frame x values (times) of the fit records.
std::vector<double> FitTimes(const ReportContext& context) { return context.fit_times; }

PlotSeries FitSeries(const ReportContext& context, const std::string& name,
                     const std::function<double(const FrameFitRecord&)>& value) {
  PlotSeries series{name, FitTimes(context), {}};
  for (const FrameFitRecord& record : context.fit->records) {
    series.y.push_back(record.ok ? value(record) : kNaN);
  }
  return series;
}

PlotSeries MeasurementSeries(const ReportContext& context, const std::string& name, double scale,
                             double FootMeasurements::*field) {
  return FitSeries(context, name, [&](const FrameFitRecord& record) {
    return record.measurements ? (*record.measurements).*field * scale : kNaN;
  });
}

}  // namespace

HtmlSection SessionSection(ReportContext& context) {
  HtmlSection section{"session", "Session", ""};
  Expected<SessionReader> reader = SessionReader::Open(context.options->session);
  if (!reader) {
    context.notes.push_back("session not readable: " + reader.status().ToString());
    section.html = "<p class=\"note\">" + EscapeXml(reader.status().ToString()) + "</p>\n";
    return section;
  }
  const SessionManifest& manifest = reader->manifest();
  const double duration_s = reader->num_framesets() > 1 ? reader->FramesetTime(reader->num_framesets() - 1) : 0.0;
  section.html += HtmlTable(
      {"framesets", "complete", "missing pulses", "duration s", "state", "stop reason", "grouping"},
      {{fmt::format("{}", manifest.framesets), fmt::format("{}", manifest.complete_framesets),
        fmt::format("{}", manifest.missing_pulses), Fixed(duration_s, 3), manifest.state,
        manifest.stop_reason, manifest.grouping_used}});
  std::vector<std::vector<std::string>> rows;
  nlohmann::json cameras = nlohmann::json::array();
  for (const SessionCamera& camera : reader->cameras()) {
    std::vector<std::string> row = {camera.name, fmt::format("{}", camera.id), camera.role, camera.uri};
    for (const ManifestCamera& m : manifest.cameras) {
      if (m.id != camera.id) continue;
      row.insert(row.end(), {fmt::format("{}", m.frames), fmt::format("{}", m.sequence_gaps),
                             fmt::format("{}", m.queue_drops), m.error});
    }
    row.resize(8);
    rows.push_back(row);
    cameras.push_back({{"id", camera.id}, {"name", camera.name}, {"role", camera.role}});
  }
  section.html += HtmlTable({"camera", "id", "role", "uri", "frames", "sequence gaps", "queue drops", "error"}, rows);
  context.data["session"] = {{"framesets", manifest.framesets}, {"complete_framesets", manifest.complete_framesets},
                             {"duration_s", duration_s}, {"cameras", cameras}};
  if (context.options->session_contact_sheet && reader->num_framesets() > 0) {
    Expected<Frameset> frameset = reader->ReadFrameset(0);
    const cv::Mat sheet = frameset ? FramesetThumbnails(*reader, *frameset) : cv::Mat();
    if (sheet.empty()) {
      context.notes.push_back("no image of frameset 0 could be read: " + frameset.status().ToString());
    } else {
      const std::string file = context.WritePng("session-frameset-0.png", sheet);
      section.html += fmt::format("<figure><img src=\"{}\" alt=\"frameset 0\"><figcaption>The images of the "
                                  "first frameset, one per camera.</figcaption></figure>\n", file);
    }
  }
  return section;
}

HtmlSection CalibrationSection(ReportContext& context) {
  HtmlSection section{"calibration", "Calibration", ""};
  const fs::path source = context.options->calib_report;
  if (!fs::is_directory(source)) {
    throw NotFound(fmt::format("{}: no calibration report folder (written by `footscan calibrate "
                               "--report DIR`)", source.string()));
  }
  const fs::path html_file = source / "report.html";
  if (fs::exists(html_file)) {
    // The calibration page's summary (figures, camera table, plate) between its title and its
    // pictures, with its headings one level down.
    const std::string page = ReadFileToString(html_file);
    const size_t begin = page.find("</h1>"), end = page.find("<h2>Pictures</h2>");
    if (begin != std::string::npos && end != std::string::npos && end > begin) {
      std::string summary = page.substr(begin + 5, end - begin - 5);
      for (const auto& [from, to] : {std::pair{"<h2>", "<h3>"}, std::pair{"</h2>", "</h3>"}}) {
        for (size_t at = summary.find(from); at != std::string::npos; at = summary.find(from, at)) {
          summary.replace(at, std::string(from).size(), to);
        }
      }
      section.html += summary;
    }
  }
  fs::create_directories(context.dir / "calibration");
  std::vector<fs::path> pictures;
  for (const auto& entry : fs::directory_iterator(source)) {
    const fs::path& path = entry.path();
    if (entry.is_regular_file() && (path.extension() == ".png" || path.filename() == "report.html" ||
                                    path.filename() == "report.md")) {
      fs::copy_file(path, context.dir / "calibration" / path.filename(), fs::copy_options::overwrite_existing);
      if (path.extension() == ".png") pictures.push_back(path.filename());
    }
  }
  std::sort(pictures.begin(), pictures.end());
  for (const fs::path& picture : pictures) {
    const std::string file = "calibration/" + picture.string();
    context.images.push_back(file);
    section.html += fmt::format("<figure><img src=\"{0}\" alt=\"{1}\" style=\"max-width:460px\">"
                                "<figcaption>{1}</figcaption></figure>\n", EscapeXml(file),
                                EscapeXml(picture.string()));
  }
  if (fs::exists(html_file)) section.html += "<p><a href=\"calibration/report.html\">The calibration report</a></p>\n";
  context.data["calibration"] = {{"folder", source.string()}, {"pictures", pictures.size()}};
  return section;
}

HtmlSection ReconSection(ReportContext& context) {
  HtmlSection section{"reconstruction", "Reconstruction", ""};
  const ReconRun& recon = *context.recon;
  std::vector<std::vector<std::string>> rows;
  PlotSeries seconds{"wall time", {}, {}}, faces{"faces (thousands)", {}, {}};
  nlohmann::json frames = nlohmann::json::array();
  for (const ReconFrameRecord& record : recon.records) {
    const bool ok = record.status == ReconFrameStatus::kOk;
    rows.push_back({fmt::format("{}", record.frameset), Fixed(record.time_s, 3), ok ? "ok" : "failed",
                    fmt::format("{}", record.summary.num_vertices), fmt::format("{}", record.summary.num_faces),
                    record.summary.watertight ? "yes" : "no", Fixed(record.seconds, 2), record.error});
    seconds.x.push_back(record.time_s), seconds.y.push_back(record.seconds);
    faces.x.push_back(record.time_s), faces.y.push_back(ok ? record.summary.num_faces * 1e-3 : kNaN);
    frames.push_back({{"frameset", record.frameset}, {"time_s", record.time_s}, {"ok", ok},
                      {"faces", record.summary.num_faces}, {"seconds", record.seconds}});
  }
  if (context.recon_eval) {
    PlotSeries median{"accuracy median", {}, {}}, p95{"accuracy p95", {}, {}},
        contact{"contact height p95", {}, {}}, completeness{"completeness", {}, {}},
        sole{"sole completeness", {}, {}};
    std::vector<std::vector<std::string>> eval_rows;
    for (const FrameEval& frame : context.recon_eval->frames) {
      const double t = context.TimeOf(frame.frameset);
      median.x.push_back(t), median.y.push_back(frame.stats.accuracy_median_mm);
      p95.x.push_back(t), p95.y.push_back(frame.stats.accuracy_p95_mm);
      contact.x.push_back(t), contact.y.push_back(frame.stats.contact_height_p95_mm);
      completeness.x.push_back(t), completeness.y.push_back(100.0 * frame.stats.completeness);
      sole.x.push_back(t), sole.y.push_back(100.0 * frame.stats.completeness_sole);
    }
    section.html += context.Figure(LinePlotSvg({median, p95, contact}, {"Scan error against the truth", "time (s)",
                                                                        "mm", 600, 260, true}),
                                   "Distance of the scan to the true surface (median, 95th percentile) and the "
                                   "scan's height where the true foot touches the glass (95th percentile).");
    section.html += context.Figure(LinePlotSvg({completeness, sole}, {"Completeness", "time (s)", "%", 600, 260, true}),
                                   "Share of the true surface within 1 mm of the scan, overall and on the sole.");
    context.data["recon_eval"] = context.recon_eval->ToJson();
  }
  section.html += context.Figure(LinePlotSvg({seconds}, {"Reconstruction time per frame", "time (s)", "s", 600, 220, true}),
                                 "Wall time of each frame (reading and writing included).");
  section.html += context.Figure(LinePlotSvg({faces}, {"Mesh size", "time (s)", "thousand faces", 600, 220, true}),
                                 "Faces of each frame's mesh.");
  section.html += HtmlTable({"frameset", "time s", "status", "vertices", "faces", "watertight", "seconds", "error"}, rows);
  context.data["recon_frames"] = frames;
  return section;
}

HtmlSection FitSection(ReportContext& context) {
  HtmlSection section{"fit", "Model fit", ""};
  const FitRun& fit = *context.fit;
  const JsonReader summary(fit.summary, (fit.dir / "fit.json").string());
  section.html += HtmlTable(
      {"side", "frames", "fitted", "failed", "mean scan RMS mm", "max scan RMS mm", "mean contact vertices"},
      {{summary.GetOr<std::string>("side", ""), fmt::format("{}", summary.GetOr<int>("num_frames", 0)),
        fmt::format("{}", summary.GetOr<int>("num_fitted", 0)), fmt::format("{}", summary.GetOr<int>("num_failed", 0)),
        Mm(summary.GetOr<double>("mean_scan_rms_m", kNaN), 3), Mm(summary.GetOr<double>("max_scan_rms_m", kNaN), 3),
        Fixed(summary.GetOr<double>("mean_contact_vertices", kNaN), 1)}});
  if (context.fit_eval) {
    PlotSeries mean{"mean", {}, {}}, p95{"p95", {}, {}}, contact{"contact mean", {}, {}}, iou{"contact IoU", {}, {}};
    for (const FrameEvaluation& frame : context.fit_eval->frames) {
      const double t = context.TimeOf(frame.frameset);
      mean.x.push_back(t), mean.y.push_back(frame.fitted ? frame.surface.mean_m * 1e3 : kNaN);
      p95.x.push_back(t), p95.y.push_back(frame.fitted ? frame.surface.p95_m * 1e3 : kNaN);
      contact.x.push_back(t), contact.y.push_back(frame.fitted ? frame.surface.contact_mean_m * 1e3 : kNaN);
      iou.x.push_back(t), iou.y.push_back(frame.fitted ? frame.contact_iou : kNaN);
    }
    section.html += context.Figure(LinePlotSvg({mean, p95, contact}, {"Fit error against the truth", "time (s)", "mm",
                                                                     600, 260, true}),
                                   "Distance of the fitted vertices to the true deformed surface: mean, 95th "
                                   "percentile, and mean where the true foot touches the glass.");
    section.html += context.Figure(LinePlotSvg({iou}, {"Contact IoU", "time (s)", "IoU", 600, 220, true}),
                                   "Intersection over union of the fitted and the true contact vertices.");
    context.data["fit_eval"] = context.fit_eval->ToJson();
  }
  const auto residual = [&](const char* name, double FitResiduals::*field) {
    return FitSeries(context, name, [field](const FrameFitRecord& r) { return r.residuals.*field * 1e3; });
  };
  std::vector<PlotSeries> residuals = {residual("scan to model RMS", &FitResiduals::scan_to_model_rms_m),
                                       residual("scan to model mean", &FitResiduals::scan_to_model_mean_m),
                                       residual("model to scan RMS", &FitResiduals::model_to_scan_rms_m)};
  // Fits with a deformation network keep the linear-only fit in each record ("linear").
  PlotSeries linear = FitSeries(context, "linear-only scan to model RMS", [&](const FrameFitRecord& r) {
    const nlohmann::json record = ReadJsonFile(FrameRecordPath(fit.dir, r.frameset));
    const nlohmann::json rms = record.value("/linear/residuals/scan_to_model_rms_m"_json_pointer, nlohmann::json());
    return rms.is_number() ? rms.get<double>() * 1e3 : kNaN;
  });
  if (std::any_of(linear.y.begin(), linear.y.end(), [](double y) { return std::isfinite(y); })) {
    residuals.push_back(linear);
  }
  section.html += context.Figure(
      LinePlotSvg(residuals, {"Fit residuals", "time (s)", "mm", 600, 260, true}),
      "Distances between the scan and the fitted surface (the fit's own residuals, no truth needed); "
      "with a deformation network also the linear-only fit's.");
  section.html += context.Figure(
      LinePlotSvg({FitSeries(context, "model vertices in contact",
                             [](const FrameFitRecord& r) {
                               return static_cast<double>(std::count(r.contact.begin(), r.contact.end(), 1));
                             })},
                  {"Contact", "time (s)", "vertices", 600, 220, true}),
      "Model vertices labelled as touching the glass.");
  std::vector<std::vector<std::string>> rows;
  nlohmann::json frames = nlohmann::json::array();
  for (size_t i = 0; i < fit.records.size(); ++i) {
    const FrameFitRecord& r = fit.records[i];
    const int contact = static_cast<int>(std::count(r.contact.begin(), r.contact.end(), 1));
    rows.push_back({fmt::format("{}", r.frameset), Fixed(context.fit_times[i], 3), r.ok ? "ok" : "failed",
                    Mm(r.residuals.scan_to_model_rms_m, 3), Mm(r.residuals.model_to_scan_rms_m, 3),
                    Fixed(100.0 * r.residuals.inlier_fraction, 1), fmt::format("{}", contact),
                    r.tracked ? "yes" : "no", Fixed(r.seconds, 2), r.error});
    frames.push_back({{"frameset", r.frameset}, {"time_s", context.fit_times[i]}, {"ok", r.ok},
                      {"residuals", r.residuals.ToJson()}, {"contact_vertices", contact},
                      {"measurements", r.measurements ? r.measurements->ToJson() : nlohmann::json()}});
  }
  section.html += HtmlTable({"frameset", "time s", "status", "scan to model RMS mm", "model to scan RMS mm",
                             "inliers %", "contact vertices", "tracked", "seconds", "error"}, rows);
  context.data["fit_frames"] = frames;
  return section;
}

HtmlSection MeasurementSection(ReportContext& context) {
  HtmlSection section{"measurements", "Foot measurements", ""};
  const FitRun& fit = *context.fit;
  if (std::none_of(fit.records.begin(), fit.records.end(), [](const FrameFitRecord& r) { return r.measurements; })) {
    context.notes.push_back("no fitted frame has measurements");
    return section;
  }
  using M = FootMeasurements;
  section.html += context.Figure(
      LinePlotSvg({MeasurementSeries(context, "foot length", 1e3, &M::foot_length_m),
                   MeasurementSeries(context, "truncated length", 1e3, &M::truncated_length_m)},
                  {"Foot length", "time (s)", "mm", 600, 240, false}),
      "Heel point to the tip of the longest toe, and to the medial ball point, along the foot axis.");
  section.html += context.Figure(
      LinePlotSvg({MeasurementSeries(context, "ball width", 1e3, &M::ball_width_m),
                   MeasurementSeries(context, "heel width", 1e3, &M::heel_width_m),
                   MeasurementSeries(context, "arch height", 1e3, &M::arch_height_m)},
                  {"Widths and arch height", "time (s)", "mm", 600, 240, false}),
      "Ball and heel width across the foot axis; dorsal arch height at 50 % of the foot length.");
  section.html += context.Figure(
      LinePlotSvg({MeasurementSeries(context, "ball girth", 1e3, &M::ball_girth_m),
                   MeasurementSeries(context, "instep girth", 1e3, &M::instep_girth_m)},
                  {"Girths", "time (s)", "mm", 600, 240, false}),
      "Tape-measure perimeters of the sections through the ball and the instep.");
  section.html += context.Figure(
      LinePlotSvg({MeasurementSeries(context, "arch height index", 1.0, &M::arch_height_index)},
                  {"Arch height index", "time (s)", "ratio", 600, 220, false}),
      "Arch height / truncated foot length (Williams & McClay 2000).");
  std::vector<std::vector<std::string>> rows;
  for (size_t i = 0; i < fit.records.size(); ++i) {
    const FrameFitRecord& r = fit.records[i];
    if (!r.measurements) {
      rows.push_back({fmt::format("{}", r.frameset), Fixed(context.fit_times[i], 3), "", "", "", "", "", "", "",
                      r.ok ? r.measurement_error : r.error});
      continue;
    }
    const M& m = *r.measurements;
    rows.push_back({fmt::format("{}", r.frameset), Fixed(context.fit_times[i], 3), Mm(m.foot_length_m, 1),
                    Mm(m.ball_width_m, 1), Mm(m.heel_width_m, 1), Mm(m.ball_girth_m, 1), Mm(m.instep_girth_m, 1),
                    Mm(m.arch_height_m, 1), Fixed(m.arch_height_index, 3), ""});
  }
  section.html += HtmlTable({"frameset", "time s", "length mm", "ball width mm", "heel width mm", "ball girth mm",
                             "instep girth mm", "arch height mm", "arch height index", "note"}, rows);
  return section;
}

HtmlSection TimingSection(ReportContext& context) {
  HtmlSection section{"timings", "Timings", ""};
  nlohmann::json timings = nlohmann::json::object();
  if (context.recon && context.recon->summary.is_object()) {
    const nlohmann::json& totals = context.recon->summary.value("stage_totals", nlohmann::json::object());
    std::vector<Bar> bars;
    if (totals.contains("seconds") && totals["seconds"].is_object()) {
      for (const auto& [stage, value] : totals["seconds"].items()) {
        if (value.is_number()) bars.push_back({stage, value.get<double>()});
      }
    }
    if (context.recon->summary.contains("seconds") && context.recon->summary["seconds"].is_number()) {
      bars.push_back({"run wall time", context.recon->summary["seconds"].get<double>()});
    }
    if (!bars.empty()) {
      section.html += context.Figure(BarChartSvg(bars, "s", {"Reconstruction stages (summed over frames)", "", "",
                                                            600, 120, false}),
                                     "Stage times of the frames computed in the last run (recon summary.json "
                                     "stage_totals; frames run in parallel, so the sum exceeds the wall time).");
      for (const Bar& bar : bars) timings["recon"][bar.label] = bar.value;
    }
  }
  if (context.fit) {
    std::vector<Bar> bars;
    for (const char* key : {"shape_seconds", "tracking_seconds", "mean_frame_seconds"}) {
      const auto it = context.fit->summary.find(key);
      if (it != context.fit->summary.end() && it->is_number()) bars.push_back({key, it->get<double>()});
    }
    if (!bars.empty()) {
      section.html += context.Figure(BarChartSvg(bars, "s", {"Fit stages", "", "", 600, 120, false}),
                                     "Shape estimate, tracking of all frames, and the mean time per frame (fit.json).");
      for (const Bar& bar : bars) timings["fit"][bar.label] = bar.value;
    }
  }
  for (const fs::path& file : context.options->timings) {
    const nlohmann::json json = ReadJsonFile(file);
    if (!json.is_object()) throw ParseError(file.string(), "/", "an object of stage names and seconds");
    std::vector<Bar> bars;
    const nlohmann::json flat = json.flatten();
    for (const auto& [key, value] : flat.items()) {
      if (value.is_number()) bars.push_back({key.substr(1), value.get<double>()});
    }
    if (bars.empty()) throw ParseError(file.string(), "/", "at least one number (seconds)");
    section.html += context.Figure(BarChartSvg(bars, "s", {file.filename().string(), "", "", 600, 120, false}),
                                   "Timings from " + file.string() + ".");
    for (const Bar& bar : bars) timings[file.filename().string()][bar.label] = bar.value;
  }
  if (timings.empty()) return section;
  context.data["timings"] = timings;
  return section;
}

}  // namespace footscan
