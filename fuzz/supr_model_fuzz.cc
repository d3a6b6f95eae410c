// Fuzz target: SUPR-format model files (fitting/supr_io.h LoadSuprModel). A model that loads
// must pass ValidateSuprModel (the loader promises a consistent model).
#include <cstdint>
#include <cstdlib>

#include "core/error.h"
#include "fitting/supr_io.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = fuzz::WriteInput(data, size, "model.npz");
  SuprModel model;
  try {
    model = LoadSuprModel(path);
  } catch (const Error&) {
    return 0;
  }
  try {
    ValidateSuprModel(model, "loaded model");
  } catch (const Error& e) {
    fprintf(stderr, "LoadSuprModel returned an invalid model: %s\n", e.what());
    std::abort();
  }
  return 0;
}
