// Fuzz target: the capture configuration (capture/capture_config.h), parsed from JSON text.
// A configuration that parses must parse again from its own ToJson() (what the recorder
// writes into the session as capture.json).
#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdlib>

#include "capture/capture_config.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path& base = fuzz::ScratchDir();
  nlohmann::json doc = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  Expected<CaptureConfig> config = ParseCaptureConfig(doc, "capture.json", base);
  if (!config) return 0;
  Expected<CaptureConfig> again = ParseCaptureConfig(config->ToJson(), "capture.json", base);
  if (!again) {
    fprintf(stderr, "ToJson() not readable: %s\n", again.status().ToString().c_str());
    std::abort();
  }
  return 0;
}
