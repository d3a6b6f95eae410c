// Fuzz target: simulation scene files (sim/sim_scene_file.h, docs/simulation.md), parsed from
// JSON text as ReadSimSceneFile does. Bad input is a ParseError or InvalidArgument (both
// footscan::Error); anything else escaping is a finding. A scene that parses must pass its
// Check() and parse again from its ToJson() to the same document (fuzz/json_round_trip.h).
#include <cstdint>

#include "fuzz/json_round_trip.h"
#include "sim/sim_scene_file.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return fuzz::JsonRoundTrip(
      data, size, "scene",
      [](const nlohmann::json& doc) { return ParseSimScene(doc, "scene.json"); },
      [](const SimScene& scene) { scene.Check(); });
}
