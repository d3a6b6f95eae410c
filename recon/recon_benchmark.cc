// recon_benchmark: one lab-rig frameset reconstructed end to end (issue 8: <= 3 s on 2 cores),
// with the time of every stage as counters, and the accuracy of the mesh against the true
// surface (recon/mesh_distance.h) so a faster setting cannot hide a worse result.
//
// Input: the demo's frameset: the lab rig with 4 projectors above (tools/demo.sh), rocking
// t = 0.5 s, 2 x 2 samples per pixel, recorded by `footscan sim record` of a scene file into a
// session with its truth (SESSION/truth/rig.json, truth/framesets/000000.ply and
// 000000-shank.ply). recon links no simulator, so the benchmark records it once with the built
// footscan command (../bin/footscan beside bench/) into --frameset (default
// bench/recon-benchmark-<kSceneKey>; the key names the scene, so a changed scene gets a new
// folder instead of a stale one) when the folder does not exist yet.
//
// Accuracy as `footscan eval recon` measures it (sim/recon_eval.h, "band"): only the foot,
// samples up to the lowest point of the true foot's leg cut (the boundary loop of the truth's
// foot mesh; above it is the simulated shank), distances to the whole other surface (true foot
// and shank; the whole scan). Replicated here from the truth files, as recon links no sim code;
// the samples are a fixed number per mesh (CompareMeshes' 100 000) instead of one per
// 0.5 x 0.5 mm, so figures agree with the command's to sampling noise.
//
//   build/<dir>/bench/recon_benchmark [--frameset=DIR] [--benchmark_filter=...]
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "calib/rig_io.h"
#include "capture/session_reader.h"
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

// The scene: the demo's rig layout (4 projectors above, tools/demo.sh), rocking t = 0.5 s.
constexpr const char* kSceneKey = "rocking0.5-4proj-spp2-v2";
constexpr const char* kScene = R"({"format": "footscan-sim-scene", "version": 1, "kind": "foot",
 "name": "recon-benchmark", "rig": {"above_projectors": 4}, "render": {"samples_per_axis": 2},
 "subject": {"side": "right", "seed": 1},
 "motion": {"type": "rocking", "seed": 1, "start_s": 0.5, "frames": 1}})";

// Records the frameset with the footscan command unless it is there already.
void EnsureFrameset(const fs::path& dir) {
  if (fs::exists(dir / "manifest.json") && fs::exists(dir / "truth" / "rig.json")) return;
  fs::create_directories(dir.parent_path());
  const fs::path scene = dir.string() + ".scene.json";
  std::ofstream(scene) << kScene << "\n";
  fs::remove_all(dir);
  // The folder of the earlier benchmark (`footscan sim render`, 2 projectors) is stale.
  fs::remove_all(ExecutableDir() / "recon-benchmark-frameset");
  const fs::path footscan = ExecutableDir().parent_path() / "bin" / "footscan";
  const std::string command =
      fmt::format("'{}' sim record '{}' --quiet -o '{}' > /dev/null", footscan.string(),
                  scene.string(), dir.string());
  std::cerr << "recon_benchmark: recording the frameset: " << command << "\n";
  if (std::system(command.c_str()) != 0) {
    throw Error("recon_benchmark: " + command + " failed; build the footscan target first");
  }
}

// The true surface (foot and shank) and the top of the measured band (the foot's leg cut).
struct TruthSurface {
  VertexMatrix vertices;
  FaceMatrix faces;
  double band_top_m = std::numeric_limits<double>::infinity();
};

TruthSurface ReadTruthSurface(const fs::path& framesets) {
  const TriMesh foot = ReadMesh(framesets / "000000.ply");
  TruthSurface surface;
  for (const auto v : foot.vertices()) {
    if (foot.is_boundary(v)) surface.band_top_m = std::min(surface.band_top_m, foot.point(v)[2]);
  }
  if (!std::isfinite(surface.band_top_m)) {
    throw Error("recon_benchmark: the true foot mesh has no leg cut (no boundary loop): " +
                (framesets / "000000.ply").string());
  }
  surface.vertices = MeshVertices(foot);
  surface.faces = MeshFaces(foot);
  if (fs::exists(framesets / "000000-shank.ply")) {
    const TriMesh shank = ReadMesh(framesets / "000000-shank.ply");
    const VertexMatrix sv = MeshVertices(shank);
    const FaceMatrix sf = MeshFaces(shank).array() + static_cast<int>(surface.vertices.rows());
    VertexMatrix v(surface.vertices.rows() + sv.rows(), 3);
    v << surface.vertices, sv;
    FaceMatrix f(surface.faces.rows() + sf.rows(), 3);
    f << surface.faces, sf;
    surface.vertices = std::move(v);
    surface.faces = std::move(f);
  }
  return surface;
}

