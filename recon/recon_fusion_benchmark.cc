// Our fusion + meshing + cleanup against COLMAP's stereo_fusion + poisson_mesher on the same depth
// maps of a lab-rig frameset: all 6 pods of the lab rig (4 above, 2 under the glass, refraction
// exact) looking at a foot-sized pressed ellipsoid (260 x 100 x 80 mm with a flat contact patch
// on the glass), depth noise 0.2 mm along the ray, normal noise 0.05 rad, every pixel.
// Prints wall and CPU times of both, their ratio and both accuracies against the true surface.
//
//   build/<dir>/bench/recon_fusion_benchmark [--benchmark_filter=Ours]
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <sys/resource.h>

#include <cstdio>
#include <optional>

#include "calib/example_rigs.h"
#include "core/parallel.h"
#include "recon/colmap_backend.h"
#include "recon/fusion_stage.h"
#include "recon/fusion_stage_synthetic.h"
#include "recon/mesh_distance.h"

namespace footscan {
namespace {

struct Frameset {
  Rig rig = MakeExampleLabRig();
  TriMesh truth = PressedEllipsoid(Eigen::Vector3d(0.13, 0.05, 0.045), 0.035, 240, 480);
  std::vector<DepthMap> depth;
  size_t num_samples = 0;
  Frameset() {
    const MeshDistanceQuery query(truth);
    SyntheticDepthOptions options;
    options.depth_noise_m = 0.0002;
    options.normal_noise_rad = 0.05;
    depth = SyntheticDepthMaps(rig, query, options);
    for (const DepthMap& map : depth) num_samples += map.samples.size();
  }
};

const Frameset& SharedFrameset() {
  static const Frameset frameset;
  return frameset;
}

double CpuSeconds(int who) {
  rusage usage{};
  getrusage(who, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
         1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

struct Outcome {
  double wall_seconds = 0.0;
  double cpu_seconds = 0.0;
  MeshComparison comparison;
  std::string report;
};
std::optional<Outcome> ours, colmap;

void BM_OursFusionMeshingCleanup(benchmark::State& state) {
  const Frameset& frameset = SharedFrameset();
  FusionResult result;
  double cpu = 0.0, wall = 0.0;
  for (auto _ : state) {
    const double cpu0 = CpuSeconds(RUSAGE_SELF);
    result = FuseDepthMaps(frameset.rig, frameset.depth, FusionOptions{});
    cpu += CpuSeconds(RUSAGE_SELF) - cpu0;
    wall += result.summary.seconds;
  }
  const double n = static_cast<double>(state.iterations());
  ours = Outcome{wall / n, cpu / n, CompareMeshes(result.mesh, frameset.truth),
                 result.summary.FullReport()};
  const FusionSummary& s = result.summary;
  state.counters["samples"] = static_cast<double>(frameset.num_samples);
  state.counters["tsdf_s"] = s.tsdf.seconds;
  state.counters["marching_s"] = s.marching.seconds;
  state.counters["cleanup_s"] = s.cleanup.seconds;
  state.counters["faces"] = static_cast<double>(s.cleanup.output_faces);
  state.counters["median_mm"] = ours->comparison.accuracy.median_m * 1e3;
  state.counters["p95_mm"] = ours->comparison.accuracy.p95_m * 1e3;
  state.counters["complete_pct"] = ours->comparison.completeness * 100.0;
}
BENCHMARK(BM_OursFusionMeshingCleanup)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_ColmapFusionPoisson(benchmark::State& state) {
  const Frameset& frameset = SharedFrameset();
  ColmapResult result;
  double cpu = 0.0, wall = 0.0;
  for (auto _ : state) {
    const double cpu0 = CpuSeconds(RUSAGE_SELF) + CpuSeconds(RUSAGE_CHILDREN);
    result = RunColmapBackend(frameset.rig, frameset.depth, ColmapBackendOptions{});
    cpu += CpuSeconds(RUSAGE_SELF) + CpuSeconds(RUSAGE_CHILDREN) - cpu0;
    wall += result.summary.seconds;
  }
  const double n = static_cast<double>(state.iterations());
  colmap = Outcome{wall / n, cpu / n, CompareMeshes(result.mesh, frameset.truth),
                   result.summary.BriefReport()};
  const ColmapBackendSummary& s = result.summary;
  state.counters["fusion_s"] = s.fusion_seconds;
  state.counters["poisson_s"] = s.poisson_seconds;
  state.counters["faces"] = static_cast<double>(s.cleanup.output_faces);
  state.counters["median_mm"] = colmap->comparison.accuracy.median_m * 1e3;
  state.counters["p95_mm"] = colmap->comparison.accuracy.p95_m * 1e3;
  state.counters["complete_pct"] = colmap->comparison.completeness * 100.0;
}
BENCHMARK(BM_ColmapFusionPoisson)->Unit(benchmark::kMillisecond)->Iterations(1);

void PrintComparison() {
  auto line = [](const char* name, const Outcome& o) {
    std::printf("%-7s wall %7.3f s  cpu %7.3f s  %s\n        %s\n", name, o.wall_seconds,
                o.cpu_seconds, o.comparison.BriefReport().c_str(), o.report.c_str());
  };
  std::printf("\n%zu threads, %zu depth samples in %zu depth maps\n",
              static_cast<size_t>(NumThreads()), SharedFrameset().num_samples,
              SharedFrameset().depth.size());
  if (ours) line("ours", *ours);
  if (colmap) line("colmap", *colmap);
  if (ours && colmap) {
    std::printf("colmap / ours: wall %.1f x, cpu %.1f x; accuracy median %.3f vs %.3f mm, p95 "
                "%.3f vs %.3f mm, completeness %.1f vs %.1f %%\n",
                colmap->wall_seconds / ours->wall_seconds, colmap->cpu_seconds / ours->cpu_seconds,
                ours->comparison.accuracy.median_m * 1e3, colmap->comparison.accuracy.median_m * 1e3,
                ours->comparison.accuracy.p95_m * 1e3, colmap->comparison.accuracy.p95_m * 1e3,
                ours->comparison.completeness * 100, colmap->comparison.completeness * 100);
  }
}

}  // namespace
}  // namespace footscan

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  footscan::PrintComparison();
  return 0;
}
