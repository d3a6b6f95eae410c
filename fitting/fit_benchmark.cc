// Speed of the SUPR-Foot fit on one core (targets: a tracked frame <= 50 ms, a first frame,
// initialisation included, <= 1 s). The benchmark links the fitting library only, so its scans
// are the model's own smooth surface (2 Loop levels, 4,151 vertices) in a known pose, standing
// on the glass, with 0.3 mm noise and the top above 9 cm cut (no contact deformation: the
// fitting tests use the simulator's deformed feet).
//   build/<dir>/bench/fit_benchmark
#include <benchmark/benchmark.h>

#include "core/parallel.h"
#include "fitting/fit_frame.h"
#include "fitting/fit_sequence.h"
#include "fitting/foot_model_builder.h"
#include "fitting/subdivision.h"

#include <random>

namespace footscan {
namespace {

struct Data {
  std::shared_ptr<const SuprModel> model;
  PreparedScan first, next;
};

PreparedScan MakeScan(const SuprModel& model, double ankle_rad, uint64_t seed) {
  FootFitParams params = FootFitParams::Zero(model, 4);
  params.betas << 0.8, -0.5, 0.3, 0.2;
  params.pose[0] = ankle_rad;  // ankle flexion (joint 1, x)
  params.rotation = Eigen::Vector3d(0, 0, 0.2);
  VertexMatrix world = FootWorldVertices(SuprEvaluator(model), params);
  world.col(2).array() -= world.col(2).minCoeff();
  const SubdivisionMap map = BuildLoopSubdivision(model.faces, model.num_vertices(), 2);
  VertexMatrix fine = map.Apply(world);
  const VertexMatrix normals = VertexNormals(fine, map.fine_faces);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.0003);
  for (int v = 0; v < fine.rows(); ++v) fine.row(v) += noise(rng) * normals.row(v);
  std::vector<int> keep(static_cast<size_t>(fine.rows()), -1);
  std::vector<Eigen::Vector3i> faces;
  VertexMatrix kept(fine.rows(), 3);
  int count = 0;
  for (int f = 0; f < map.fine_faces.rows(); ++f) {
    bool high = false;
    for (int k = 0; k < 3; ++k) high = high || fine(map.fine_faces(f, k), 2) > 0.09;
    if (high) continue;
    Eigen::Vector3i face;
    for (int k = 0; k < 3; ++k) {
      int& index = keep[map.fine_faces(f, k)];
      if (index < 0) kept.row(index = count++) = fine.row(map.fine_faces(f, k));
      face[k] = index;
    }
    faces.push_back(face);
  }
  FaceMatrix face_matrix(static_cast<int>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) face_matrix.row(static_cast<int>(f)) = faces[f];
  return PrepareScan(kept.topRows(count), face_matrix, SequenceFitOptions().first_frame);
}

const Data& GetData() {
  static const Data data = [] {
    SetNumThreads(1);
    auto model = std::make_shared<const SuprModel>(BuildFootModel().model);
    return Data{model, MakeScan(*model, 0.10, 1), MakeScan(*model, 0.11, 2)};
  }();
  return data;
}

void BM_FirstFrame(benchmark::State& state) {
  const Data& data = GetData();
  FitOptions options = SequenceFitOptions().first_frame;
  options.num_betas = static_cast<int>(state.range(0));
  const FootFitter fitter(data.model, options);
  for (auto _ : state) {
    const FrameFit fit = fitter.Fit(data.first, fitter.Initialize(data.first));
    benchmark::DoNotOptimize(fit.params.pose.data());
    state.counters["updates"] = fit.residuals.outer_iterations;
    state.counters["iterations"] = fit.residuals.solver_iterations;
  }
}
BENCHMARK(BM_FirstFrame)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);

void BM_TrackedFrame(benchmark::State& state) {
  const Data& data = GetData();
  const SequenceFitOptions sequence;
  const FootFitter first(data.model, sequence.first_frame);
  const FrameFit previous = first.Fit(data.first, first.Initialize(data.first));
  const FootFitter tracker(data.model, sequence.tracking);
  for (auto _ : state) {
    const FrameFit fit = tracker.Fit(data.next, previous.params, &previous.params);
    benchmark::DoNotOptimize(fit.params.pose.data());
    state.counters["updates"] = fit.residuals.outer_iterations;
    state.counters["iterations"] = fit.residuals.solver_iterations;
  }
}
BENCHMARK(BM_TrackedFrame)->Unit(benchmark::kMillisecond);

void BM_PrepareScan(benchmark::State& state) {
  const Data& data = GetData();
  const FitOptions options;
  for (auto _ : state) {
    const PreparedScan scan = PrepareScan(data.next.vertices, data.next.faces, options);
    benchmark::DoNotOptimize(scan.sample.data());
  }
}
BENCHMARK(BM_PrepareScan)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace footscan

BENCHMARK_MAIN();
