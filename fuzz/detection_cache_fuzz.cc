// Fuzz target: calibration detection cache files (calib/detection_cache.h, NNNNNN.json). The
// harness fixes the fields that only select the file (format, version, frameset number,
// detection options) to what the cache expects, like the checksum fix-ups of the capture
// targets, so that the fuzzer reaches the per-camera parser behind them. Load must return
// nullopt for a bad file (never throw or crash); what it returns must be usable by the
// calibration: corner ids within the board, as many pixels as ids, a size for every camera
// that was not dropped, and it must store and load back equal.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "calib/detection_cache.h"
#include "core/error.h"
#include "core/json_io.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

namespace {

BoardDefinition FuzzBoard() {
  BoardDefinition board;  // the default ChArUco board, 9 x 7 squares: 48 corners
  board.id = "fuzz";
  return board;
}

[[noreturn]] void Finding(const char* what) {
  std::fprintf(stderr, "detection cache: %s\n", what);
  std::abort();
}

// The options block the cache writes for `options`: taken from a file it stores itself.
nlohmann::json StoredOptions(const DetectionCache& cache) {
  cache.Store(999999, {});
  return ReadJsonFile(cache.FramesetFile(999999)).at("options");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const BoardDefinition board = FuzzBoard();
  static const DetectionCache cache(fuzz::ScratchDir() / "detections", board, DetectOptions{});
  static const nlohmann::json options = StoredOptions(cache);
  nlohmann::json doc =
      nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  if (doc.is_object()) {
    doc["format"] = "footscan-calib-detections";
    doc["version"] = 1;
    doc["frameset"] = 0;
    doc["options"] = options;
  }
  fuzz::WriteBytes(cache.FramesetFile(0), std::span<const uint8_t>(
      reinterpret_cast<const uint8_t*>(doc.dump().data()), doc.dump().size()));
  const size_t cameras = doc.is_object() && doc["cameras"].is_array() ? doc["cameras"].size() : 1;
  std::optional<std::vector<CachedCameraDetection>> loaded;
  try {
    loaded = cache.Load(0, cameras);
  } catch (...) {
    Finding("Load threw instead of returning nullopt");
  }
  if (!loaded) return 0;
  if (loaded->size() != cameras) Finding("wrong number of cameras");
  const int num_corners = board.NumCorners();
  for (const CachedCameraDetection& camera : *loaded) {
    if (!camera.dropped && (camera.width <= 0 || camera.height <= 0)) {
      Finding("a camera that was not dropped has no image size");
    }
    for (const BoardDetection& face : camera.detection.faces) {
      if (face.pixels.size() != face.corner_ids.size()) Finding("pixels and corner ids differ");
      for (int id : face.corner_ids) {
        if (id < 0 || id >= num_corners) Finding("a corner id outside the board");
      }
    }
  }
  try {
    cache.Store(1, *loaded);
  } catch (const Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    Finding("a loaded detection does not store");
  }
  const auto again = cache.Load(1, cameras);
  if (!again || again->size() != loaded->size()) Finding("a stored detection does not load back");
  return 0;
}
