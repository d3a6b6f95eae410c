// The fitted sequence as one glTF 2.0 file (Khronos glTF 2.0 specification): one mesh whose
// base positions are the first fitted frame, one morph target per fitted frame (POSITION
// deltas, frame k - frame 0), and an animation of the morph weights over the frame times
// (weights e_k at t_k, LINEAR between frames so playback blends neighbouring frames). Metres;
// positions stay in footscan's world frame (+z up) and a root node rotates it to glTF's +y up
// (-90 degrees about x: (x, y, z) -> (x, z, -y)). docs/report.md documents the layout, the
// extras and the file names. Written with tinygltf; `.glb` is binary, `.gltf` JSON with the
// buffer embedded (base64).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report/session_data.h"

namespace footscan {

inline constexpr std::string_view kGltfExtrasFormat = "footscan-fit-gltf";
inline constexpr int kGltfExtrasVersion = 1;

struct GltfExportOptions {
  FitMeshKind mesh = FitMeshKind::kSurface;  // the fitted surface (smooth) or the model mesh
  std::string name = "foot";                 // mesh and node name
  void Check() const;                        // throws InvalidArgument (linear surface refused)
};

struct GltfExportSummary {
  std::filesystem::path file;
  int num_frames = 0;           // morph targets (fitted frames)
  int num_vertices = 0;
  int num_triangles = 0;
  std::vector<frameset_id_t> framesets;
  std::vector<double> times_s;  // the animation's keys
  std::vector<frameset_id_t> left_out;  // failed frames (no mesh)
  size_t bytes = 0;
  nlohmann::json ToJson() const;
};

// Writes `file` (.glb or .gltf, atomically) from the ok frames of `fit`; `times_s` has one
// time per fit record (FitFrameTimes), strictly increasing over the ok frames. Throws
// InvalidArgument for another extension, no ok frame, unordered times or frames whose meshes
// differ in topology; IoError / ParseError from reading the meshes.
GltfExportSummary WriteFitGltf(const std::filesystem::path& file, const FitRun& fit,
                               const std::vector<double>& times_s,
                               const GltfExportOptions& options = {});

}  // namespace footscan
