// Simulator scene files: what `footscan sim record` and `footscan sim serve` render, as a small
// versioned JSON document (docs/formats.md, "Simulated sessions and scene files"):
//
//   {"format": "footscan-sim-scene", "version": 1, "kind": "foot",
//    "rig": {"width": 640, "height": 512, "focal_px": 850, "cameras": [1, 9]},
//    "render": {"samples_per_axis": 2, "noise": true, "seed": 3},
//    "subject": {"side": "left", "seed": 2, "num_betas": 8},
//    "motion": {"type": "rocking", "seed": 2, "start_s": 0.25, "frames": 3}}
//
// kind "foot": a subject (sim/subjects.h) in a motion (sim/motions.h) pressed onto the glass
// (sim/contact_deformation.h); kind "calibration": the ChArUco board poses of
// sim/calib_scenes.h (moving board, then the double-sided board lying on the glass), its
// "calibration" object setting the CalibSceneOptions fields of the same names (pose count,
// volume, share under the glass, share of edge poses `edge_fraction`, ...; boards excepted). "rig"
// overrides fields of the lab layout (sim/rig_layouts.h) and may keep only some cameras. Every
// section and field is optional except "format", "version" and "kind"; unknown keys are errors.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/types.h"
#include "sim/calib_scenes.h"
#include "sim/motions.h"
#include "sim/render.h"
#include "sim/rig_layouts.h"
#include "sim/subjects.h"

namespace footscan {

inline constexpr std::string_view kSimSceneFormat = "footscan-sim-scene";
inline constexpr int kSimSceneFormatVersion = 1;

enum class SimSceneKind { kFoot, kCalibration };
std::string_view SimSceneKindName(SimSceneKind kind);  // "foot" / "calibration"

struct SimScene {
  SimSceneKind kind = SimSceneKind::kFoot;
  std::string name;                   // free text ("" -> the file's stem)
  RigLayoutOptions rig;               // the lab layout with the file's overrides
  std::vector<camera_id_t> cameras;   // render only these rig cameras (empty: all)
  RenderOptions render;               // samples, sensor noise, seed
  bool projectors = true;             // speckle projectors on (default: foot yes, calibration no)
  double ambient_irradiance = 0.25;   // scene ambient light (default: foot 0.25, calibration 1.0)
  double exposure_s = 0.002;          // exposure stamped on the recorded frames, seconds, > 0
  // kind foot:
  SubjectOptions subject;
  MotionOptions motion;               // frame rate = the rig's
  double start_s = 0.0;               // time of the first frameset in the motion, seconds, >= 0
  int frames = 3;                     // framesets, >= 1 ("frames" or "duration_s" x rate)
  // kind calibration:
  CalibSceneOptions calibration;
  int max_framesets = 0;              // first poses only (0: all: moving, then on the glass)

  void Check() const;  // throws InvalidArgument naming the field
  nlohmann::json ToJson() const;  // the scene as a file of this format (all fields written)
};

// Parses a scene document; ParseError naming `file`, the JSON path and the expectation.
SimScene ParseSimScene(const nlohmann::json& doc, const std::string& file);
SimScene ReadSimSceneFile(const std::filesystem::path& path);
void WriteSimSceneFile(const std::filesystem::path& path, const SimScene& scene);

}  // namespace footscan
