#include "fitting/deformer_synthetic.h"

#include "core/options.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <random>

namespace footscan {

void SyntheticDeformerOptions::Check() const {
  layout.Check();
  OptionChecker check("SyntheticDeformerOptions");
  check.InRange("num_groups", num_groups, 1, 100000);
  check.InRange("samples_per_group", samples_per_group, 1, 1000000);
  check.Greater("max_offset_m", max_offset_m, 0.0);
  check.GreaterEqual("noise_m", noise_m, 0.0);
}

DeformerDataset MakeSyntheticDeformerDataset(const SyntheticDeformerOptions& options) {
  options.Check();
  const DeformerLayout& layout = options.layout;
  const int nv = layout.num_vertices, nj = layout.num_joints;
  const int n = options.num_groups * options.samples_per_group;
  // Vertex coordinates on the sole from an additive recurrence (golden ratio, sqrt 2).
  std::vector<double> u(nv), w(nv);
  for (int v = 0; v < nv; ++v) {
    u[v] = std::fmod(0.5 + v * 0.6180339887498949, 1.0);
    w[v] = std::fmod(0.5 + v * 0.4142135623730951, 1.0);
  }
  DeformerDataset data;
  data.layout = layout;
  data.inputs.resize(layout.input_size(), n);
  data.targets.resize(layout.output_size(), n);
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  // PackInput's features come from a network of the same layout (its weights are irrelevant).
  const DeformerNetwork packer(layout, DeformerArchitecture{{1}, 1, {1}, 0.1}, 0);
  std::vector<double> pose(3 * nj), betas(layout.num_shape);
  std::vector<uint8_t> contact(nv);
  for (int g = 0; g < options.num_groups; ++g) {
    data.group_names.push_back(fmt::format("synthetic-{}/rocking", g));
    const double phase = 2.0 * std::numbers::pi * g / options.num_groups;
    std::vector<double> group_pose(3 * nj);
    for (double& value : group_pose) value = 0.05 * normal(rng);
    for (double& beta : betas) beta = normal(rng);
    for (int k = 0; k < options.samples_per_group; ++k) {
      const int col = g * options.samples_per_group + k;
      const double s =
          0.5 + 0.45 * std::sin(2.0 * std::numbers::pi * k / options.samples_per_group + phase);
      const double pitch = 0.4 * (s - 0.5);
      pose = group_pose;
      if (nj > 1) pose[3] = pitch;
      const double beta0 = betas.empty() ? 0.0 : betas[0];
      for (int v = 0; v < nv; ++v) {
        const double p = w[v] < 0.6 ? std::max(0.0, 1.0 - std::abs(u[v] - s) / 0.3) : 0.0;
        contact[v] = p > 0.0 ? 1 : 0;
        const double offset[3] = {0.25 * p * pitch, -p * (1.0 + 0.15 * beta0), 0.3 * p * pitch};
        for (int a = 0; a < 3; ++a) {
          data.targets(3 * v + a, col) =
              static_cast<float>(options.max_offset_m * offset[a] + options.noise_m * normal(rng));
        }
      }
      packer.PackInput(pose, betas, contact, data.inputs.col(col).data());
      data.groups.push_back(g);
    }
  }
  return data;
}

}  // namespace footscan
