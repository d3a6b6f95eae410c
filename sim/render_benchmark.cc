// Renderer speed: primary rays per second per core, and a full frameset of the lab rig
// (12 cameras, 1280 x 1024) at the default sampling, on the demo foot scene.
//   build/<dir>/bench/render_benchmark [--contact_sheet=docs/images/render-contact-sheet.png]
// With --contact_sheet the binary first renders one frameset and writes its contact sheet;
// with --frames=DIR it writes every camera's image (DIR/<camera>.png) and noise-free signal
// (DIR/<camera>.f32, raw little-endian floats, row-major), to compare renderer versions bit
// for bit (cmp).
#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <cstring>
#include <filesystem>
#include <string>

#include "calib/example_rigs.h"
#include "core/file_util.h"
#include "core/image.h"
#include "core/parallel.h"
#include "sim/render.h"
#include "sim/render_contact_sheet.h"
#include "sim/render_demo_scene.h"

namespace footscan {
namespace {

// CPU seconds used by the whole process (all threads): the shared CI machine's wall clock
// also counts other jobs, so rates are reported per CPU second as well.
double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
         1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

const Rig& LabRig() {
  static const Rig rig = MakeExampleLabRig();
  return rig;
}

const Scene& DemoScene() {
  static const Scene scene = MakeRenderDemoScene(LabRig());
  return scene;
}

// Primary rays only: one sample per pixel, no ground truth, no projectors, one thread; every
// camera of the rig, so the mix of foot, glass and background rays is the frameset's.
void BM_PrimaryRaysOneCore(benchmark::State& state) {
  SetNumThreads(1);
  Scene scene = DemoScene();
  scene.projectors.clear();
  RenderOptions options;
  options.samples_per_axis = 1;
  options.ground_truth = false;
  options.sensor.noise = false;
  size_t rays = 0;
  const double cpu_start = ProcessCpuSeconds();
  for (auto _ : state) {
    const FramesetRender frameset = RenderFrameset(scene, LabRig(), options);
    rays += frameset.summary.primary_rays;
    benchmark::DoNotOptimize(frameset.cameras.data());
  }
  const double cpu = ProcessCpuSeconds() - cpu_start;
  state.counters["primary_rays_per_s"] =
      benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
  state.counters["primary_rays_per_cpu_s"] = static_cast<double>(rays) / cpu;
  SetNumThreads(0);
}
BENCHMARK(BM_PrimaryRaysOneCore)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// The full frameset as the simulator renders it: projectors with shadows, ground truth,
// noise; samples_per_axis from the argument (2 = the default, 4 samples per pixel).
void BM_FramesetTwoCores(benchmark::State& state) {
  SetNumThreads(2);
  RenderOptions options;
  options.samples_per_axis = static_cast<int>(state.range(0));
  size_t primary = 0, shadow = 0;
  const double cpu_start = ProcessCpuSeconds();
  for (auto _ : state) {
    const FramesetRender frameset = RenderFrameset(DemoScene(), LabRig(), options);
    primary += frameset.summary.primary_rays;
    shadow += frameset.summary.shadow_rays;
    benchmark::DoNotOptimize(frameset.cameras.data());
  }
  state.counters["primary_rays_per_s"] =
      benchmark::Counter(static_cast<double>(primary), benchmark::Counter::kIsRate);
  state.counters["shadow_rays_per_s"] =
      benchmark::Counter(static_cast<double>(shadow), benchmark::Counter::kIsRate);
  // CPU seconds per frameset over both cores; / 2 is the wall time on 2 idle cores.
  state.counters["cpu_s_per_frameset"] =
      (ProcessCpuSeconds() - cpu_start) / static_cast<double>(state.iterations());
  SetNumThreads(0);
}
BENCHMARK(BM_FramesetTwoCores)
    ->Arg(1)
    ->Arg(2)
    ->Arg(3)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);

void WriteContactSheet(const std::string& path) {
  RenderOptions options;
  const FramesetRender frameset = RenderFrameset(DemoScene(), LabRig(), options);
  WriteImage(path, MakeContactSheet(frameset, 4, 0.25));
}

void WriteFrames(const std::string& directory) {
  RenderOptions options;
  options.keep_signal = true;
  const FramesetRender frameset = RenderFrameset(DemoScene(), LabRig(), options);
  std::filesystem::create_directories(directory);
  for (const CameraRender& camera : frameset.cameras) {
    const std::filesystem::path base = std::filesystem::path(directory) / camera.camera_name;
    WriteImage(base.string() + ".png", camera.image);
    const cv::Mat1f signal = camera.signal_dn.clone();  // continuous
    WriteFileAtomic(base.string() + ".f32",
                    std::string(reinterpret_cast<const char*>(signal.ptr<float>(0)),
                                signal.total() * sizeof(float)));
  }
}

// Runs `action(value)` for every --name=value argument and removes it from argv.
template <typename Action>
void TakeFlag(const char* flag, int* argc, char** argv, const Action& action) {
  for (int i = 1; i < *argc; ++i) {
    if (std::strncmp(argv[i], flag, std::strlen(flag)) == 0) {
      action(std::string(argv[i] + std::strlen(flag)));
      for (int j = i; j + 1 < *argc; ++j) argv[j] = argv[j + 1];
      --*argc;
      --i;
    }
  }
}

}  // namespace
}  // namespace footscan

int main(int argc, char** argv) {
  footscan::TakeFlag("--contact_sheet=", &argc, argv, footscan::WriteContactSheet);
  footscan::TakeFlag("--frames=", &argc, argv, footscan::WriteFrames);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
