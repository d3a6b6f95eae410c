// recon_benchmark: one lab-rig frameset reconstructed end to end (issue 8: <= 3 s on 2 cores),
// with the time of every stage as counters, and the accuracy of the mesh against the true
// surface (recon/mesh_distance.h) so a faster setting cannot hide a worse result.
//
// Input: a frameset rendered by `footscan sim render` (images/<camera>.png, truth/rig.json,
// truth/framesets/000000.ply). recon links no simulator, so the benchmark renders it once with
// the built footscan command (../bin/footscan beside bench/) into --frameset (default
// bench/recon-benchmark-frameset) when the folder does not exist yet.
//
//   build/<dir>/bench/recon_benchmark [--frameset=DIR] [--benchmark_filter=...]
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "calib/rig_io.h"
#include "core/error.h"
#include "core/image.h"
#include "core/mesh_io.h"
#include "core/parallel.h"
#include "recon/mesh_distance.h"
#include "recon/recon_pipeline.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

fs::path g_frameset_dir;

fs::path ExecutableDir() {
  std::vector<char> buffer(4096, '\0');
  const ssize_t n = ::readlink("/proc/self/exe", buffer.data(), buffer.size() - 1);
  if (n <= 0) throw IoError("cannot resolve /proc/self/exe");
  return fs::path(std::string(buffer.data(), static_cast<size_t>(n))).parent_path();
}

// Renders the frameset with the footscan command unless it is there already.
void EnsureFrameset(const fs::path& dir) {
  if (fs::exists(dir / "truth" / "rig.json")) return;
  const fs::path footscan = ExecutableDir().parent_path() / "bin" / "footscan";
  const std::string command = fmt::format(
      "'{}' sim render --motion rocking --time 0.5 --samples-per-axis 2 --quiet -o '{}' > /dev/null",
      footscan.string(), dir.string());
  std::cerr << "recon_benchmark: rendering the frameset: " << command << "\n";
  if (std::system(command.c_str()) != 0) {
    throw Error("recon_benchmark: " + command + " failed; build the footscan target first");
  }
}

struct BenchmarkFrameset {
  Rig rig;
  std::vector<CameraImage> images;
  TriMesh truth;
};

const BenchmarkFrameset& Frameset() {
  static const BenchmarkFrameset frameset = [] {
    EnsureFrameset(g_frameset_dir);
    BenchmarkFrameset f;
    f.rig = ReadRigFile(g_frameset_dir / "truth" / "rig.json");
    for (const RigCamera& camera : f.rig.cameras) {
      f.images.push_back({camera.id, ReadImage(g_frameset_dir / "images" / (camera.name + ".png"))});
    }
    f.truth = ReadMesh(g_frameset_dir / "truth" / "framesets" / "000000.ply");
    return f;
  }();
  return frameset;
}

void BM_ReconstructLabFrameset(benchmark::State& state) {
  SetNumThreads(static_cast<int>(state.range(0)));
  const BenchmarkFrameset& frameset = Frameset();
  const ReconPipeline pipeline(frameset.rig, ReconOptions{});
  FramesetRecon recon;
  for (auto _ : state) recon = pipeline.Reconstruct(frameset.images);
  const FramesetReconSummary& s = recon.summary;
  state.counters["masks_s"] = s.masks_seconds;
  state.counters["depth_s"] = s.depth_seconds;
  state.counters["consistency_s"] = s.consistency_seconds;
  state.counters["fusion_s"] = s.fusion_seconds;
  state.counters["meshing_s"] = s.meshing_seconds;
  state.counters["cleanup_s"] = s.cleanup_seconds;
  state.counters["total_s"] = s.total_seconds;
  state.counters["samples"] = static_cast<double>(s.consistent_samples);
  state.counters["faces"] = static_cast<double>(s.num_faces);
  const MeshComparison comparison = CompareMeshes(recon.mesh, frameset.truth);
  state.counters["acc_median_mm"] = 1e3 * comparison.accuracy.median_m;
  state.counters["acc_p95_mm"] = 1e3 * comparison.accuracy.p95_m;
  state.counters["complete_pct"] = 100.0 * comparison.completeness;
  SetNumThreads(0);
}
BENCHMARK(BM_ReconstructLabFrameset)->Arg(2)->Arg(1)->Unit(benchmark::kSecond)->Iterations(3);

// The one-off cost of a pipeline: rectification maps of the 6 pods.
void BM_BuildLabPipeline(benchmark::State& state) {
  SetNumThreads(2);
  const BenchmarkFrameset& frameset = Frameset();
  for (auto _ : state) {
    const ReconPipeline pipeline(frameset.rig, ReconOptions{});
    benchmark::DoNotOptimize(&pipeline);
  }
  SetNumThreads(0);
}
BENCHMARK(BM_BuildLabPipeline)->Unit(benchmark::kSecond)->Iterations(2);

}  // namespace
}  // namespace footscan

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  footscan::g_frameset_dir = footscan::ExecutableDir() / "recon-benchmark-frameset";
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--frameset=", 11) == 0) {
      footscan::g_frameset_dir = argv[i] + 11;
    } else {
      std::cerr << "recon_benchmark: unknown argument " << argv[i]
                << " (expected --frameset=DIR or --benchmark_* flags)\n";
      return 2;
    }
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
