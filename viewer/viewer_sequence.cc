#include "viewer/viewer_sequence.h"

#include <fmt/format.h>

#include <algorithm>
#include <map>

#include "calib/rig_io.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "core/mesh_io.h"
#include "fitting/fit_sequence.h"
#include "recon/reconstruct_session.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

std::string PathString(const fs::path& path) { return path.empty() ? "" : path.string(); }

// Positions (float32, metres) and triangles of a mesh file.
void AddMesh(const std::string& prefix, const VertexMatrix& vertices, const FaceMatrix& faces,
             FramePayload& payload) {
  std::vector<float> positions(static_cast<size_t>(vertices.size()));
  for (Eigen::Index i = 0; i < vertices.size(); ++i) {
    positions[static_cast<size_t>(i)] = static_cast<float>(vertices.data()[i]);
  }
  std::vector<uint32_t> triangles(faces.data(), faces.data() + faces.size());
  payload.buffers.push_back({prefix + ".positions", 3, std::move(positions)});
  payload.buffers.push_back({prefix + ".triangles", 3, std::move(triangles)});
  payload.header[prefix] = {{"vertices", vertices.rows()}, {"faces", faces.rows()}};
}

std::vector<float> ToFloats(const Eigen::VectorXd& values) {
  std::vector<float> out(static_cast<size_t>(values.size()));
  for (Eigen::Index i = 0; i < values.size(); ++i) out[static_cast<size_t>(i)] =
      static_cast<float>(values[i]);
  return out;
}

}  // namespace

ViewerSequence::ViewerSequence(const ViewerInputs& inputs) : inputs_(inputs) {
  inputs_.Check();
  if (!inputs_.recon_dir.empty()) LoadRecon();
  if (!inputs_.fit_dir.empty()) LoadFit();
  if (!inputs_.rig_file.empty()) rig_ = ReadRigFile(inputs_.rig_file);
  if (!inputs_.truth_dir.empty()) LoadTruth();
  if (frames_.empty()) {
    throw NotFound("found no frame with a scan or a fit in\n" + inputs_.Describe());
  }
  BuildSequenceJson();
}

ViewerSequence::~ViewerSequence() = default;

void ViewerSequence::LoadRecon() {
  for (const ReconFrameRecord& record : ReadReconFrameRecords(inputs_.recon_dir)) {
    ViewerFrame frame;
    frame.frameset = record.frameset;
    frame.time_s = record.time_s;
    frame.recon_status = record.status == ReconFrameStatus::kOk ? "ok" : "failed";
    frame.recon_error = record.error;
    if (record.status == ReconFrameStatus::kOk && !record.mesh_file.empty()) {
      frame.scan_mesh = inputs_.recon_dir / "frames" / record.mesh_file;
    }
    frames_.push_back(std::move(frame));
  }
}

void ViewerSequence::LoadFit() {
  const fs::path file = inputs_.fit_dir / "fit.json";
  nlohmann::json fit = ReadJsonFile(file);
  JsonReader root(fit, file.string());
  if (root.Get<std::string>("format") != kFitFormat) root.Fail("format", "expected footscan-fit");
  std::map<frameset_id_t, size_t> by_frameset;
  for (size_t i = 0; i < frames_.size(); ++i) by_frameset[frames_[i].frameset] = i;
  for (const JsonReader& entry : root.Array("frames")) {
    const auto id = entry.Get<frameset_id_t>("frameset");
    const fs::path record_file = inputs_.fit_dir / entry.Get<std::string>("file");
    nlohmann::json record = ReadJsonFile(record_file);
    const FrameFitRecord parsed = FrameFitRecord::FromJson(record, record_file.string());
    auto [it, added] = by_frameset.try_emplace(id, frames_.size());
    if (added) {
      frames_.emplace_back();
      frames_.back().frameset = id;
    }
    ViewerFrame& frame = frames_[it->second];
    frame.fit_status = parsed.ok ? "ok" : "failed";
    if (parsed.ok) {
      const std::string stem = FrameFileStem(id);
      frame.fit_model_mesh = inputs_.fit_dir / "frames" / (stem + ".ply");
      frame.fit_surface_mesh = inputs_.fit_dir / "frames" / (stem + "-surface.ply");
    }
    frame.fit_record = std::move(record);
  }
  std::sort(frames_.begin(), frames_.end(),
            [](const ViewerFrame& a, const ViewerFrame& b) { return a.frameset < b.frameset; });
  fit.erase("frames");
  fit_summary_ = std::move(fit);
  // The surface is `surface_levels` Loop rounds of the model mesh: its contact is the same
  // linear map of the model's contact vector (fitting/subdivision.h).
  const int levels = fit_summary_.value("surface_levels", -1);
  for (const ViewerFrame& frame : frames_) {
    if (frame.fit_model_mesh.empty() || levels < 0 || levels > 4) continue;
    const TriMesh model = ReadMesh(frame.fit_model_mesh);
    contact_map_ = std::make_shared<SubdivisionMap>(BuildLoopSubdivision(
        MeshFaces(model), static_cast<int>(model.n_vertices()), levels));
    break;
  }
}

