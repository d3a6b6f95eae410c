// The simulator's ground truth beside a session (docs/formats.md), version 2 (reads 1 and 2):
//   TRUTH/truth.json          {"format": "footscan-sim-truth", "version": 2, "kind": "foot",
//                              "rig": "rig.json", "subject": {...}, "framesets": [{"frameset",
//                              "time_s", "file": "framesets/000000.json"}, ...],
//                              "masks": "masks/{frameset}/{camera}.png" (optional)}
//   TRUTH/rig.json            the true rig (calib/rig_io.h)
//   TRUTH/framesets/NNNNNN.json  model parameters, world_from_model, load signal, contact
//                              labels (vertex ids in contact) of the model and the fine mesh
//   TRUTH/framesets/NNNNNN.ply   the deformed high-resolution foot mesh, world frame, metres
//   TRUTH/framesets/NNNNNN-shank.ply  the closed shank above the foot's leg cut (version 3,
//                              optional: "shank_mesh" in the frameset's JSON), world, metres;
//                              its first vertices are the fine mesh's leg-cut loop
//                              (sim/subjects.h MakeShankMesh), so the two weld into the whole
//                              rendered surface (TrueSurface)
// Version 2 adds "kind" ("foot", or "calibration": no subject, no foot framesets, and
// "calibration": "calibration.json" with the true board poses and full-board sightings, the
// boards in a board file "boards.json"), and the optional per-camera foreground masks.
// Version 1 files read as kind "foot" without masks; version 3 adds the optional shank (files
// of versions 1 and 2 have none: their renders had none either).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "core/mesh.h"
#include "core/rigid3.h"
#include "core/types.h"
#include "fitting/supr_forward.h"
#include "sim/calib_scenes.h"
#include "sim/contact_deformation.h"

namespace footscan {

inline constexpr std::string_view kTruthFormat = "footscan-sim-truth";
inline constexpr int kTruthFormatVersion = 3;  // written; 1, 2 and 3 are read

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
  VertexMatrix shank_vertices;  // the shank (world; ring 0 = the fine leg-cut loop), or empty
  FaceMatrix shank_faces;
};

// The whole true surface of a frameset: the fine foot mesh with the shank welded on at the leg
// cut (closed), or the fine mesh alone when the truth has no shank.
void TrueSurface(const TruthFrameset& truth, VertexMatrix& vertices, FaceMatrix& faces);

// The board poses of a calibration session, one per frameset (CalibBoardPose::frameset), and
// which camera sees which face whole (the sightings of the recorded framesets and cameras).
struct TruthCalibration {
  std::vector<BoardDefinition> boards;
  std::vector<CalibBoardPose> poses;
  std::vector<BoardSighting> sightings;
};

struct GroundTruth {
  std::string kind = "foot";  // "foot" or "calibration" (version 1: always "foot")
  Rig rig;
  TruthSubject subject;                  // kind foot
  std::vector<TruthFrameset> framesets;  // kind foot
  std::optional<TruthCalibration> calibration;  // kind calibration
  // Per-camera foreground masks (8-bit PNG, 255 = foot), relative to the truth folder, with
  // {frameset} (6 digits) and {camera} (camera name) replaced; "" = none written.
  std::string masks;
};

inline constexpr std::string_view kTruthMaskPattern = "masks/{frameset}/{camera}.png";
// The mask file of a frameset and camera (truth.masks must be set; FailedPrecondition if not).
std::filesystem::path TruthMaskPath(const std::filesystem::path& dir, const GroundTruth& truth,
                                    frameset_id_t frameset, const std::string& camera_name);

// A frameset's truth from a simulated foot frame.
TruthFrameset MakeTruthFrameset(frameset_id_t frameset, const MotionFrame& motion,
                                const FootFrame& foot, const FaceMatrix& fine_faces);
TruthSubject MakeTruthSubject(const Subject& subject);

// Writes the whole directory (creating it); every file atomically, truth.json last.
void WriteGroundTruth(const std::filesystem::path& dir, const GroundTruth& truth);
// Reads it back; ParseError naming the file and field for anything malformed.
GroundTruth ReadGroundTruth(const std::filesystem::path& dir);

}  // namespace footscan
