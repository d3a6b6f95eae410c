// Fuzz target: rig files (calib/rig_io.h), parsed from JSON text. Readers throw ParseError
// (a footscan::Error) for bad input; anything else escaping is a finding. A rig that parses
// must write and read back.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdlib>

#include "calib/rig_io.h"
#include "core/error.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)fuzz::ScratchDir();  // silences logging
  nlohmann::json doc = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  Rig rig;
  try {
    rig = RigFromJson(doc, "rig.json");
  } catch (const Error&) {
    return 0;
  }
  try {
    (void)RigFromJson(RigToJson(rig), "rig.json");
  } catch (const Error& e) {
    fprintf(stderr, "a rig that was read does not write and read back: %s\n", e.what());
    std::abort();
  }
  return 0;
}
