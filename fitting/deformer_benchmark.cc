// Speed of the deformation network (issue 10 targets: inference <= 50 us per frame on one core;
// training on the default simulated set <= 10 minutes on 2 cores).
//   build/<dir>/bench/fitting_deformer_benchmark
// BM_DeformerPredict/N: one Predict call on N frames, single-threaded; "us_per_frame" counter.
// BM_DeformerTrainEpoch/T: one training epoch over 2,000 synthetic samples of the SUPR-Foot
// layout with T threads (default architecture, batch 64); "us_per_sample" counter = the cost
// of one sample in one epoch, which extrapolates to any data set size and epoch count.
#include <benchmark/benchmark.h>

#include <random>

#include "core/parallel.h"
#include "fitting/deformer_synthetic.h"
#include "fitting/deformer_training.h"

namespace footscan {
namespace {

void BM_DeformerPredict(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const DeformerNetwork net(DeformerLayout{}, DeformerArchitecture{}, 1);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  Eigen::MatrixXf inputs(net.layout().input_size(), n);
  for (Eigen::Index i = 0; i < inputs.size(); ++i) inputs.data()[i] = uniform(rng);
  Eigen::MatrixXf offsets(net.layout().output_size(), n);
  DeformerWorkspace workspace;
  net.Predict(inputs, offsets, workspace);
  for (auto _ : state) {
    net.Predict(inputs, offsets, workspace);
    benchmark::DoNotOptimize(offsets.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["us_per_frame"] = benchmark::Counter(
      1e-6 * n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_DeformerPredict)->Arg(1)->Arg(64);  // CPU time of the calling thread

void BM_DeformerTrainEpoch(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  SyntheticDeformerOptions synthetic;
  synthetic.num_groups = 20;
  synthetic.samples_per_group = 100;  // 2,000 samples
  const DeformerDataset data = MakeSyntheticDeformerDataset(synthetic);
  DeformerTrainOptions options;
  options.max_epochs = 1;
  options.validation_fraction = 0.0;
  options.threads = threads;
  for (auto _ : state) {
    DeformerNetwork net(data.layout, DeformerArchitecture{}, 1);
    TrainDeformer(data, options, net);
  }
  state.SetItemsProcessed(state.iterations() * data.num_samples());
  state.counters["us_per_sample"] = benchmark::Counter(
      1e-6 * data.num_samples(),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_DeformerTrainEpoch)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

}  // namespace
}  // namespace footscan

BENCHMARK_MAIN();
