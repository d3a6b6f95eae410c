// Fuzz target: one .npy image (fitting/npz.h ParseNpy), from memory. An array that parses is
// converted, and must serialize and parse back to the same dtype, shape and bytes.
#include <cstdint>
#include <cstdlib>
#include <span>

#include "core/error.h"
#include "fitting/npz.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)fuzz::ScratchDir();  // silences logging
  NpyArray array;
  try {
    array = ParseNpy(std::span<const uint8_t>(data, size), "fuzz.npz", "x");
  } catch (const Error&) {
    return 0;
  }
  (void)array.ToDoubles();
  try {
    (void)array.ToInt64s();
  } catch (const InvalidArgument&) {
  }
  (void)array.ShapeString();
  const std::vector<uint8_t> bytes = SerializeNpy(array);
  NpyArray again = ParseNpy(bytes, "again.npy", "x");
  if (again.dtype != array.dtype || again.shape != array.shape || again.data != array.data) {
    std::abort();
  }
  return 0;
}
