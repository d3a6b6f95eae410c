#include "report/session_data.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "calib/rig_io.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/mesh_io.h"

namespace footscan {

namespace fs = std::filesystem;

FitRun ReadFitRun(const fs::path& fit_dir) {
  const fs::path summary_file = fit_dir / "fit.json";
  if (!fs::exists(summary_file)) {
    throw NotFound(fmt::format("{}: no fit summary (fit.json); run `footscan fit SESSION --recon "
                               "OUT -o {}` first, or let a running fit finish",
                               summary_file.string(), fit_dir.string()));
  }
  FitRun run;
  run.dir = fit_dir;
  run.summary = ReadJsonFile(summary_file);
  const JsonReader reader(run.summary, summary_file.string());
  if (reader.Get<std::string>("format") != kFitFormat) {
    reader.Fail("format", fmt::format("\"{}\"", kFitFormat));
  }
  const int version = reader.Get<int>("version");
  if (version < 1 || version > kFitFormatVersion) {
    reader.Fail("version", fmt::format("a version from 1 to {}", kFitFormatVersion));
  }
  for (const JsonReader& frame : reader.Array("frames")) {
    const fs::path file = fit_dir / frame.Get<std::string>("file");
    run.records.push_back(ReadFrameRecord(file));
  }
  return run;
}

const ReconFrameRecord* ReconRun::Find(frameset_id_t frameset) const {
  for (const ReconFrameRecord& record : records) {
    if (record.frameset == frameset) return &record;
  }
  return nullptr;
}

ReconRun ReadReconRun(const fs::path& recon_dir) {
  ReconRun run;
  run.dir = recon_dir;
  const fs::path summary_file = recon_dir / "summary.json";
  if (fs::exists(summary_file)) run.summary = ReadJsonFile(summary_file);
  if (fs::is_directory(recon_dir / "frames")) run.records = ReadReconFrameRecords(recon_dir);
  if (run.summary.is_null() && run.records.empty()) {
    throw NotFound(fmt::format("{}: not a reconstruction output folder (no summary.json, no "
                               "frames/*.json); run `footscan reconstruct SESSION --calib RIG -o {}`",
                               recon_dir.string(), recon_dir.string()));
  }
  return run;
}

fs::path FitMeshPath(const FitRun& fit, frameset_id_t frameset, FitMeshKind kind) {
  const fs::path record = FrameRecordPath(fit.dir, frameset);
  const std::string stem = record.stem().string();
  const char* suffix = kind == FitMeshKind::kModel     ? ".ply"
                       : kind == FitMeshKind::kSurface ? "-surface.ply"
                                                       : "-linear-surface.ply";
  return record.parent_path() / (stem + suffix);
}

TriMesh ReadFitMesh(const FitRun& fit, frameset_id_t frameset, FitMeshKind kind) {
  return ReadMesh(FitMeshPath(fit, frameset, kind));
}

fs::path ReconMeshPath(const ReconRun& recon, const ReconFrameRecord& record) {
  return recon.dir / "frames" / record.mesh_file;
}

std::vector<double> FitFrameTimes(const FitRun& fit, const ReconRun* recon, double frame_rate_hz) {
  if (!(frame_rate_hz > 0.0) || !std::isfinite(frame_rate_hz)) {
    throw InvalidArgument(fmt::format("FitFrameTimes: frame_rate_hz = {}: must be > 0", frame_rate_hz));
  }
  std::vector<double> times;
  times.reserve(fit.records.size());
  for (const FrameFitRecord& record : fit.records) {
    const ReconFrameRecord* match = recon ? recon->Find(record.frameset) : nullptr;
    times.push_back(match ? match->time_s : static_cast<double>(record.frameset) / frame_rate_hz);
  }
  return times;
}

std::optional<double> FrameRateOfSession(const fs::path& session_dir) {
  const fs::path rig_file = fs::is_directory(session_dir) ? session_dir / "rig.json" : session_dir;
  if (!fs::exists(rig_file)) return std::nullopt;
  return ReadRigFile(rig_file).trigger.frame_rate_hz;
}

}  // namespace footscan
