// Fuzz target: .stl mesh files (core/mesh_io.h ReadMesh, OpenMesh's reader behind it). A
// mesh that reads is summarised (ComputeMeshStats walks every vertex and face).
#include <OpenMesh/Core/System/omstream.hh>

#include <cstdint>

#include "core/error.h"
#include "core/mesh_io.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

// OpenMesh's readers report to its own streams; keep the fuzzer's output readable.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  omerr().disable();
  omlog().disable();
  omout().disable();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = fuzz::WriteInput(data, size, "mesh.stl");
  try {
    const TriMesh mesh = ReadMesh(path);
    (void)ComputeMeshStats(mesh);
  } catch (const Error&) {
  }
  return 0;
}