struct BandComparison {
  DistanceStats accuracy;    // scan samples in the band -> true surface
  double completeness = 0.0; // true samples in the band within 1 mm of the scan
};

std::vector<double> InBand(const std::vector<Eigen::Vector3d>& points,
                           const std::vector<double>& distances, double top_m) {
  std::vector<double> kept;
  for (size_t i = 0; i < points.size(); ++i) {
    if (points[i].z() <= top_m) kept.push_back(distances[i]);
  }
  return kept;
}

BandComparison CompareInBand(const TriMesh& scan, const TruthSurface& truth) {
  constexpr size_t kSamples = 100000;
  const MeshDistanceQuery truth_query(truth.vertices, truth.faces);
  const MeshDistanceQuery scan_query(scan);
  const std::vector<Eigen::Vector3d> scan_points = SampleSurface(scan, kSamples, 1);
  const std::vector<Eigen::Vector3d> truth_points =
      SampleSurface(truth.vertices, truth.faces, kSamples, 2);
  BandComparison result;
  result.accuracy = ComputeDistanceStats(
      InBand(scan_points, DistancesToMesh(truth_query, scan_points), truth.band_top_m));
  const std::vector<double> coverage =
      InBand(truth_points, DistancesToMesh(scan_query, truth_points), truth.band_top_m);
  const auto within = std::count_if(coverage.begin(), coverage.end(),
                                    [](double d) { return d <= 0.001; });
  result.completeness = coverage.empty() ? 0.0 : static_cast<double>(within) / coverage.size();
  return result;
}

struct BenchmarkFrameset {
  Rig rig;
  std::vector<CameraImage> images;
  TruthSurface truth;
};

const BenchmarkFrameset& SharedFrameset() {
  static const BenchmarkFrameset frameset = [] {
    EnsureFrameset(g_frameset_dir);
    BenchmarkFrameset f;
    f.rig = ReadRigFile(g_frameset_dir / "truth" / "rig.json");
    Expected<SessionReader> session = SessionReader::Open(g_frameset_dir);
    if (!session) throw Error("recon_benchmark: " + session.status().ToString());
    Expected<Frameset> set = session->ReadFrameset(0);
    if (!set) throw Error("recon_benchmark: " + set.status().ToString());
    for (size_t slot = 0; slot < set->frames.size(); ++slot) {
      if (!set->frames[slot]) continue;
      f.images.push_back({session->cameras()[slot].id, std::move(set->frames[slot]->image)});
    }
    f.truth = ReadTruthSurface(g_frameset_dir / "truth" / "framesets");
    return f;
  }();
  return frameset;
}

double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
         1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

void BM_ReconstructLabFrameset(benchmark::State& state) {
  SetNumThreads(static_cast<int>(state.range(0)));
  const BenchmarkFrameset& frameset = SharedFrameset();
  const ReconPipeline pipeline(frameset.rig, ReconOptions{});
  FramesetRecon recon;
  double cpu = 0.0;
  for (auto _ : state) {
    const double cpu0 = ProcessCpuSeconds();
    recon = pipeline.Reconstruct(frameset.images);
    cpu += ProcessCpuSeconds() - cpu0;
  }
  state.counters["process_cpu_s"] = cpu / static_cast<double>(state.iterations());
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
  const BandComparison comparison = CompareInBand(recon.mesh, frameset.truth);
  state.counters["acc_median_mm"] = 1e3 * comparison.accuracy.median_m;
  state.counters["acc_p95_mm"] = 1e3 * comparison.accuracy.p95_m;
  state.counters["complete_pct"] = 100.0 * comparison.completeness;
  state.counters["band_top_mm"] = 1e3 * frameset.truth.band_top_m;
  SetNumThreads(0);
}
BENCHMARK(BM_ReconstructLabFrameset)->Arg(2)->Arg(1)->Unit(benchmark::kSecond)->Iterations(3);

// The one-off cost of a pipeline: rectification maps of the 6 pods.
void BM_BuildLabPipeline(benchmark::State& state) {
  SetNumThreads(2);
  const BenchmarkFrameset& frameset = SharedFrameset();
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
  footscan::g_frameset_dir =
      footscan::ExecutableDir() / (std::string("recon-benchmark-") + footscan::kSceneKey);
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
