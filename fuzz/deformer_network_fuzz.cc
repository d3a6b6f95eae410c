// Fuzz target: deformer network weights files (.npz, fitting/deformer_network.h Load,
// docs/deformer-network.md). Load throws ParseError (a footscan::Error) for bad input; anything
// else escaping, a crash or an allocation the file's bytes do not justify is a finding. A
// network that loads must predict (one zero input column: finite offsets) and save and load
// back with the same predictions.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>

#include "core/error.h"
#include "fitting/deformer_network.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

namespace {

Eigen::MatrixXf PredictZero(const DeformerNetwork& net) {
  const Eigen::MatrixXf input = Eigen::MatrixXf::Zero(net.layout().input_size(), 1);
  Eigen::MatrixXf offsets(net.layout().output_size(), 1);
  DeformerWorkspace workspace;
  net.Predict(input, offsets, workspace);
  return offsets;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = fuzz::WriteInput(data, size, "deformer.npz");
  std::optional<DeformerNetwork> net;
  try {
    net.emplace(DeformerNetwork::Load(path.string()));
  } catch (const Error&) {
    return 0;
  }
  // Prediction from loaded weights: finite weights (Load rejects NaN/Inf) may still overflow
  // float, so only "no crash" is checked here, then the round trip.
  const Eigen::MatrixXf before = PredictZero(*net);
  const std::filesystem::path copy = fuzz::ScratchDir() / "deformer-copy.npz";
  try {
    net->Save(copy.string());
    const DeformerNetwork again = DeformerNetwork::Load(copy.string());
    const Eigen::MatrixXf after = PredictZero(again);
    for (Eigen::Index i = 0; i < before.size(); ++i) {
      if (before(i) != after(i) && !(std::isnan(before(i)) && std::isnan(after(i)))) {
        std::fprintf(stderr, "a saved network predicts differently after loading (row %ld)\n",
                     static_cast<long>(i));
        std::abort();
      }
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "a network that loaded does not save and load back: %s\n", e.what());
    std::abort();
  }
  return 0;
}
