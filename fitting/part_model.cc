#include "fitting/part_model.h"

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"
#include "fitting/supr_io.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <Eigen/SparseCore>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <random>

namespace footscan {

void PartSeparationOptions::Check() const {
  OptionChecker check("PartSeparationOptions");
  check.GreaterEqual("nonzero_threshold", nonzero_threshold, 0.0);
  check.GreaterEqual("num_shape_samples", num_shape_samples, 1);
  check.GreaterEqual("num_shape_coeffs", num_shape_coeffs, 0);
  check.GreaterEqual("regressor_neighbours", regressor_neighbours, 1);
  check.GreaterEqual("regressor_ridge", regressor_ridge, 0.0);
}

namespace {

void CheckPartVertices(const SuprModel& full, const std::vector<int>& part_vertices) {
  if (part_vertices.empty()) throw InvalidArgument("SeparatePart: the part has no vertices");
  std::vector<char> seen(full.num_vertices(), 0);
  for (int v : part_vertices) {
    if (v < 0 || v >= full.num_vertices()) {
      throw InvalidArgument(
          fmt::format("SeparatePart: part vertex {} out of range [0, {})", v, full.num_vertices()));
    }
    if (seen[v]) throw InvalidArgument(fmt::format("SeparatePart: part vertex {} repeated", v));
    seen[v] = 1;
  }
}

// Standard normal from the raw engine output (Box-Muller): the same on every platform.
double Gaussian(std::mt19937& rng) {
  const double u1 = (rng() + 1.0) / 4294967297.0, u2 = rng() / 4294967296.0;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

// N x B matrix of beta ~ N(0, I) draws.
Eigen::MatrixXd SampleBetas(int num_samples, int num_coeffs, uint32_t seed) {
  std::mt19937 rng(seed);
  Eigen::MatrixXd betas(num_samples, num_coeffs);
  for (int n = 0; n < num_samples; ++n) {
    for (int b = 0; b < num_coeffs; ++b) betas(n, b) = Gaussian(rng);
  }
  return betas;
}

// Rows 3 v + axis of `full_rows` for the part vertices.
Eigen::MatrixXd PartRows(const Eigen::MatrixXd& full_rows, const std::vector<int>& part) {
  Eigen::MatrixXd rows(3 * part.size(), full_rows.cols());
  for (size_t i = 0; i < part.size(); ++i)
    rows.middleRows(3 * i, 3) = full_rows.middleRows(3 * part[i], 3);
  return rows;
}

void CopyStructure(const SuprModel& full, const std::vector<int>& part,
                   const std::vector<int>& joints, PartSeparation& out) {
  SuprModel& model = out.model;
  const int nv = static_cast<int>(part.size()), nj = static_cast<int>(joints.size());
  std::vector<int> part_of_full_joint(full.num_joints(), -1);
  for (int k = 0; k < nj; ++k) part_of_full_joint[joints[k]] = k;
  // Parents: nearest kept ancestor (joints are ascending, so parents stay first).
  model.parents.assign(nj, -1);
  for (int k = 0; k < nj; ++k) {
    int p = full.parents[joints[k]];
    while (p >= 0 && part_of_full_joint[p] < 0) p = full.parents[p];
    model.parents[k] = p < 0 ? -1 : part_of_full_joint[p];
    if (k > 0 && model.parents[k] < 0) {
      // A SUPR file has one root; eq. 5 gave joints of two unconnected chains.
      throw InvalidArgument(fmt::format(
          "SeparatePart: the part's joints (eq. 5) do not form one tree: joint {} ({}) has no "
          "kept ancestor, nor has joint {}, the part's root; a part model needs one root. The "
          "part's vertices have weights or pose correctives of unconnected chains: check the "
          "vertex list or raise nonzero_threshold",
          joints[k], static_cast<int>(full.joint_names.size()) == full.num_joints() ? full.joint_names[joints[k]] : "unnamed",
          joints[0]));
    }
    if (static_cast<int>(full.joint_names.size()) == full.num_joints()) {
      model.joint_names.push_back(full.joint_names[joints[k]]);
    }
  }
  model.v_template.resize(nv, 3);
  model.weights.resize(nv, nj);
  model.posedirs.resize(3 * nv, 4 * nj);
  double max_correction = 0.0;
  for (int i = 0; i < nv; ++i) {
    model.v_template.row(i) = full.v_template.row(part[i]);
    for (int k = 0; k < nj; ++k) {
      model.weights(i, k) = full.weights(part[i], joints[k]);
      model.posedirs.block(3 * i, 4 * k, 3, 4) =
          full.posedirs.block(3 * part[i], 4 * joints[k], 3, 4);
    }
    // Eq. 5 keeps every joint with a non-zero weight, so the sum is 1 up to round-off
    // (or up to the dropped sub-threshold weights when nonzero_threshold > 0).
    const double sum = model.weights.row(i).sum();
    if (!(sum > 0.0)) {
      throw NumericalError(fmt::format(
          "SeparatePart: part vertex {} (full {}) has no weight on a kept joint", i, part[i]));
    }
    max_correction = std::max(max_correction, std::abs(1.0 - sum));
    model.weights.row(i) /= sum;
  }
  out.summary.max_weight_renormalisation = max_correction;
  // Faces with three part corners, re-indexed.
  std::vector<int> part_of_full_vertex(full.num_vertices(), -1);
  for (int i = 0; i < nv; ++i) part_of_full_vertex[part[i]] = i;
  std::vector<Eigen::Vector3i> faces;
  for (int f = 0; f < full.num_faces(); ++f) {
    Eigen::Vector3i face;
    for (int c = 0; c < 3; ++c) face[c] = part_of_full_vertex[full.faces(f, c)];
    if (face.minCoeff() >= 0) faces.push_back(face);
  }
  model.faces.resize(static_cast<int>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) model.faces.row(f) = faces[f].transpose();
}

// Local shape space: PCA of the part vertices over the sampled shapes. The part's shaped
// vertices are T_p + S_p beta, so their sample covariance about the known mean T_p is
// S_p C S_p^T with C = betas^T betas / N; with C = L L^T its principal axes scaled by the
// standard deviation are the left singular vectors of M = S_p L times the singular values.
void FitShapeSpace(const Eigen::MatrixXd& part_shapedirs, const Eigen::MatrixXd& betas,
                   int num_keep, PartSeparation& out) {
  const int rows = static_cast<int>(part_shapedirs.rows());
  if (part_shapedirs.cols() == 0) {
    out.model.shapedirs.resize(rows, 0);
    return;
  }
  const Eigen::MatrixXd covariance = betas.transpose() * betas / static_cast<double>(betas.rows());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(covariance);
  const Eigen::MatrixXd root =
      eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  Eigen::BDCSVD<Eigen::MatrixXd> svd(part_shapedirs * root, Eigen::ComputeThinU);
  const Eigen::VectorXd& sigma = svd.singularValues();
  int rank = 0;
  while (rank < sigma.size() && sigma[rank] > 1e-7 * std::max(sigma[0], 1e-300)) ++rank;
  const int keep = std::min(num_keep, rank);
  out.model.shapedirs = svd.matrixU().leftCols(keep) * sigma.head(keep).asDiagonal();
  out.summary.shape_rank = rank;
  const double total = sigma.squaredNorm();
  out.summary.shape_variance_kept = total > 0 ? sigma.head(keep).squaredNorm() / total : 1.0;
}

// Local regressor for kept joint k, axis a: J = sum_v c_v x_v + b over its K nearest part
// vertices, c = 1/K + d, min sum_n (J_n - c . x_n - b)^2 + lambda |d|^2 over the samples.
void FitJointRow(const Eigen::MatrixXd& targets, const Eigen::MatrixXd& part_coords,
                 const std::vector<int>& neighbours, int row, int axis, double ridge,
                 Eigen::MatrixXd& regressor) {
  const int n = static_cast<int>(targets.rows()), k = static_cast<int>(neighbours.size());
  Eigen::MatrixXd x(n, k);
  for (int i = 0; i < k; ++i) x.col(i) = part_coords.col(3 * neighbours[i] + axis);
  const Eigen::VectorXd residual = targets.col(row) - x.rowwise().mean();
  const Eigen::RowVectorXd x_mean = x.colwise().mean();
  const Eigen::MatrixXd xc = x.rowwise() - x_mean;
  const Eigen::VectorXd rc = residual.array() - residual.mean();
  Eigen::MatrixXd normal = xc.transpose() * xc;
  const double scale = normal.trace() / k;
  Eigen::VectorXd d = Eigen::VectorXd::Zero(k);
  if (scale > 0.0) {
    normal.diagonal().array() += std::max(ridge, 1e-12) * scale;
    Eigen::LDLT<Eigen::MatrixXd> ldlt(normal);
    if (ldlt.info() != Eigen::Success) {
      throw NumericalError(fmt::format("SeparatePart: regressor system of row {} failed", row));
    }
    d = ldlt.solve(xc.transpose() * rc);
  }
  const double bias = residual.mean() - x_mean.dot(d);
  const int bias_col = static_cast<int>(regressor.cols()) - 1;
  for (int i = 0; i < k; ++i) regressor(row, 3 * neighbours[i] + axis) = 1.0 / k + d[i];
  regressor(row, bias_col) = bias;
}

void FitRegressor(const SuprModel& full, const std::vector<int>& part,
                  const std::vector<int>& joints, const Eigen::MatrixXd& betas,
                  const PartSeparationOptions& options, PartSeparation& out) {
  const int nv = static_cast<int>(part.size()), nj = static_cast<int>(joints.size());
  const int fv = full.num_vertices();
  // Kept joints' full rest positions as affine functions of beta: J(beta) = J0 + (R S) beta
  // (rows 3k + a of the kept joints only).
  Eigen::MatrixXd reg(3 * nj, 3 * fv);
  Eigen::VectorXd bias(3 * nj);
  for (int k = 0; k < nj; ++k) {
    reg.middleRows(3 * k, 3) = full.j_regressor.block(3 * joints[k], 0, 3, 3 * fv);
    bias.segment<3>(3 * k) = full.j_regressor.block(3 * joints[k], 3 * fv, 3, 1);
  }
  Eigen::VectorXd t_flat(3 * fv);
  for (int v = 0; v < fv; ++v) t_flat.segment<3>(3 * v) = full.v_template.row(v).transpose();
  // Regressors are sparse (a few vertices per joint): multiply with the sparse view.
  const Eigen::SparseMatrix<double> reg_sparse = reg.sparseView(1.0, 0.0);
  const Eigen::VectorXd j0 = reg_sparse * t_flat + bias;
  const Eigen::MatrixXd j_shape = reg_sparse * full.shapedirs;
  // Samples plus the mean shape: targets N x 3Jp, part coordinates N x 3Vp.
  Eigen::MatrixXd all_betas(betas.rows() + 1, betas.cols());
  all_betas << Eigen::RowVectorXd::Zero(betas.cols()), betas;
  const Eigen::MatrixXd part_dirs = PartRows(full.shapedirs, part);
  Eigen::RowVectorXd part_t(3 * nv);
  for (int i = 0; i < nv; ++i) part_t.segment<3>(3 * i) = full.v_template.row(part[i]);
  const Eigen::MatrixXd coords = (all_betas * part_dirs.transpose()).rowwise() + part_t;
  Eigen::MatrixXd targets(all_betas.rows(), 3 * nj);
  for (int k = 0; k < nj; ++k) {
    for (int a = 0; a < 3; ++a) {
      const int r = 3 * k + a;
      targets.col(r) = (all_betas * j_shape.row(r).transpose()).array() + j0[r];
    }
  }
  Eigen::MatrixXd& regressor = out.model.j_regressor;
  regressor = Eigen::MatrixXd::Zero(3 * nj, 3 * nv + 1);
  const int num_neighbours = std::min(options.regressor_neighbours, nv);
  std::vector<int> order(nv);
  for (int k = 0; k < nj; ++k) {
    const Eigen::Vector3d rest = j0.segment<3>(3 * k);
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + num_neighbours, order.end(),
                      [&](int a, int b) {
                        return (out.model.v_template.row(a).transpose() - rest).squaredNorm() <
                               (out.model.v_template.row(b).transpose() - rest).squaredNorm();
                      });
    const std::vector<int> neighbours(order.begin(), order.begin() + num_neighbours);
    for (int a = 0; a < 3; ++a) {
      FitJointRow(targets, coords, neighbours, 3 * k + a, a, options.regressor_ridge, regressor);
    }
  }
  // Refit error per sample and joint (Euclidean, mm).
  const Eigen::MatrixXd fitted = (coords * regressor.leftCols(3 * nv).transpose()).rowwise() +
                                 regressor.col(3 * nv).transpose();
  const Eigen::MatrixXd diff = fitted - targets;
  double sum_sq = 0.0, max_sq = 0.0, mean_max_sq = 0.0;
  for (int n = 0; n < diff.rows(); ++n) {
    for (int k = 0; k < nj; ++k) {
      const double sq = diff.row(n).segment<3>(3 * k).squaredNorm();
      if (n == 0) mean_max_sq = std::max(mean_max_sq, sq);
      sum_sq += sq;
      max_sq = std::max(max_sq, sq);
    }
  }
  out.summary.regressor_rms_mm = 1e3 * std::sqrt(sum_sq / std::max<double>(1.0, diff.rows() * nj));
  out.summary.regressor_max_mm = 1e3 * std::sqrt(max_sq);
  out.summary.regressor_mean_shape_max_mm = 1e3 * std::sqrt(mean_max_sq);
}

}  // namespace

std::vector<int> PartJointSet(const SuprModel& full, const std::vector<int>& part_vertices,
                              double nonzero_threshold) {
  std::vector<int> joints;
  for (int j = 0; j < full.num_joints(); ++j) {
    bool kept = false;
    for (size_t i = 0; i < part_vertices.size() && !kept; ++i) {
      const int v = part_vertices[i];
      kept = std::abs(full.weights(v, j)) > nonzero_threshold ||
             full.posedirs.block(3 * v, 4 * j, 3, 4).cwiseAbs().maxCoeff() > nonzero_threshold;
    }
    if (kept) joints.push_back(j);
  }
  return joints;
}

PartSeparation SeparatePartWithSummary(const SuprModel& full, const std::vector<int>& part_vertices,
                                       const PartSeparationOptions& options) {
  options.Check();
  ValidateSuprModel(full, "SeparatePart: full model");
  CheckPartVertices(full, part_vertices);
  PartSeparation out;
  const double thr = options.nonzero_threshold;
  const std::vector<int> joints = PartJointSet(full, part_vertices, thr);
  for (int j : joints) {
    bool by_weight = false, by_activation = false;
    for (int v : part_vertices) {
      by_weight = by_weight || std::abs(full.weights(v, j)) > thr;
      by_activation =
          by_activation || full.posedirs.block(3 * v, 4 * j, 3, 4).cwiseAbs().maxCoeff() > thr;
    }
    if (by_weight) out.summary.joints_by_weight.push_back(j);
    if (by_activation) out.summary.joints_by_activation.push_back(j);
  }
  if (joints.empty()) throw InvalidArgument("SeparatePart: no joint acts on the part");
  out.model.name = options.name;
  out.summary.full_joint_ids = joints;
  out.summary.num_part_vertices = static_cast<int>(part_vertices.size());
  CopyStructure(full, part_vertices, joints, out);
  out.summary.num_part_faces = out.model.num_faces();
  const Eigen::MatrixXd betas =
      SampleBetas(options.num_shape_samples, full.num_shape_coeffs(), options.seed);
  FitRegressor(full, part_vertices, joints, betas, options, out);
  FitShapeSpace(PartRows(full.shapedirs, part_vertices), betas, options.num_shape_coeffs, out);
  ValidateSuprModel(out.model, "SeparatePart: part model");
  FOOTSCAN_LOG_INFO("fitting",
                    "separated part '{}': {} vertices, {} faces, {} of {} joints, regressor "
                    "refit rms {:.4f} mm max {:.4f} mm, {} shape coefficients ({:.4f} of variance)",
                    options.name, part_vertices.size(), out.model.num_faces(), joints.size(),
                    full.num_joints(), out.summary.regressor_rms_mm, out.summary.regressor_max_mm,
                    out.model.num_shape_coeffs(), out.summary.shape_variance_kept);
  return out;
}

SuprModel SeparatePart(const SuprModel& full, const std::vector<int>& part_vertices,
                       const PartSeparationOptions& options) {
  return SeparatePartWithSummary(full, part_vertices, options).model;
}

std::string FormatKinematicTree(const SuprModel& model) {
  const int nj = model.num_joints();
  std::vector<std::vector<int>> children(nj);
  std::vector<int> roots;
  for (int j = 0; j < nj; ++j) {
    const int p = model.parents[j];
    (p >= 0 && p < nj ? children[p] : roots).push_back(j);
  }
  const bool named = static_cast<int>(model.joint_names.size()) == nj;
  std::string text;
  std::function<void(int, int)> print = [&](int j, int depth) {
    text += fmt::format("{}{} {}", std::string(2 * depth, ' '), j,
                        named ? model.joint_names[j] : fmt::format("joint_{}", j));
    text += model.parents[j] >= 0 ? fmt::format(" (parent {})\n", model.parents[j]) : " (root)\n";
    for (int c : children[j]) print(c, depth + 1);
  };
  for (int r : roots) print(r, 0);
  return text;
}

}  // namespace footscan
