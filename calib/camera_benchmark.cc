// Speed of the camera models on one core. Targets (issue 2): refractive forward projection
// <= 1 us per point, pinhole projection <= 50 ns. Run:
//   build/<dir>/bench/camera_benchmark --benchmark_min_time=0.5
// Each iteration projects one point out of a fixed set of 1024 points of the lab foot region.
#include "calib/example_rigs.h"
#include "calib/refractive_camera.h"

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

namespace footscan {
namespace {

std::vector<Eigen::Vector3d> FootPoints() {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> x(-0.15, 0.0), y(-0.06, 0.06), z(0.0, 0.1);
  std::vector<Eigen::Vector3d> points(1024);
  for (Eigen::Vector3d& p : points) p = Eigen::Vector3d(x(rng), y(rng), z(rng));
  return points;
}

const RigCamera& BelowCamera(const Rig& rig) { return rig.Camera(9); }  // below-heel-a

void BM_PinholeProject(benchmark::State& state) {
  const Rig rig = MakeExampleLabRig();
  const RigCamera& camera = rig.Camera(1);
  const auto params = camera.intrinsics.ToArray();
  const std::vector<Eigen::Vector3d> points = FootPoints();
  size_t i = 0;
  for (auto _ : state) {
    Eigen::Vector2d pixel;
    const bool ok = PinholeProject(params.data(), camera.cam_from_world.rotation.coeffs().data(),
                                   camera.cam_from_world.translation.data(),
                                   points[i++ & 1023].data(), pixel.data());
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(pixel);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PinholeProject);

void BM_PinholeUnproject(benchmark::State& state) {
  const Rig rig = MakeExampleLabRig();
  const PinholeCamera camera = rig.Camera(1).Pinhole();
  std::vector<Eigen::Vector2d> pixels;
  for (int k = 0; k < 1024; ++k) pixels.emplace_back((k * 37) % 1280, (k * 91) % 1024);
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(camera.UnprojectToCam(pixels[i++ & 1023]));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PinholeUnproject);

void BM_RefractiveProject(benchmark::State& state) {
  const Rig rig = MakeExampleLabRig();
  const RigCamera& camera = BelowCamera(rig);
  const auto params = camera.intrinsics.ToArray();
  const auto plate = rig.plate->ToArray();
  const std::vector<Eigen::Vector3d> points = FootPoints();
  size_t i = 0;
  for (auto _ : state) {
    Eigen::Vector2d pixel;
    const ProjectionStatus status =
        RefractiveProject(params.data(), camera.cam_from_world.rotation.coeffs().data(),
                          camera.cam_from_world.translation.data(), plate.data(),
                          rig.plate->refractive_index, points[i++ & 1023].data(), pixel.data());
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(pixel);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RefractiveProject);

// The same through the class interface (what the simulator and tools call).
void BM_RefractiveCameraProject(benchmark::State& state) {
  const Rig rig = MakeExampleLabRig();
  const RigCamera& camera = BelowCamera(rig);
  const RefractiveCamera refractive(camera.Pinhole(), camera.cam_from_world, *rig.plate);
  const std::vector<Eigen::Vector3d> points = FootPoints();
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(refractive.Project(points[i++ & 1023]));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RefractiveCameraProject);

// Value and derivatives w.r.t. point, intrinsics and plate (17 Jet components).
void BM_RefractiveProjectWithJacobians(benchmark::State& state) {
  const Rig rig = MakeExampleLabRig();
  const RigCamera& camera = BelowCamera(rig);
  const RefractiveCamera refractive(camera.Pinhole(), camera.cam_from_world, *rig.plate);
  const std::vector<Eigen::Vector3d> points = FootPoints();
  size_t i = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(refractive.ProjectWithJacobians(points[i++ & 1023]));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RefractiveProjectWithJacobians);

void BM_RefractiveUnproject(benchmark::State& state) {
  const Rig rig = MakeExampleLabRig();
  const RigCamera& camera = BelowCamera(rig);
  const RefractiveCamera refractive(camera.Pinhole(), camera.cam_from_world, *rig.plate);
  std::vector<Eigen::Vector2d> pixels;
  for (int k = 0; k < 1024; ++k) pixels.emplace_back((k * 37) % 1280, (k * 91) % 1024);
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(refractive.Unproject(pixels[i++ & 1023]));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RefractiveUnproject);

}  // namespace
}  // namespace footscan

BENCHMARK_MAIN();
