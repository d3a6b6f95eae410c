// The sequence `footscan view` plays, loaded from its inputs (viewer/viewer_inputs.h): the
// frame list and everything small (times, statuses, measurements, residuals, the rig) at
// construction, the meshes of a frame when it is asked for. The two answers of the viewer's API
// (docs/viewer.md):
//   SequenceJson()  /api/sequence   frames, times, measurements, rig cameras and glass plate
//   Frame(i)        /api/frame/i    scan mesh, fitted surface with contact per vertex, the true
//                                   mesh with contact and deformation magnitude (simulated)
// Thread-safe after construction (the server answers requests on several threads): every
// member is read-only and Frame() reads its files itself.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "core/types.h"
#include "fitting/subdivision.h"
#include "sim/ground_truth.h"
#include "viewer/frame_payload.h"
#include "viewer/truth_deformation.h"
#include "viewer/viewer_inputs.h"

namespace footscan {

inline constexpr std::string_view kViewerSequenceFormat = "footscan-viewer-sequence";
inline constexpr int kViewerSequenceVersion = 1;

// One frame of the sequence: a frameset with a scan, a fit or both.
struct ViewerFrame {
  frameset_id_t frameset = 0;
  double time_s = 0.0;                   // since the first frameset of the session
  std::string recon_status = "missing";  // "ok", "failed" or "missing"
  std::string recon_error;
  std::filesystem::path scan_mesh;       // "" when there is no scan
  std::string fit_status = "missing";    // "ok", "failed" or "missing"
  nlohmann::json fit_record;             // the fit frame record (null when missing)
  std::filesystem::path fit_surface_mesh;  // the fitted surface ("" when none)
  std::filesystem::path fit_model_mesh;    // the model mesh ("" when none)
  int truth_index = -1;                  // into the truth's framesets, -1 = none
};

class ViewerSequence {
 public:
  // Reads the inputs' index files (recon records, fit.json and records, the rig, the truth);
  // throws what their readers throw (ParseError naming the file and field), NotFound when no
  // frame has a scan or a fit.
  explicit ViewerSequence(const ViewerInputs& inputs);
  ~ViewerSequence();

  size_t num_frames() const { return frames_.size(); }
  const std::vector<ViewerFrame>& frames() const { return frames_; }
  const ViewerInputs& inputs() const { return inputs_; }
  bool has_deformation() const { return deformation_ != nullptr; }
  const std::string& deformation_note() const { return deformation_note_; }

  const nlohmann::json& SequenceJson() const { return sequence_json_; }
  // The meshes of frame `index` (position in frames()). Throws NotFound for an index out of
  // range, IoError / ParseError for an unreadable mesh.
  FramePayload Frame(size_t index) const;

 private:
  void LoadRecon();
  void LoadFit();
  void LoadTruth();
  void BuildSequenceJson();
  void AddScan(const ViewerFrame& frame, FramePayload& payload) const;
  void AddFit(const ViewerFrame& frame, FramePayload& payload) const;
  void AddTruth(const ViewerFrame& frame, FramePayload& payload) const;

  ViewerInputs inputs_;
  std::vector<ViewerFrame> frames_;
  nlohmann::json fit_summary_;           // fit.json without its frame list (null: no fit)
  std::optional<Rig> rig_;
  std::optional<GroundTruth> truth_;
  std::unique_ptr<TruthDeformation> deformation_;
  std::string deformation_note_;         // why there is no deformation colouring
  std::shared_ptr<const SubdivisionMap> contact_map_;  // model contact -> surface vertices
  nlohmann::json sequence_json_;
};

}  // namespace footscan