void ViewerSequence::LoadTruth() {
  truth_ = ReadGroundTruth(inputs_.truth_dir);
  std::map<frameset_id_t, int> index;
  for (size_t i = 0; i < truth_->framesets.size(); ++i) {
    index[truth_->framesets[i].frameset] = static_cast<int>(i);
  }
  for (ViewerFrame& frame : frames_) {
    const auto it = index.find(frame.frameset);
    if (it == index.end()) continue;
    frame.truth_index = it->second;
    if (frame.recon_status == "missing") frame.time_s = truth_->framesets[it->second].time_s;
  }
  try {
    deformation_ = std::make_unique<TruthDeformation>(truth_->subject);
  } catch (const Error& e) {
    deformation_note_ = e.what();
    FOOTSCAN_LOG_WARN("viewer", "no deformation colouring: {}", deformation_note_);
  }
}

void ViewerSequence::BuildSequenceJson() {
  nlohmann::json frames = nlohmann::json::array();
  for (size_t i = 0; i < frames_.size(); ++i) {
    const ViewerFrame& f = frames_[i];
    nlohmann::json entry = {{"index", i}, {"frameset", f.frameset}, {"time_s", f.time_s},
                            {"recon_status", f.recon_status}, {"fit_status", f.fit_status},
                            {"has_scan", !f.scan_mesh.empty()},
                            {"has_fit", !f.fit_surface_mesh.empty()},
                            {"has_truth", f.truth_index >= 0}};
    if (!f.recon_error.empty()) entry["recon_error"] = f.recon_error;
    const nlohmann::json& record = f.fit_record;
    if (record.is_object()) {
      entry["measurements"] = record.value("measurements", nlohmann::json());
      entry["residuals"] = record.value("residuals", nlohmann::json());
      entry["scan_contact_vertices"] = record.value("scan_contact_vertices", 0);
      int contact = 0;
      for (const auto& c : record.value("contact", nlohmann::json::array())) contact += c.get<int>();
      entry["contact_vertices"] = contact;
      if (record.contains("error")) entry["fit_error"] = record["error"];
    }
    if (f.truth_index >= 0) {
      const TruthFrameset& t = truth_->framesets[static_cast<size_t>(f.truth_index)];
      entry["truth"] = {{"load_fraction", t.load_fraction}, {"com_fraction", t.com_fraction}};
    }
    frames.push_back(std::move(entry));
  }
  sequence_json_ = {
      {"format", kViewerSequenceFormat}, {"version", kViewerSequenceVersion},
      {"inputs", {{"recon", PathString(inputs_.recon_dir)}, {"fit", PathString(inputs_.fit_dir)},
                  {"rig", PathString(inputs_.rig_file)}, {"truth", PathString(inputs_.truth_dir)}}},
      {"num_frames", frames_.size()},
      {"frame_rate_hz", rig_ ? rig_->trigger.frame_rate_hz : 60.0},
      {"frames", std::move(frames)},
      {"fit", fit_summary_},
      {"rig", rig_ ? RigToJson(*rig_) : nlohmann::json()},
      {"has_deformation", deformation_ != nullptr},
      {"deformation_note", deformation_note_}};
}

FramePayload ViewerSequence::Frame(size_t index) const {
  if (index >= frames_.size()) {
    throw NotFound(fmt::format("frame {} does not exist: the sequence has frames 0 to {}", index,
                               frames_.size() - 1));
  }
  const ViewerFrame& frame = frames_[index];
  FramePayload payload;
  payload.header = {{"index", index}, {"frameset", frame.frameset}, {"time_s", frame.time_s}};
  if (!frame.scan_mesh.empty()) AddScan(frame, payload);
  if (!frame.fit_surface_mesh.empty()) AddFit(frame, payload);
  if (frame.truth_index >= 0) AddTruth(frame, payload);
  return payload;
}

void ViewerSequence::AddScan(const ViewerFrame& frame, FramePayload& payload) const {
  const TriMesh scan = ReadMesh(frame.scan_mesh);
  AddMesh("scan", MeshVertices(scan), MeshFaces(scan), payload);
}

void ViewerSequence::AddFit(const ViewerFrame& frame, FramePayload& payload) const {
  const TriMesh surface = ReadMesh(frame.fit_surface_mesh);
  AddMesh("fit", MeshVertices(surface), MeshFaces(surface), payload);
  Eigen::VectorXd contact = Eigen::VectorXd::Zero(0);
  const auto& labels = frame.fit_record.value("contact", nlohmann::json::array());
  Eigen::VectorXd coarse(static_cast<Eigen::Index>(labels.size()));
  for (size_t i = 0; i < labels.size(); ++i) coarse[static_cast<Eigen::Index>(i)] = labels[i].get<double>();
  const auto rows = static_cast<Eigen::Index>(surface.n_vertices());
  if (contact_map_ && contact_map_->num_coarse_vertices == coarse.size() &&
      contact_map_->num_fine_vertices() == rows) {
    contact = contact_map_->fine_from_coarse * coarse;  // smooth weights in [0, 1]
  } else if (coarse.size() == rows) {
    contact = coarse;
  }
  if (contact.size() == rows) {
    payload.buffers.push_back({"fit.contact", 1, ToFloats(contact)});
  }
}

void ViewerSequence::AddTruth(const ViewerFrame& frame, FramePayload& payload) const {
  const TruthFrameset& t = truth_->framesets[static_cast<size_t>(frame.truth_index)];
  AddMesh("truth", t.fine_vertices, t.fine_faces, payload);
  payload.buffers.push_back({"truth.contact", 1, t.fine_contact});
  if (deformation_) {
    const Eigen::VectorXd magnitude = deformation_->Magnitude(t);
    payload.buffers.push_back({"truth.deformation", 1, ToFloats(magnitude)});
    payload.header["truth"]["max_deformation_m"] = magnitude.size() ? magnitude.maxCoeff() : 0.0;
  }
}

}  // namespace footscan
