// Depth stage of one simulated lab-rig frameset (12 cameras, 6 pods, the renderer's demo foot)
// on 2 threads: the whole stage, the stage times per step (summed over pods, which run in
// parallel), the per-rig setup (rectification maps) and the foreground masks.
//
//   build/<dir>/bench/recon_depth_benchmark
#include <benchmark/benchmark.h>

#include <map>

#include "calib/example_rigs.h"
#include "core/parallel.h"
#include "recon/depth_stage.h"
#include "recon/foreground_mask.h"
#include "sim/render.h"
#include "sim/render_demo_scene.h"

namespace footscan {
namespace {

struct Frameset {
  Rig rig = MakeExampleLabRig();
  FramesetRender render;
  CameraImages images, masks;
  std::map<camera_id_t, ForegroundMask> computed_masks;
};

const Frameset& LabFrameset() {
  static const Frameset* frameset = [] {
    auto* f = new Frameset;
    RenderOptions options;
    options.samples_per_axis = 1;
    f->render = RenderFrameset(MakeRenderDemoScene(f->rig), f->rig, options);
    for (const CameraRender& camera : f->render.cameras) {
      f->images[camera.camera_id] = camera.image.view();
      f->computed_masks[camera.camera_id] = ComputeForegroundMask(camera.image, ImageView());
      f->masks[camera.camera_id] = f->computed_masks[camera.camera_id].mask.view();
    }
    return f;
  }();
  return *frameset;
}

void BM_DepthStage(benchmark::State& state) {
  SetNumThreads(2);
  const Frameset& frameset = LabFrameset();
  const DepthStage stage(frameset.rig, DepthStageOptions{});
  double rectify = 0, range = 0, sgbm = 0, refine = 0, triangulate = 0, consistency = 0;
  size_t samples = 0;
  for (auto _ : state) {
    const DepthStageResult result = stage.Run(frameset.images, frameset.masks);
    for (const PodDepthSummary& pod : result.summary.pods) {
      rectify += pod.rectify_seconds;
      range += pod.range_seconds;
      sgbm += pod.sgbm_seconds;
      refine += pod.refine_seconds;
      triangulate += pod.triangulate_seconds;
    }
    consistency += result.summary.consistency_seconds;
    samples = result.summary.samples;
    benchmark::DoNotOptimize(result);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["samples"] = static_cast<double>(samples);
  state.counters["pods_rectify_s"] = rectify / n;
  state.counters["pods_range_s"] = range / n;
  state.counters["pods_sgbm_s"] = sgbm / n;
  state.counters["pods_refine_s"] = refine / n;
  state.counters["pods_triangulate_s"] = triangulate / n;
  state.counters["consistency_s"] = consistency / n;
}
BENCHMARK(BM_DepthStage)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

void BM_DepthStageSetup(benchmark::State& state) {
  SetNumThreads(2);
  const Rig rig = MakeExampleLabRig();
  for (auto _ : state) {
    const DepthStage stage(rig, DepthStageOptions{});
    benchmark::DoNotOptimize(stage);
  }
}
BENCHMARK(BM_DepthStageSetup)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ForegroundMasks(benchmark::State& state) {
  SetNumThreads(2);
  const Frameset& frameset = LabFrameset();
  for (auto _ : state) {
    ParallelFor(0, frameset.render.cameras.size(), [&](size_t i) {
      benchmark::DoNotOptimize(ComputeForegroundMask(frameset.render.cameras[i].image,
                                                     ImageView()));
    });
  }
}
BENCHMARK(BM_ForegroundMasks)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace footscan

BENCHMARK_MAIN();
