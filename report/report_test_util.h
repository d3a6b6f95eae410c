// Test data for the report and export tests: a tiny simulated session's outputs built in the
// test (nothing committed): a right foot rocking on the glass, its simulated scans as a
// reconstruction output folder (frames/NNNNNN.{ply,json}, summary.json), the simulator's truth,
// and a real FitSequence run of the project's foot model on the scans.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "calib/example_rigs.h"
#include "core/json_io.h"
#include "core/mesh_io.h"
#include "fitting/fit_sequence.h"
#include "recon/reconstruct_session.h"
#include "sim/fit_eval_scan.h"
#include "sim/ground_truth.h"
#include "sim/subjects.h"

namespace footscan::testing {

struct TinySession {
  std::filesystem::path dir, recon, fit, truth;
  std::vector<double> times_s;  // per frame, as the recon records say
};

inline constexpr double kTinyFrameRateHz = 60.0;

// `frames` framesets of a rocking right foot, time_s = 0.25 + k / 60 in the motion and
// k / 60 in the recon records (the session's clock starts at its first frameset).
inline TinySession MakeTinySession(const std::filesystem::path& dir, int frames = 3) {
  std::filesystem::remove_all(dir);
  TinySession session{dir, dir / "recon", dir / "fit", dir / "truth", {}};
  SubjectOptions subject_options;
  subject_options.seed = 3;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion;
  motion.type = MotionType::kRocking;
  GroundTruth truth;
  truth.rig = MakeExampleLabRig();
  truth.subject = MakeTruthSubject(subject);
  std::vector<TriMesh> scans;
  SessionReconSummary summary;
  summary.session = "tiny";
  std::filesystem::create_directories(session.recon / "frames");
  for (int k = 0; k < frames; ++k) {
    const double t = k / kTinyFrameRateHz;
    const MotionFrame frame = EvaluateMotion(motion, 0.25 + 0.3 * k);
    SimulatedScanOptions scan_options;
    scan_options.seed = static_cast<uint64_t>(k + 1);
    const SimulatedScanFrame data = SimulateScanFrame(subject, frame, scan_options);
    TruthFrameset truth_frame =
        MakeTruthFrameset(static_cast<frameset_id_t>(k), frame, data.frame, subject.subdivision->fine_faces);
    truth_frame.time_s = t;
    truth.framesets.push_back(truth_frame);
    scans.push_back(MeshFromArrays(data.scan.vertices, data.scan.faces));
    ReconFrameRecord record;
    record.frameset = static_cast<frameset_id_t>(k);
    record.index = static_cast<size_t>(k);
    record.time_s = t;
    record.mesh_file = FrameFileStem(record.frameset) + ".ply";
    record.seconds = 1.0 + 0.1 * k;
    record.summary.num_vertices = scans.back().n_vertices();
    record.summary.num_faces = scans.back().n_faces();
    record.summary.depth_seconds = 0.6;
    record.summary.fusion_seconds = 0.3;
    record.summary.total_seconds = 0.9;
    WriteMesh(session.recon / "frames" / record.mesh_file, scans.back());
    WriteJsonFileAtomic(session.recon / "frames" / (FrameFileStem(record.frameset) + ".json"), record.ToJson());
    summary.records.push_back(record);
    summary.stage_totals.depth_seconds += 0.6;
    summary.stage_totals.fusion_seconds += 0.3;
    summary.stage_totals.total_seconds += 0.9;
    session.times_s.push_back(t);
  }
  summary.num_ok = summary.num_computed = static_cast<size_t>(frames);
  summary.seconds = 2.0;
  WriteJsonFileAtomic(session.recon / "summary.json", summary.ToJson());
  WriteGroundTruth(session.truth, truth);

  SequenceInput input;
  for (int k = 0; k < frames; ++k) input.framesets.push_back(static_cast<frameset_id_t>(k));
  input.load = [scans](size_t i) { return scans[i]; };
  SequenceFitOptions options;
  options.side = "right";
  options.shape_frames = 1;
  options.progress = false;
  FitSequence(input, DefaultRightFootModel(), options, session.fit);
  return session;
}

inline std::filesystem::path TestDir(const std::string& name) {
  return std::filesystem::path(FOOTSCAN_BINARY_DIR) / "tmp" / name;
}

}  // namespace footscan::testing
