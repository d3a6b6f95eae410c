// Speed of the SUPR forward pass. Models are random SUPR-structured (supr_test_models.h) with
// the sparsity of the real ones: <= 4 skinning joints per vertex, posedirs only where a joint
// skins a vertex. Targets (issue 3): 266-vertex foot <= 20 us, 4k-20k vertices <= 1 ms, one core.
//   build/<dir>/bench/model_benchmark --benchmark_filter=Fast
#include <benchmark/benchmark.h>

#include <ceres/jet.h>

#include <random>

#include "core/parallel.h"
#include "fitting/foot_model_builder.h"
#include "fitting/part_model.h"
#include "fitting/part_region.h"
#include "fitting/subdivision.h"
#include "fitting/supr_forward.h"
#include "fitting/supr_test_body.h"
#include "fitting/supr_test_models.h"

namespace footscan {
namespace {

SuprModel Model(int num_vertices, int num_shape_coeffs) {
  return MakeRandomSuprModel({.num_vertices = num_vertices, .num_joints = 13,
                              .num_shape_coeffs = num_shape_coeffs, .seed = 7});
}

std::vector<SuprParams> Frames(const SuprModel& model, int count, int num_betas) {
  std::mt19937 rng(3);
  auto symmetric = [&]() { return 2.0 * (rng() / 4294967296.0) - 1.0; };
  std::vector<SuprParams> frames;
  for (int i = 0; i < count; ++i) {
    SuprParams p = SuprParams::Zero(model, num_betas);
    for (int k = 0; k < p.pose.size(); ++k) p.pose(k) = 0.5 * symmetric();
    for (int k = 0; k < p.betas.size(); ++k) p.betas(k) = symmetric();
    p.trans = Eigen::Vector3d(symmetric(), symmetric(), symmetric()) * 0.1;
    frames.push_back(p);
  }
  return frames;
}

// args: vertices, shape coefficients, 1 = new betas every call (no shape cache).
void BM_FastForward(benchmark::State& state) {
  const int nv = static_cast<int>(state.range(0)), nb = static_cast<int>(state.range(1));
  const bool new_shape = state.range(2) != 0;
  const SuprModel model = Model(nv, nb);
  const SuprEvaluator evaluator(model);
  std::vector<SuprParams> frames = Frames(model, 64, nb);
  if (!new_shape) {
    for (SuprParams& p : frames) p.betas = frames[0].betas;
  }
  SuprWorkspace workspace;
  SuprOutput output;
  size_t i = 0;
  for (auto _ : state) {
    evaluator.Evaluate(frames[i++ % frames.size()], workspace, output);
    benchmark::DoNotOptimize(output.vertices.data());
  }
  state.counters["posedirs_nnz"] = static_cast<double>(evaluator.stats().posedirs_nonzeros);
  state.counters["vertices"] = nv;
}
BENCHMARK(BM_FastForward)
    ->ArgNames({"V", "B", "new_shape"})
    ->Args({266, 16, 1})
    ->Args({266, 16, 0})
    ->Args({266, 300, 1})
    ->Args({266, 300, 0})
    ->Args({4000, 16, 1})
    ->Args({4000, 16, 0})
    ->Args({20000, 16, 1})
    ->Args({20000, 16, 0})
    ->Unit(benchmark::kMicrosecond);

void BM_TemplateForwardDouble(benchmark::State& state) {
  const SuprModel model = Model(static_cast<int>(state.range(0)), 16);
  const std::vector<SuprParams> frames = Frames(model, 8, 16);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(SuprForward(model, frames[i++ % frames.size()]).vertices.data());
  }
}
BENCHMARK(BM_TemplateForwardDouble)->Arg(266)->Unit(benchmark::kMicrosecond);

// The autodiff path as a Ceres cost function sees it: jets over 39 pose + 16 shape + 3 trans.
void BM_TemplateForwardJet(benchmark::State& state) {
  constexpr int kNumParams = 39 + 16 + 3;
  using Jet = ceres::Jet<double, kNumParams>;
  const SuprModel model = Model(266, 16);
  const SuprParams p = Frames(model, 1, 16)[0];
  std::vector<Jet> pose(39), betas(16), trans(3);
  for (int k = 0; k < 39; ++k) pose[k] = Jet(p.pose(k), k);
  for (int k = 0; k < 16; ++k) betas[k] = Jet(p.betas(k), 39 + k);
  for (int k = 0; k < 3; ++k) trans[k] = Jet(p.trans(k), 55 + k);
  for (auto _ : state) {
    benchmark::DoNotOptimize(SuprForward<Jet>(model, pose, betas, trans).vertices.data());
  }
}
BENCHMARK(BM_TemplateForwardJet)->Unit(benchmark::kMillisecond);

// The project's own foot model (foot_model_builder.h), built once.
const SuprModel& FootModel() {
  static const SuprModel model = BuildFootModel().model;
  return model;
}

// The 266-vertex foot, new pose and shape every call.
void BM_FootModel(benchmark::State& state) {
  const SuprModel& model = FootModel();
  const SuprEvaluator evaluator(model);
  const std::vector<SuprParams> frames = Frames(model, 64, model.num_shape_coeffs());
  SuprWorkspace workspace;
  SuprOutput output;
  size_t i = 0;
  for (auto _ : state) {
    evaluator.Evaluate(frames[i++ % frames.size()], workspace, output);
    benchmark::DoNotOptimize(output.vertices.data());
  }
  state.counters["B"] = model.num_shape_coeffs();
}
BENCHMARK(BM_FootModel)->Unit(benchmark::kMicrosecond);

// The smooth companion: coarse pass, then fine = fine_from_coarse * vertices (subdivision.h).
// arg: Loop levels (2: 4,151 vertices, 3: 16,541).
void BM_FootModelSubdivided(benchmark::State& state) {
  const SuprModel& model = FootModel();
  const SuprEvaluator evaluator(model);
  const SubdivisionMap map =
      BuildLoopSubdivision(model.faces, model.num_vertices(), static_cast<int>(state.range(0)));
  const std::vector<SuprParams> frames = Frames(model, 64, model.num_shape_coeffs());
  SuprWorkspace workspace;
  SuprOutput output;
  VertexMatrix fine(map.num_fine_vertices(), 3);
  size_t i = 0;
  for (auto _ : state) {
    evaluator.Evaluate(frames[i++ % frames.size()], workspace, output);
    fine.noalias() = map.fine_from_coarse * output.vertices;
    benchmark::DoNotOptimize(fine.data());
  }
  state.counters["fine_vertices"] = map.num_fine_vertices();
}
BENCHMARK(BM_FootModelSubdivided)->Arg(2)->Arg(3)->Unit(benchmark::kMicrosecond);

// Many frames through EvaluateBatch (all threads the process may use).
void BM_Batch(benchmark::State& state) {
  const SuprModel model = Model(static_cast<int>(state.range(0)), 16);
  const SuprEvaluator evaluator(model);
  const std::vector<SuprParams> frames = Frames(model, 256, 16);
  std::vector<SuprOutput> outputs;
  for (auto _ : state) {
    evaluator.EvaluateBatch(frames, outputs);
    benchmark::DoNotOptimize(outputs.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(frames.size()));
  state.counters["threads"] = NumThreads();
}
BENCHMARK(BM_Batch)->Arg(266)->Arg(4000)->Unit(benchmark::kMillisecond)->UseRealTime();

// Part separation (paper 3.2) on the synthetic full body (10475 vertices, 75 joints, B = 10):
// arg 0 = foot-right, 1 = hand-right, 2 = head; default options (200 shape samples, K = 16).
// Building the body is outside the timed loop.
void BM_SeparatePartFromBody(benchmark::State& state) {
  static const SuprModel body = MakeSuprTestBody();
  const BodyPart part = state.range(0) == 0   ? BodyPart::kFootRight
                        : state.range(0) == 1 ? BodyPart::kHandRight
                                              : BodyPart::kHead;
  const std::vector<int> vertices = VerticesSkinnedBelow(body, PartRootJoint(body, part));
  int joints = 0;
  for (auto _ : state) {
    const PartSeparation sep = SeparatePartWithSummary(body, vertices, {});
    joints = sep.model.num_joints();
    benchmark::DoNotOptimize(sep.model.j_regressor.data());
  }
  state.counters["part_vertices"] = static_cast<double>(vertices.size());
  state.counters["part_joints"] = joints;
}
BENCHMARK(BM_SeparatePartFromBody)->ArgName("part")->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

// Building the synthetic body itself (what every body test pays once).
void BM_MakeSuprTestBody(benchmark::State& state) {
  for (auto _ : state) {
    const SuprModel body = MakeSuprTestBody();
    benchmark::DoNotOptimize(body.posedirs.data());
  }
}
BENCHMARK(BM_MakeSuprTestBody)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace footscan

BENCHMARK_MAIN();
