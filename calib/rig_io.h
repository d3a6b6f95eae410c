// The rig file: a versioned JSON description of a Rig (docs/formats.md).
//
//   {"format": "footscan-rig", "version": 1, "name": "lab",
//    "trigger": {"name": "trigger", "frame_rate_hz": 60},
//    "plate": {"normal": [0, 0, 1], "offset_m": 0, "thickness_m": 0.012,
//              "refractive_index": 1.52, "size_m": [0.45, 0.3]},
//    "cameras": [{"id": 1, "name": "above-0-a", "role": "above", "pod": "above-0",
//                 "image_size": [1280, 1024], "model": "pinhole_brown_conrady",
//                 "intrinsics": {"fx": 1700, "fy": 1700, "cx": 639.5, "cy": 511.5,
//                                "k1": 0, "k2": 0, "p1": 0, "p2": 0, "k3": 0},
//                 "cam_from_world": {"rotation_xyzw": [0, 0, 0, 1], "translation_m": [0, 0, 0]}}]}
//
// Reading validates everything (Rig::FindProblem) and throws ParseError naming the file, the
// JSON path of the bad field and what was expected. Doubles are written with round-trip
// precision, so save -> load gives back the same rig bit for bit.
#pragma once

#include "calib/rig.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace footscan {

inline constexpr std::string_view kRigFormat = "footscan-rig";
inline constexpr int kRigFormatVersion = 1;

// Parses and validates a rig; `file` is used in error messages.
Rig RigFromJson(const nlohmann::json& json, const std::string& file);
// Serialises a rig (Check()s it first: an invalid rig is never written).
nlohmann::json RigToJson(const Rig& rig);

// Reads a rig file (IoError if unreadable, ParseError if malformed or invalid).
Rig ReadRigFile(const std::filesystem::path& path);
// Writes a rig file atomically.
void WriteRigFile(const std::filesystem::path& path, const Rig& rig);

}  // namespace footscan
