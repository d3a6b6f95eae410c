// The body of the mesh fuzz targets (mesh_ply_fuzz, mesh_obj_fuzz, mesh_stl_fuzz): one target
// per format, so each has its own corpus, all reading through core/mesh_io.h ReadMesh (and
// OpenMesh's reader behind it). A mesh that reads is summarised (ComputeMeshStats walks every
// vertex and face).
#pragma once

#include <OpenMesh/Core/System/omstream.hh>

#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "core/mesh_io.h"
#include "fuzz/fuzz_util.h"

namespace footscan::fuzz {

// OpenMesh's readers report to its own streams; keep the fuzzer's output readable.
inline void SilenceOpenMesh() {
  omerr().disable();
  omlog().disable();
  omout().disable();
}

// `file_name` carries the extension ReadMesh dispatches on ("mesh.ply").
inline int FuzzMeshFile(const uint8_t* data, size_t size, const char* file_name) {
  const std::filesystem::path path = WriteInput(data, size, file_name);
  try {
    const TriMesh mesh = ReadMesh(path);
    (void)ComputeMeshStats(mesh);
  } catch (const Error&) {
  }
  return 0;
}

}  // namespace footscan::fuzz
