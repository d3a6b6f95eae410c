// Reconstruction of a whole recorded session (docs/reconstruction.md): every frameset of a frame
// range through one ReconPipeline, into an output folder (docs/formats.md, "Reconstruction
// output"):
//
//   OUT/frames/NNNNNN.ply    the mesh of frameset NNNNNN (its id), world frame, metres
//   OUT/frames/NNNNNN.json   its record: status ("ok" / "failed"), error, stage times, counts
//   OUT/summary.json         the run's summary, rewritten at the end of every run
//
// Parallelism on the project's 2-core machines: `frames_in_flight` framesets (default 2, one
// per core) go through a TBB pipeline at once (read serially, reconstructed in parallel,
// written as they finish), and each frameset's stages run their own parallel loops on the same
// TBB arena, so a core that would idle in one frameset's serial part (I/O, mesh cleanup) works
// on the other frameset's parallel loops. Memory grows with frames_in_flight (about 0.5 GB per
// lab-rig frameset).
//
// Resumable: a frame's mesh and then its record are written atomically (temporary + rename),
// so a crash or Ctrl-C loses only the frames in flight; a later run skips every frame whose
// record says "ok" with the same backend, refraction setting and cap height and whose mesh exists, and
// recomputes the rest (failed frames included). A per-frame failure (an image of a camera the
// rig has not calibrated, an empty frameset, no foreground, no depth) is recorded and the
// other frames are still done.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "core/progress.h"
#include "core/types.h"
#include "recon/recon_pipeline.h"

namespace footscan {

inline constexpr std::string_view kReconFrameFormat = "footscan-recon-frame";
inline constexpr std::string_view kReconSummaryFormat = "footscan-recon-summary";
inline constexpr int kReconOutputVersion = 1;

// Framesets [first, end) by their position in the session.
struct FrameRange {
  size_t first = 0;
  size_t end = std::numeric_limits<size_t>::max();  // max: to the end of the session
};

// "A:B", "A:", ":B", ":" or "A" (just frameset A); InvalidArgument naming the text otherwise.
FrameRange ParseFrameRange(const std::string& text);

enum class ReconFrameStatus { kOk, kFailed };

// OUT/frames/NNNNNN.json.
struct ReconFrameRecord {
  frameset_id_t frameset = 0;   // the session's frameset id (names the files)
  size_t index = 0;             // position in the session
  double time_s = 0.0;          // since the session's first frameset
  ReconFrameStatus status = ReconFrameStatus::kOk;
  std::string error;            // why it failed (empty when ok)
  std::string mesh_file;        // "NNNNNN.ply" in OUT/frames (empty when failed)
  std::vector<camera_id_t> skipped_cameras;  // cameras left out (not calibrated, dropped)
  double seconds = 0.0;         // wall time of the frame, reading and writing included
  FramesetReconSummary summary; // stage times and counts (zero when failed)

  nlohmann::json ToJson() const;
  static ReconFrameRecord FromJson(const nlohmann::json& json, const std::string& file);
};

std::string FrameFileStem(frameset_id_t frameset);  // "000042"

// Reads one record (IoError, ParseError naming the file and field).
ReconFrameRecord ReadReconFrameRecord(const std::filesystem::path& path);
// Every OUT/frames/*.json, sorted by frameset id (none: empty).
std::vector<ReconFrameRecord> ReadReconFrameRecords(const std::filesystem::path& out_dir);

struct SessionReconOptions {
  ReconOptions recon;
  FrameRange frames;                 // which framesets
  int frames_in_flight = 2;          // framesets reconstructed at once, [1, 64]
  bool skip_uncalibrated_cameras = false;  // leave out cameras the rig lacks (else frames
                                           // with their images fail)
  ProgressReporter::Mode progress = ProgressReporter::Mode::kAuto;  // bar on stderr
  void Check() const;
};

struct SessionReconSummary {
  std::string session;
  std::string calibration;           // where the rig came from (free text, e.g. the file)
  std::string backend;
  size_t num_session_framesets = 0;
  FrameRange frames;                 // the range run, clipped to the session
  size_t num_computed = 0;           // reconstructed in this run (ok or failed)
  size_t num_skipped = 0;            // already done by an earlier run
  size_t num_ok = 0;                 // in the range, this run or earlier
  size_t num_failed = 0;             // in the range
  std::vector<camera_id_t> skipped_cameras;  // not calibrated, left out of every frame
  int frames_in_flight = 0;
  int threads = 0;
  double seconds = 0.0;              // wall time of this run
  FramesetReconSummary stage_totals; // sums over the frames computed in this run (ok ones)
  std::vector<ReconFrameRecord> records;  // every frame of the range, by frameset id

  nlohmann::json ToJson() const;
  std::string BriefReport() const;   // a few lines for people
};

// Reconstructs framesets [first, end) of the session into `out_dir` (created if missing).
// Throws NotFound / IoError for a session that cannot be opened, InvalidArgument for a range
// that selects no frameset or for bad options, FailedPrecondition when another run holds the
// output folder. Per-frame problems are recorded, not thrown.
SessionReconSummary ReconstructSession(const std::filesystem::path& session_dir, const Rig& rig,
                                       const std::filesystem::path& out_dir,
                                       const SessionReconOptions& options,
                                       const std::string& calibration_source = "");

}  // namespace footscan
