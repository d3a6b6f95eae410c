// Fuzz target: .npz archives (fitting/npz.h NpzReader): open, then read and convert every
// member. libzip parses the archive; the reader must bound what it inflates and allocates.
#include <cstdint>

#include "core/error.h"
#include "fitting/npz.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = fuzz::WriteInput(data, size, "fuzz.npz");
  try {
    NpzReader npz(path);
    for (const std::string& key : npz.keys()) {
      try {
        (void)npz.Read(key).ToDoubles();
      } catch (const Error&) {
      }
    }
  } catch (const Error&) {
  }
  return 0;
}
