// Checks of a mesh file's structure and declared sizes before OpenMesh reads it. OpenMesh 9's
// PLY reader loops forever on a malformed "element" line and sizes its arrays from the
// header's counts, so ReadMesh (core/mesh_io.h) validates the header first: every line of a
// known kind, counts that are plain integers, and records that fit in the bytes the file has.
// Found by fuzz/mesh_ply_fuzz (docs/reliability.md).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace footscan {

// The largest PLY header read (the header of a real mesh is a few hundred bytes).
inline constexpr size_t kMaxPlyHeaderBytes = 64 * 1024;

// Validates the PLY header of `contents` (the file's bytes; `file` names it in errors).
// Throws ParseError naming the file, the line and byte offset, and what was expected.
void CheckPlyHeader(std::string_view contents, const std::string& file);

// Validates an OBJ file the way OpenMesh 9's reader will take it (lines split and numbers
// read as it does): every "v", "vn" and "vc" line starts with three numbers (OpenMesh silently
// skips a "v" line that does not, yet still counts it for face indices: the later indices then
// point past the vertices and set_normal wrote out of bounds), vertex colours are in [0, 1],
// and every face's vertex, texture and normal index is non-zero and refers to an element
// defined before it (negative indices count back from the last). OpenMesh reads index 0 or
// one past the end out of bounds. All found by fuzz/mesh_obj_fuzz (docs/reliability.md).
void CheckObjIndices(std::string_view contents, const std::string& file);

}  // namespace footscan
