// Mesh files: PLY (binary little-endian or ASCII), OBJ and STL (binary), chosen by extension,
// in metres, through OpenMesh's readers and writers. Vertex colours and normals are written
// where the format has them. Errors name the file and say what went wrong.
#pragma once

#include <filesystem>

#include "core/mesh.h"

namespace footscan {

struct MeshWriteOptions {
  bool binary = true;          // PLY and STL: binary (default) or ASCII
  bool vertex_normals = true;  // write vertex normals where the format supports them
  bool vertex_colors = false;  // write vertex colours (PLY, OBJ)
};

// Reads .ply, .obj or .stl. Throws IoError when the file cannot be opened and ParseError when
// it is not a valid mesh of its format.
TriMesh ReadMesh(const std::filesystem::path& path);

// Writes atomically (temporary beside the target, then rename).
void WriteMesh(const std::filesystem::path& path, const TriMesh& mesh,
               const MeshWriteOptions& options = {});

}  // namespace footscan
