// The outputs of one session that reports and exports read: the fit folder (docs/formats.md,
// "Fit output"), the reconstruction folder ("Reconstruction output"), each optional, and the
// frame times that tie them together. Meshes are loaded on demand (a long session does not
// sit in memory).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/mesh.h"
#include "core/types.h"
#include "fitting/fit_sequence.h"
#include "recon/reconstruct_session.h"

namespace footscan {

struct FitRun {
  std::filesystem::path dir;
  nlohmann::json summary;               // fit.json as written
  std::vector<FrameFitRecord> records;  // the frames fit.json lists, in its order
};

// Reads FIT/fit.json and every frame record it lists. Throws NotFound when fit.json is
// missing (with what to run), ParseError naming the file and field for a malformed one.
FitRun ReadFitRun(const std::filesystem::path& fit_dir);

struct ReconRun {
  std::filesystem::path dir;
  nlohmann::json summary;                  // summary.json, null when the folder has none
  std::vector<ReconFrameRecord> records;   // by frameset id
  const ReconFrameRecord* Find(frameset_id_t frameset) const;  // null if absent
};

// Reads OUT/summary.json (if present) and OUT/frames/*.json. Throws NotFound when neither
// exists.
ReconRun ReadReconRun(const std::filesystem::path& recon_dir);

// Fitted meshes of a frame: FIT/frames/NNNNNN.ply (the model's V vertices) and
// NNNNNN-surface.ply (its Loop surface). The linear-only surface of a fit with a deformer
// (NNNNNN-linear-surface.ply) when it exists.
enum class FitMeshKind { kModel, kSurface, kLinearSurface };
std::filesystem::path FitMeshPath(const FitRun& fit, frameset_id_t frameset, FitMeshKind kind);
TriMesh ReadFitMesh(const FitRun& fit, frameset_id_t frameset, FitMeshKind kind);
std::filesystem::path ReconMeshPath(const ReconRun& recon, const ReconFrameRecord& record);

// The fitted frames' times in seconds since the session's first frameset: from the
// reconstruction records where they have the frameset, otherwise frameset / frame_rate_hz
// (frameset ids count trigger pulses). frame_rate_hz > 0.
std::vector<double> FitFrameTimes(const FitRun& fit, const ReconRun* recon, double frame_rate_hz);

// The frame rate of a rig file or session folder's rig.json (camera frame_rate_hz), or
// nullopt when there is none to read.
std::optional<double> FrameRateOfSession(const std::filesystem::path& session_dir);

}  // namespace footscan
