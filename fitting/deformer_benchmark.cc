// Speed of the deformation network (issue 10 targets: inference <= 50 us per frame on one core;
// training on the default simulated set <= 10 minutes on 2 cores).
//   build/<dir>/bench/fitting_deformer_benchmark
// BM_DeformerPredict/N: one Predict call on N frames, single-threaded; "us_per_frame" counter.
// BM_DeformerTrainEpoch/T/C: one training epoch over 2,000 synthetic samples of the SUPR-Foot
// layout with T threads and gradient chunks of C columns (default architecture, batch 64).
// "Time" is wall time, "CPU" the process's CPU time (all threads); the "us_per_sample"
// counter is CPU microseconds per sample and epoch, which extrapolates to any data set size
// and epoch count (wall time on an idle machine is about CPU / T).
// BM_DeformerTrainDefault: a whole default training run on the same set (2 threads).
#include "core/parallel.h"
#include "fitting/deformer_synthetic.h"
#include "fitting/deformer_training.h"

#include <benchmark/benchmark.h>

#include <random>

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
  const int chunk_size = static_cast<int>(state.range(1));
  SyntheticDeformerOptions synthetic;
  synthetic.num_groups = 20;
  synthetic.samples_per_group = 100;  // 2,000 samples
  const DeformerDataset data = MakeSyntheticDeformerDataset(synthetic);
  DeformerTrainOptions options;
  options.max_epochs = 1;
  options.validation_fraction = 0.0;
  options.allow_no_validation = true;  // speed of an epoch only
  options.threads = threads;
  options.chunk_size = chunk_size;
  for (auto _ : state) {
    DeformerNetwork net(data.layout, DeformerArchitecture{}, 1);
    TrainDeformer(data, options, net);
  }
  state.SetItemsProcessed(state.iterations() * data.num_samples());
  state.counters["us_per_sample"] =
      benchmark::Counter(1e-6 * data.num_samples(), benchmark::Counter::kIsIterationInvariantRate |
                                                        benchmark::Counter::kInvert);
}
// Args: threads, chunk size (columns per parallel gradient chunk).
BENCHMARK(BM_DeformerTrainEpoch)
    ->Args({1, 16})
    ->Args({2, 16})
    ->Args({1, 32})
    ->Args({2, 32})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime();

// A whole training run with the default options (2 threads, up to 300 epochs, early stopping)
// on the 2,000-sample synthetic set: wall time, epochs and the held-out RMS.
void BM_DeformerTrainDefault(benchmark::State& state) {
  SyntheticDeformerOptions synthetic;
  synthetic.num_groups = 20;
  synthetic.samples_per_group = 100;
  const DeformerDataset data = MakeSyntheticDeformerDataset(synthetic);
  DeformerTrainOptions options;
  options.threads = 2;
  DeformerTrainSummary summary;
  for (auto _ : state) {
    DeformerNetwork net(data.layout, DeformerArchitecture{}, 1);
    summary = TrainDeformer(data, options, net);
  }
  state.counters["epochs"] = summary.epochs_run;
  state.counters["validation_rms_mm"] = 1e3 * summary.best_validation_rms_m;
}
BENCHMARK(BM_DeformerTrainDefault)
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

}  // namespace
}  // namespace footscan

BENCHMARK_MAIN();
