#include "fitting/supr_test_models.h"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "core/error.h"

namespace footscan {

namespace {

// Uniform in [0, 1) from the raw 32-bit engine output: identical on every platform, unlike
// std::uniform_real_distribution.
double Uniform(std::mt19937& rng) { return rng() / 4294967296.0; }
double Symmetric(std::mt19937& rng) { return 2.0 * Uniform(rng) - 1.0; }

void CheckOptions(const RandomSuprModelOptions& o) {
  if (o.num_vertices < 3 || o.num_joints < 1 || o.num_shape_coeffs < 0 ||
      o.max_joints_per_vertex < 1 || o.posedirs_fraction < 0 || o.posedirs_fraction > 1) {
    throw InvalidArgument(fmt::format(
        "RandomSuprModelOptions: need num_vertices >= 3 (is {}), num_joints >= 1 (is {}), "
        "num_shape_coeffs >= 0 (is {}), max_joints_per_vertex >= 1 (is {}), posedirs_fraction "
        "in [0, 1] (is {})",
        o.num_vertices, o.num_joints, o.num_shape_coeffs, o.max_joints_per_vertex,
        o.posedirs_fraction));
  }
}

}  // namespace

SuprModel MakeRandomSuprModel(const RandomSuprModelOptions& options) {
  CheckOptions(options);
  const int nv = options.num_vertices, nj = options.num_joints, nb = options.num_shape_coeffs;
  std::mt19937 rng(options.seed);
  SuprModel model;
  model.name = fmt::format("random-v{}-j{}-b{}-s{}", nv, nj, nb, options.seed);

  // Joint tree: each joint hangs off an earlier one, a bone's length away.
  model.parents.assign(nj, -1);
  std::vector<Eigen::Vector3d> joints(nj, Eigen::Vector3d::Zero());
  const double bone = options.extent_m / std::max(2.0, std::sqrt(static_cast<double>(nj)));
  for (int j = 1; j < nj; ++j) {
    model.parents[j] = static_cast<int>(rng() % j);
    const Eigen::Vector3d direction(Symmetric(rng), Symmetric(rng), Symmetric(rng));
    joints[j] = joints[model.parents[j]] + bone * direction.normalized();
  }
  for (int j = 0; j < nj; ++j) model.joint_names.push_back(fmt::format("joint_{}", j));

  // Vertices around a home joint; weights on the nearest joints.
  const int per_vertex = std::min(options.max_joints_per_vertex, nj);
  model.v_template.resize(nv, 3);
  model.weights = Eigen::MatrixXd::Zero(nv, nj);
  std::vector<int> order(nj);
  for (int v = 0; v < nv; ++v) {
    const int home = v % nj;
    const Eigen::Vector3d offset(Symmetric(rng), Symmetric(rng), Symmetric(rng));
    const Eigen::Vector3d point = joints[home] + 0.5 * bone * offset;
    model.v_template.row(v) = point.transpose();
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + per_vertex, order.end(), [&](int a, int b) {
      return (joints[a] - point).squaredNorm() < (joints[b] - point).squaredNorm();
    });
    double sum = 0;
    for (int k = 0; k < per_vertex; ++k) {
      const double w = 0.1 + Uniform(rng);
      model.weights(v, order[k]) = w;
      sum += w;
    }
    model.weights.row(v) /= sum;
  }

  model.shapedirs.resize(3 * nv, nb);
  for (int r = 0; r < 3 * nv; ++r) {
    for (int b = 0; b < nb; ++b) model.shapedirs(r, b) = options.shape_scale_m * Symmetric(rng);
  }
  // posedirs only where a joint skins the vertex (the structure of real SUPR files).
  model.posedirs = Eigen::MatrixXd::Zero(3 * nv, 4 * nj);
  for (int v = 0; v < nv; ++v) {
    for (int j = 0; j < nj; ++j) {
      if (model.weights(v, j) == 0.0 || Uniform(rng) >= options.posedirs_fraction) continue;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) {
          model.posedirs(3 * v + r, 4 * j + c) = options.pose_scale_m * Symmetric(rng);
        }
      }
    }
  }
  // J_regressor: joint j = mean of its home vertices per axis + a small bias.
  model.j_regressor = Eigen::MatrixXd::Zero(3 * nj, 3 * nv + 1);
  for (int j = 0; j < nj; ++j) {
    std::vector<int> members;
    for (int v = j; v < nv; v += nj) members.push_back(v);
    for (int v : members) {
      for (int a = 0; a < 3; ++a) {
        model.j_regressor(3 * j + a, 3 * v + a) = 1.0 / static_cast<double>(members.size());
      }
    }
    for (int a = 0; a < 3; ++a) model.j_regressor(3 * j + a, 3 * nv) = 0.001 * Symmetric(rng);
  }
  // A triangle strip over consecutive vertices (valid indices; not a surface).
  model.faces.resize(nv - 2, 3);
  for (int i = 0; i + 2 < nv; ++i) model.faces.row(i) << i, i + 1, i + 2;
  return model;
}

}  // namespace footscan
