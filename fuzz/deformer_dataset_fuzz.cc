// Fuzz target: deformer training datasets (.npz, fitting/deformer_training.h
// ReadDeformerDataset, docs/deformer-network.md). Bad input is a ParseError (a footscan::Error);
// a dataset that reads must pass its own Check() and write and read back equal.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "core/error.h"
#include "fitting/deformer_training.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = fuzz::WriteInput(data, size, "train.npz");
  DeformerDataset dataset;
  try {
    dataset = ReadDeformerDataset(path.string());
  } catch (const Error&) {
    return 0;
  }
  try {
    dataset.Check();
    const std::filesystem::path copy = fuzz::ScratchDir() / "train-copy.npz";
    WriteDeformerDataset(copy.string(), dataset);
    const DeformerDataset again = ReadDeformerDataset(copy.string());
    if (!(again.layout == dataset.layout) || again.inputs != dataset.inputs ||
        again.targets != dataset.targets || again.groups != dataset.groups ||
        again.group_names != dataset.group_names) {
      std::fprintf(stderr, "a dataset does not write and read back equal\n");
      std::abort();
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "a dataset that was read fails its check or round trip: %s\n", e.what());
    std::abort();
  }
  return 0;
}
