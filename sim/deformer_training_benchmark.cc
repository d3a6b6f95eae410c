// The deformation network on the default simulated training set (sim/deformer_experiment.h):
// time to build the data set (simulate, fit linearly, register) and to train on it, with the
// threads given (default 2), then the test accuracy. Run:
//   build/<dir>/bench/deformer_training_benchmark [--threads=2] [--network=deformer.npz]
//       [--heatmap=docs/images/deformer-heatmap-rocking.png] [--json=experiment.json] [--small]
// --small runs DeformerExperimentOptions::Small() (the sim/deformer_experiment_test set).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>

#include "core/image.h"
#include "core/parallel.h"
#include "sim/deformer_experiment.h"

namespace footscan {
namespace {

std::string g_network, g_heatmap, g_json;
bool g_small = false;

void BM_DeformerDefaultExperiment(benchmark::State& state) {
  const DeformerExperimentOptions options =
      g_small ? DeformerExperimentOptions::Small() : DeformerExperimentOptions::Default();
  for (auto _ : state) {
    const DeformerExperimentResult result = RunDeformerExperiment(options, true);
    state.counters["samples"] = result.dataset.num_samples;
    state.counters["dataset_s"] = result.dataset.seconds;
    state.counters["train_s"] = result.training.seconds;
    state.counters["epochs"] = result.training.epochs_run;
    state.counters["val_rms_mm"] = result.training.best_validation_rms_m * 1e3;
    state.counters["test_s"] = result.evaluation.seconds;
    state.counters["mean_mm"] = result.evaluation.deformer.mean_error_m * 1e3;
    state.counters["linear_mean_mm"] = result.evaluation.linear.mean_error_m * 1e3;
    state.counters["contact_mm"] = result.evaluation.deformer.contact_mean_error_m * 1e3;
    state.counters["linear_contact_mm"] = result.evaluation.linear.contact_mean_error_m * 1e3;
    state.counters["reduction"] = result.evaluation.contact_error_reduction;
    state.counters["no_contact_inc_mm"] = result.evaluation.no_contact_max_increase_m * 1e3;
    std::cout << result.training.BriefReport() << "\n" << result.evaluation.Table();
    if (!g_network.empty()) result.network->Save(g_network);
    if (!g_heatmap.empty() && !result.evaluation.panels.empty()) {
      std::vector<HeatmapPanel> panels;
      const auto& all = result.evaluation.panels;
      const size_t k = std::min<size_t>(6, all.size());
      for (size_t j = 0; j < k; ++j) panels.push_back(all[k == 1 ? 0 : j * (all.size() - 1) / (k - 1)]);
      DeformationHeatmapOptions heat;
      heat.pixels_per_mm = 1.5;
      WriteImage(g_heatmap, MakeDeformationHeatmapRow(panels, MakeSubject().subdivision->fine_faces, heat));
    }
    if (!g_json.empty()) std::ofstream(g_json) << result.ToJson().dump(2) << "\n";
  }
}
BENCHMARK(BM_DeformerDefaultExperiment)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace
}  // namespace footscan

int main(int argc, char** argv) {
  int threads = 2;
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const char* key) { return arg.substr(std::strlen(key)); };
    if (arg.rfind("--threads=", 0) == 0) {
      threads = std::stoi(value("--threads="));
    } else if (arg.rfind("--network=", 0) == 0) {
      footscan::g_network = value("--network=");
    } else if (arg.rfind("--heatmap=", 0) == 0) {
      footscan::g_heatmap = value("--heatmap=");
    } else if (arg == "--small") {
      footscan::g_small = true;
    } else if (arg.rfind("--json=", 0) == 0) {
      footscan::g_json = value("--json=");
    } else {
      rest.push_back(argv[i]);
    }
  }
  footscan::SetNumThreads(threads);
  int count = static_cast<int>(rest.size());
  benchmark::Initialize(&count, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
