// What a scene file (sim/sim_scene_file.h) looks like frameset by frameset: the rig it is
// seen by (the lab layout with the file's overrides, only the chosen cameras), and, for
// frameset k, the rendered images (sim/render.h) and the frameset's ground truth. Shared by
// `footscan sim record` (sim/sim_record.h) and `footscan sim serve` (sim/sim_serve.h), and by
// the tests that compare their output with a direct render.
//
//  - kind foot: the subject in its motion at t_k = start_s + k / frame_rate, pressed onto the
//    glass (SimulateFootFrame), speckle projectors on.
//  - kind calibration: pose k of MakeCalibScene (moving board poses first, then the
//    double-sided board lying on the glass), a slab textured with the board's printed faces
//    (calib/board.h RenderBoardTexture), projectors off, the room lit.
// Render options take frame_index = k, so every frameset gets fresh noise and a direct
// RenderFrameset(MakeScene(k), rig(), RenderOptionsFor(k)) gives the same bytes.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "calib/board.h"
#include "sim/ground_truth.h"
#include "sim/render.h"
#include "sim/sim_scene_file.h"

namespace footscan {

// A board as a scene mesh: a slab covering pattern and margin, board frame z in [0, t]
// (t = the board's thickness, 1 mm for a single-sided board), the front texture on z = 0 and
// the back texture on z = t, paper albedo 0.05 (black) .. 0.85 (white). Not foreground.
struct BoardFaceTextures {
  BoardDefinition board;
  std::shared_ptr<const BoardTexture> front, back;  // back: null for a single-sided board
};
BoardFaceTextures MakeBoardFaceTextures(const BoardDefinition& board, int pixels_per_square = 120);
SceneMesh MakeBoardSceneMesh(const BoardFaceTextures& textures, const Rigid3d& world_from_board);

// A simulated foot frame as a scene mesh: the deformed fine mesh (world) with its shank welded
// on at the leg cut when it has one (one closed surface), skin albedo 0.6.
SceneMesh MakeFootSceneMesh(const Subject& subject, const FootFrame& foot);

class SimSceneRenderer {
 public:
  // Builds the rig, the subject or the board poses; throws InvalidArgument / NotFound (an
  // unknown camera id) / NumericalError (a camera that sees no board pose).
  explicit SimSceneRenderer(SimScene scene);
  ~SimSceneRenderer();

  const SimScene& scene() const { return scene_; }
  const Rig& rig() const { return rig_; }  // only the scene's cameras
  int num_framesets() const { return num_framesets_; }
  double TimeOf(int frameset) const;  // seconds: start_s + k / rate (calibration: k / rate)

  // The scene of frameset k (meshes, projectors, light) and its render options.
  Scene MakeScene(int frameset, std::optional<TruthFrameset>* truth = nullptr) const;
  RenderOptions RenderOptionsFor(int frameset) const;
  // Renders frameset k (all threads) and, if `truth` is given, its foot ground truth (kind
  // foot; left empty for calibration scenes).
  FramesetRender Render(int frameset, std::optional<TruthFrameset>* truth = nullptr) const;

  // The ground truth without the per-frameset part: rig, subject or board poses and
  // sightings of the scene's framesets and cameras.
  GroundTruth TruthHeader() const;

 private:
  SimScene scene_;
  Rig rig_;
  std::vector<Projector> projectors_;
  int num_framesets_ = 0;
  std::optional<Subject> subject_;
  std::optional<CalibScene> calib_;
  std::vector<BoardFaceTextures> boards_;  // per board of calib_
};

}  // namespace footscan
