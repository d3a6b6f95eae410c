#include "report/sequence_export.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>

#include "core/error.h"
#include "core/file_util.h"
#include "core/mesh_io.h"
#include "core/options.h"

namespace footscan {

namespace fs = std::filesystem;

ExportFormat ParseExportFormat(const std::string& text) {
  if (text == "ply") return ExportFormat::kPly;
  if (text == "obj") return ExportFormat::kObj;
  if (text == "gltf" || text == "glb") return ExportFormat::kGltf;
  if (text == "csv") return ExportFormat::kCsv;
  throw InvalidArgument(fmt::format("export format \"{}\": expected one of ply, obj, gltf, csv", text));
}

const char* ExportFormatName(ExportFormat format) {
  switch (format) {
    case ExportFormat::kPly: return "ply";
    case ExportFormat::kObj: return "obj";
    case ExportFormat::kGltf: return "gltf";
    case ExportFormat::kCsv: return "csv";
  }
  return "?";
}

void SequenceExportOptions::Check() const {
  OptionChecker check("SequenceExportOptions");
  check.Greater("frame_rate_hz", frame_rate_hz, 0.0);
  if (formats.empty()) throw InvalidArgument("SequenceExportOptions::formats: must name at least one format");
  gltf.Check();
}

namespace {

std::string Cell(double value) { return fmt::format("{}", value); }  // shortest round-trip text

const char* kMeasurementColumns[] = {"foot_length_m", "ball_width_m", "heel_width_m", "ball_girth_m",
                                     "instep_girth_m", "arch_height_m", "truncated_length_m",
                                     "arch_height_index"};

std::vector<double> MeasurementValues(const FootMeasurements& m) {
  return {m.foot_length_m, m.ball_width_m, m.heel_width_m, m.ball_girth_m, m.instep_girth_m,
          m.arch_height_m, m.truncated_length_m, m.arch_height_index};
}

// Text cells must not break the CSV: quotes doubled, the cell quoted (RFC 4180).
std::string Quoted(const std::string& text) {
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
}

}  // namespace

std::vector<std::string> FitCsvHeader(const FitRun& fit) {
  std::vector<std::string> header = {"frameset", "time_s", "status", "side", "tracked", "seconds",
                                     "contact_vertices", "scan_contact_vertices", "scan_to_model_rms_m",
                                     "scan_to_model_mean_m", "model_to_scan_rms_m", "inlier_fraction",
                                     "below_glass_max_m", "num_scan_points"};
  header.insert(header.end(), std::begin(kMeasurementColumns), std::end(kMeasurementColumns));
  for (const char* axis : {"x", "y", "z"}) header.push_back(fmt::format("rotation_{}", axis));
  for (const char* axis : {"x", "y", "z"}) header.push_back(fmt::format("translation_{}", axis));
  Eigen::Index num_pose = 0, num_betas = 0;
  for (const FrameFitRecord& record : fit.records) {
    num_pose = std::max(num_pose, record.params.pose.size());
    num_betas = std::max(num_betas, record.params.betas.size());
  }
  for (Eigen::Index i = 0; i < num_pose; ++i) header.push_back(fmt::format("pose_{}", i));
  for (Eigen::Index i = 0; i < num_betas; ++i) header.push_back(fmt::format("beta_{}", i));
  header.push_back("error");
  return header;
}

std::string FitCsv(const FitRun& fit, const std::vector<double>& times_s) {
  if (times_s.size() != fit.records.size()) {
    throw InvalidArgument(fmt::format("FitCsv: {} times for {} fit records", times_s.size(), fit.records.size()));
  }
  const std::vector<std::string> header = FitCsvHeader(fit);
  std::string csv = fmt::format("{}\n", fmt::join(header, ","));
  const size_t num_pose = static_cast<size_t>(std::count_if(header.begin(), header.end(),
                                                            [](const std::string& h) { return h.rfind("pose_", 0) == 0; }));
  const size_t num_betas = static_cast<size_t>(std::count_if(header.begin(), header.end(),
                                                             [](const std::string& h) { return h.rfind("beta_", 0) == 0; }));
  for (size_t i = 0; i < fit.records.size(); ++i) {
    const FrameFitRecord& r = fit.records[i];
    std::vector<std::string> row = {
        fmt::format("{}", r.frameset), Cell(times_s[i]), r.ok ? "ok" : "failed", r.side, r.tracked ? "1" : "0",
        Cell(r.seconds), fmt::format("{}", std::count(r.contact.begin(), r.contact.end(), 1)),
        fmt::format("{}", r.scan_contact_vertices), Cell(r.residuals.scan_to_model_rms_m),
        Cell(r.residuals.scan_to_model_mean_m), Cell(r.residuals.model_to_scan_rms_m),
        Cell(r.residuals.inlier_fraction), Cell(r.residuals.below_glass_max_m),
        fmt::format("{}", r.residuals.num_scan_points)};
    if (r.measurements) {
      for (double value : MeasurementValues(*r.measurements)) row.push_back(Cell(value));
    } else {
      row.insert(row.end(), std::size(kMeasurementColumns), "");
    }
    for (int c = 0; c < 3; ++c) row.push_back(Cell(r.params.rotation(c)));
    for (int c = 0; c < 3; ++c) row.push_back(Cell(r.params.translation(c)));
    for (size_t k = 0; k < num_pose; ++k) {
      row.push_back(k < static_cast<size_t>(r.params.pose.size()) ? Cell(r.params.pose(static_cast<Eigen::Index>(k))) : "");
    }
    for (size_t k = 0; k < num_betas; ++k) {
      row.push_back(k < static_cast<size_t>(r.params.betas.size()) ? Cell(r.params.betas(static_cast<Eigen::Index>(k))) : "");
    }
    const std::string error = r.ok ? r.measurement_error : r.error;
    row.push_back(error.empty() ? "" : Quoted(error));
    csv += fmt::format("{}\n", fmt::join(row, ","));
  }
  return csv;
}

SequenceExportSummary ExportSequence(const FitRun& fit, const ReconRun* recon,
                                     const SequenceExportOptions& options, const fs::path& out_dir) {
  options.Check();
  fs::create_directories(out_dir);
  const std::vector<double> times = FitFrameTimes(fit, recon, options.frame_rate_hz);
  SequenceExportSummary summary;
  summary.folder = out_dir;
  summary.num_frames = static_cast<int>(fit.records.size());
  const auto has = [&](ExportFormat format) {
    return std::find(options.formats.begin(), options.formats.end(), format) != options.formats.end();
  };
  for (ExportFormat format : {ExportFormat::kPly, ExportFormat::kObj}) {
    if (!has(format)) continue;
    const std::string extension = format == ExportFormat::kPly ? ".ply" : ".obj";
    fs::create_directories(out_dir / "frames");
    int exported = 0, scans = 0;
    for (const FrameFitRecord& record : fit.records) {
      if (!record.ok) continue;
      const std::string stem = "frames/" + FrameRecordPath(fit.dir, record.frameset).stem().string();
      WriteMesh(out_dir / (stem + "-fit" + extension), ReadFitMesh(fit, record.frameset, FitMeshKind::kModel));
      WriteMesh(out_dir / (stem + "-fit-surface" + extension), ReadFitMesh(fit, record.frameset, FitMeshKind::kSurface));
      summary.files.push_back(stem + "-fit" + extension);
      summary.files.push_back(stem + "-fit-surface" + extension);
      ++exported;
      const ReconFrameRecord* scan = recon ? recon->Find(record.frameset) : nullptr;
      if (scan && scan->status == ReconFrameStatus::kOk) {
        WriteMesh(out_dir / (stem + "-scan" + extension), ReadMesh(ReconMeshPath(*recon, *scan)));
        summary.files.push_back(stem + "-scan" + extension);
        ++scans;
      }
    }
    summary.num_exported_frames = exported;
    summary.num_scans = scans;
  }
  if (has(ExportFormat::kCsv)) {
    WriteFileAtomic(out_dir / "fit.csv", FitCsv(fit, times));
    summary.files.push_back("fit.csv");
  }
  if (has(ExportFormat::kGltf)) {
    const std::string name = options.binary_gltf ? "fit.glb" : "fit.gltf";
    summary.gltf = WriteFitGltf(out_dir / name, fit, times, options.gltf);
    summary.files.push_back(name);
    summary.num_exported_frames = std::max(summary.num_exported_frames, summary.gltf->num_frames);
  }
  return summary;
}

std::string SequenceExportSummary::BriefReport() const {
  std::string text = fmt::format("exported {} of {} frames into {} ({} files", num_exported_frames, num_frames,
                                 folder.string(), files.size());
  if (num_scans > 0) text += fmt::format(", {} scans", num_scans);
  text += ")\n";
  if (gltf) {
    text += fmt::format("glTF {}: {} morph targets of {} vertices, {} triangles, {:.3f} s of animation, {} bytes\n",
                        gltf->file.string(), gltf->num_frames, gltf->num_vertices, gltf->num_triangles,
                        gltf->times_s.back() - gltf->times_s.front(), gltf->bytes);
  }
  return text;
}

nlohmann::json SequenceExportSummary::ToJson() const {
  nlohmann::json json = {{"folder", folder.string()}, {"files", files}, {"num_frames", num_frames},
                         {"num_exported_frames", num_exported_frames}, {"num_scans", num_scans}};
  json["gltf"] = gltf ? gltf->ToJson() : nlohmann::json();
  return json;
}

}  // namespace footscan
