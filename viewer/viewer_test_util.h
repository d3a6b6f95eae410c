// Test fixture of the viewer's tests: a small pipeline output made without rendering, as
// fitting/fit_sequence_test.cc does it. A simulated right foot rocks for `num_frames` frames;
// each frame's "scan" is the simulator's deformed fine mesh with noise, holes and no top
// (sim/fit_eval_scan.h), written as a reconstruction folder (records and PLYs in the format of
// recon/reconstruct_session.h), the truth beside it (SESSION/truth), and the fit made by
// FitSequence from those scans:
//   DIR/recon/{summary.json, frames/NNNNNN.{json,ply}}
//   DIR/session/truth/...          (rig.json: the example lab rig)
//   DIR/fit/{fit.json, frames/...}
// Frame `failed_frame` (if >= 0) is recorded as a failed reconstruction.
#pragma once

#include <filesystem>

#include "calib/example_rigs.h"
#include "core/json_io.h"
#include "core/mesh_io.h"
#include "fitting/fit_sequence.h"
#include "recon/reconstruct_session.h"
#include "sim/fit_eval_scan.h"
#include "sim/ground_truth.h"

namespace footscan::viewer_test {

struct PipelineOutput {
  std::filesystem::path dir, recon, fit, truth;
  GroundTruth truth_data;
  std::vector<VertexMatrix> fine_rigid;  // the simulator's rigid fine mesh per frame
};

inline PipelineOutput WritePipelineOutput(const std::filesystem::path& dir, int num_frames,
                                          int failed_frame = -1) {
  namespace fs = std::filesystem;
  fs::remove_all(dir);
  PipelineOutput out{dir, dir / "recon", dir / "fit", dir / "session" / "truth", {}, {}};
  SubjectOptions subject_options;
  subject_options.seed = 3;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion;
  motion.type = MotionType::kRocking;
  out.truth_data.rig = MakeExampleLabRig();
  out.truth_data.subject = MakeTruthSubject(subject);
  std::vector<TriMesh> scans;
  SequenceInput input;
  fs::create_directories(out.recon / "frames");
  const double frame_period_s = 1.0 / out.truth_data.rig.trigger.frame_rate_hz;
  for (int k = 0; k < num_frames; ++k) {
    const double time_s = 0.25 * k;  // a quarter of the rocking cycle apart
    const MotionFrame frame = EvaluateMotion(motion, time_s);
    SimulatedScanOptions scan_options;
    scan_options.seed = static_cast<uint64_t>(k + 1);
    const SimulatedScanFrame data = SimulateScanFrame(subject, frame, scan_options);
    const auto id = static_cast<frameset_id_t>(k);
    out.truth_data.framesets.push_back(
        MakeTruthFrameset(id, frame, data.frame, subject.subdivision->fine_faces));
    out.truth_data.framesets.back().time_s = time_s;
    out.fine_rigid.push_back(data.frame.fine_rigid);
    ReconFrameRecord record;
    record.frameset = id;
    record.index = static_cast<size_t>(k);
    record.time_s = k * frame_period_s;
    if (k == failed_frame) {
      record.status = ReconFrameStatus::kFailed;
      record.error = "no foreground";
    } else {
      record.mesh_file = FrameFileStem(id) + ".ply";
      const TriMesh scan = MeshFromArrays(data.scan.vertices, data.scan.faces);
      WriteMesh(out.recon / "frames" / record.mesh_file, scan);
      scans.push_back(scan);
      input.framesets.push_back(id);
    }
    WriteJsonFileAtomic(out.recon / "frames" / (FrameFileStem(id) + ".json"), record.ToJson());
  }
  WriteGroundTruth(out.truth, out.truth_data);
  // Paths as a run records them: relative to the working directory of the run (here the
  // fixture's folder's parent, so the viewer has to resolve them against an ancestor).
  const fs::path session_rel = dir.filename() / "session";
  WriteJsonFileAtomic(out.recon / "summary.json",
                      {{"format", kReconSummaryFormat}, {"version", kReconOutputVersion},
                       {"session", session_rel.string()},
                       {"calibration", (session_rel / "truth" / "rig.json").string()}});
  SequenceFitOptions options;
  options.side = "right";
  options.shape_frames = 1;
  options.progress = false;
  input.load = [&scans](size_t i) { return scans[i]; };
  FitSequence(input, DefaultRightFootModel(), options, out.fit,
              {{"recon", (dir.filename() / "recon").string()},
               {"session", session_rel.string()}});
  return out;
}

}  // namespace footscan::viewer_test
