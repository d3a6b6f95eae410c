// Fuzz target: simulation scene files (sim/sim_scene_file.h, docs/simulation.md), parsed from
// JSON text as ReadSimSceneFile does. Bad input is a ParseError or InvalidArgument (both
// footscan::Error); anything else escaping is a finding. A scene that parses must pass its
// Check() and parse again from its ToJson() to the same document.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "core/error.h"
#include "fuzz/fuzz_util.h"
#include "sim/sim_scene_file.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)fuzz::ScratchDir();  // silences logging
  const nlohmann::json doc =
      nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  SimScene scene;
  try {
    scene = ParseSimScene(doc, "scene.json");
  } catch (const Error&) {
    return 0;
  }
  try {
    scene.Check();
    const nlohmann::json written = scene.ToJson();
    const nlohmann::json again = ParseSimScene(written, "scene.json").ToJson();
    if (again != written) {
      std::fprintf(stderr, "a scene does not parse back to itself:\n%s\n%s\n",
                   written.dump().c_str(), again.dump().c_str());
      std::abort();
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "a scene that parsed fails its check or round trip: %s\n", e.what());
    std::abort();
  }
  return 0;
}
