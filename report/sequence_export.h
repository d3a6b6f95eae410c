// Exports of a fitted sequence (`footscan export`): per-frame meshes (PLY or OBJ) of the fit
// and, with a reconstruction, of the scans; a CSV of every frame's parameters, residuals and
// measurements; the glTF 2.0 sequence (report/gltf_export.h). File names and the CSV header
// are documented in docs/report.md.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report/gltf_export.h"
#include "report/session_data.h"

namespace footscan {

enum class ExportFormat { kPly, kObj, kGltf, kCsv };
ExportFormat ParseExportFormat(const std::string& text);  // "ply", "obj", "gltf", "csv"
const char* ExportFormatName(ExportFormat format);

struct SequenceExportOptions {
  std::vector<ExportFormat> formats = {ExportFormat::kPly, ExportFormat::kGltf, ExportFormat::kCsv};
  GltfExportOptions gltf;          // which mesh goes into the glTF
  bool binary_gltf = true;         // fit.glb (true) or fit.gltf
  double frame_rate_hz = 60.0;     // frame times when the recon does not give them, > 0
  void Check() const;              // throws InvalidArgument naming the field
};

struct SequenceExportSummary {
  std::filesystem::path folder;
  std::vector<std::string> files;  // relative to the folder
  int num_frames = 0;              // fit records
  int num_exported_frames = 0;     // ok frames with meshes written
  int num_scans = 0;
  std::optional<GltfExportSummary> gltf;
  std::string BriefReport() const;
  nlohmann::json ToJson() const;
};

// The CSV text (header + one row per fit record; docs/report.md lists the columns).
std::string FitCsv(const FitRun& fit, const std::vector<double>& times_s);
// The CSV's column names (pose and beta columns sized from the first record).
std::vector<std::string> FitCsvHeader(const FitRun& fit);

// Writes the formats into `out_dir` (created). `recon` may be null (no scans, times from
// the frame rate).
SequenceExportSummary ExportSequence(const FitRun& fit, const ReconRun* recon,
                                     const SequenceExportOptions& options,
                                     const std::filesystem::path& out_dir);

}  // namespace footscan
