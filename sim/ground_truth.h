// The simulator's ground truth beside a session (docs/formats.md), version 1:
//   TRUTH/truth.json          {"format": "footscan-sim-truth", "version": 1, "rig": "rig.json",
//                              "subject": {...}, "framesets": [{"frameset", "time_s",
//                              "file": "framesets/000000.json"}, ...]}
//   TRUTH/rig.json            the true rig (calib/rig_io.h)
//   TRUTH/framesets/NNNNNN.json  model parameters, world_from_model, load signal, contact
//                              labels (vertex ids in contact) of the model and the fine mesh
//   TRUTH/framesets/NNNNNN.ply   the deformed high-resolution foot mesh, world frame, metres
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "core/mesh.h"
#include "core/rigid3.h"
#include "core/types.h"
#include "fitting/supr_forward.h"
#include "sim/contact_deformation.h"

namespace footscan {

inline constexpr std::string_view kTruthFormat = "footscan-sim-truth";
inline constexpr int kTruthFormatVersion = 1;

struct TruthSubject {
  std::string name;        // e.g. "right-seed1"
  std::string side;        // "right" / "left"
  std::string model;       // model name (SuprModel::name)
  int num_model_vertices = 0;
  int num_fine_vertices = 0;
  int subdivision_levels = 0;
};

struct TruthFrameset {
  frameset_id_t frameset = 0;
  double time_s = 0.0;
  SuprParams params;
  Rigid3d world_from_model;
  double load_fraction = 0.0;
  double com_fraction = 0.0;
  VertexMatrix fine_vertices;   // deformed, world
  FaceMatrix fine_faces;
  std::vector<uint8_t> model_contact;  // one per model vertex
  std::vector<uint8_t> fine_contact;   // one per fine vertex
};

struct GroundTruth {
  Rig rig;
  TruthSubject subject;
  std::vector<TruthFrameset> framesets;
};

// A frameset's truth from a simulated foot frame.
TruthFrameset MakeTruthFrameset(frameset_id_t frameset, const MotionFrame& motion,
                                const FootFrame& foot, const FaceMatrix& fine_faces);
TruthSubject MakeTruthSubject(const Subject& subject);

// Writes the whole directory (creating it); every file atomically, truth.json last.
void WriteGroundTruth(const std::filesystem::path& dir, const GroundTruth& truth);
// Reads it back; ParseError naming the file and field for anything malformed.
GroundTruth ReadGroundTruth(const std::filesystem::path& dir);

}  // namespace footscan
