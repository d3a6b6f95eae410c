// Fuzz target: .obj mesh files (fuzz/mesh_fuzz.h).
#include "fuzz/mesh_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  footscan::fuzz::SilenceOpenMesh();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return footscan::fuzz::FuzzMeshFile(data, size, "mesh.obj");
}
