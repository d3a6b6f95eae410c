// calib_benchmark: the whole lab-rig calibration (12 cameras, 4 of them under the glass) from
// synthetic corner observations with 0.2 px noise: per-camera initialisation, view graph and
// the refractive bundle adjustment, for 50 and 200 board poses (issue 7: 200 poses <= 60 s on
// 2 cores). Covariance is timed separately. The scene is MakeSyntheticCalibration's: a quarter
// of the poses held under the glass (seen through it from above), 0.2 px noise per axis. CPU
// time is the process's (all solver threads), so that a loaded machine can be read too.
#include <benchmark/benchmark.h>

#include "calib/calibrate.h"
#include "calib/calibrate_synthetic.h"
#include "calib/example_rigs.h"

namespace footscan {
namespace {

void BM_CalibrateLabRig(benchmark::State& state) {
  SyntheticCalibrationOptions scene_options;
  scene_options.num_poses = static_cast<int>(state.range(0));
  const SyntheticCalibration scene =
      MakeSyntheticCalibration(MakeExampleLabRig(), LabCalibrationBoard(), scene_options);
  CalibrateOptions options;
  options.bundle.num_threads = 2;
  options.bundle.compute_covariance = state.range(1) != 0;
  double rms = 0.0;
  for (auto _ : state) {
    const CalibrationResult result = CalibrateRig(scene.data, options);
    rms = result.bundle.summary.final_rms_px;
    state.counters["observations"] = result.bundle.summary.num_observations;
    state.counters["iterations"] = result.bundle.summary.num_iterations;
  }
  state.counters["rms_px"] = rms;
}
BENCHMARK(BM_CalibrateLabRig)
    ->Args({50, 0})
    ->Args({200, 0})
    ->Args({200, 1})
    ->Unit(benchmark::kSecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
}  // namespace footscan

BENCHMARK_MAIN();
