#include "fitting/fit_costs.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "core/error.h"
#include "fitting/supr_test_models.h"

namespace footscan {
namespace {

SuprModel SmallModel() {
  RandomSuprModelOptions options;
  options.num_vertices = 40;
  options.num_joints = 13;
  options.num_shape_coeffs = 6;
  return MakeRandomSuprModel(options);
}

FootFitParams RandomParams(const SuprModel& model, int nb, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  FootFitParams p = FootFitParams::Zero(model, nb);
  for (int i = 0; i < 3; ++i) p.rotation[i] = u(rng), p.translation[i] = 0.1 * u(rng);
  for (int i = 0; i < p.pose.size(); ++i) p.pose[i] = u(rng);
  for (int i = 0; i < nb; ++i) p.betas[i] = 3 * u(rng);
  return p;
}

// Compares a cost's Jacobians with central differences of its residuals, per entry:
// |analytic - numeric| <= tolerance * max(1, |numeric|).
void ExpectJacobianMatchesCentralDifferences(const ceres::CostFunction& cost,
                                             std::vector<const double*> parameters, double step,
                                             double tolerance) {
  const int m = cost.num_residuals();
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  std::vector<std::vector<double>> jacobians(sizes.size());
  std::vector<double*> jacobian_ptrs;
  for (size_t b = 0; b < sizes.size(); ++b) {
    jacobians[b].resize(static_cast<size_t>(m * sizes[b]));
    jacobian_ptrs.push_back(jacobians[b].data());
  }
  std::vector<double> residuals(m), plus(m), minus(m);
  ASSERT_TRUE(cost.Evaluate(parameters.data(), residuals.data(), jacobian_ptrs.data()));
  for (size_t b = 0; b < sizes.size(); ++b) {
    std::vector<double> block(parameters[b], parameters[b] + sizes[b]);
    const double* original = parameters[b];
    parameters[b] = block.data();
    for (int k = 0; k < sizes[b]; ++k) {
      const double x = block[k];
      block[k] = x + step;
      ASSERT_TRUE(cost.Evaluate(parameters.data(), plus.data(), nullptr));
      block[k] = x - step;
      ASSERT_TRUE(cost.Evaluate(parameters.data(), minus.data(), nullptr));
      block[k] = x;
      for (int i = 0; i < m; ++i) {
        const double numeric = (plus[i] - minus[i]) / (2 * step);
        const double analytic = jacobians[b][static_cast<size_t>(i * sizes[b] + k)];
        ASSERT_NEAR(analytic, numeric, tolerance * std::max(1.0, std::abs(numeric)))
            << "block " << b << " parameter " << k << " residual " << i;
      }
    }
    parameters[b] = original;
  }
}

// Robust data rows, and glass rows on both sides of the hinge, against central differences.
TEST(FitCosts, SurfaceCostMatchesNumericDifferentiation) {
  const SuprModel model = SmallModel();
  const int nb = 4;
  FootFitParams p = RandomParams(model, nb, 7);
  const VertexMatrix world = FootWorldVertices(SuprEvaluator(model), p);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.004);
  std::vector<SurfaceRow> rows;
  for (int v = 0; v + 2 < model.num_vertices(); v += 3) {
    SurfaceRow row;
    const Eigen::Vector3d n = Eigen::Vector3d(noise(rng), noise(rng), 0.01).normalized();
    row.vertices = {v, v + 1, v + 2};
    row.coefficients = {0.2 * n, 0.5 * n, 0.3 * n};
    const Eigen::Vector3d target = 0.2 * world.row(v) + 0.5 * world.row(v + 1) + 0.3 * world.row(v + 2);
    row.offset = n.dot(target) + noise(rng) * (v % 2 ? 1.0 : 3.0);  // some beyond the scale
    row.weight = 10.0;
    rows.push_back(row);
    SurfaceRow glass;
    glass.kind = SurfaceRow::Kind::kGlass;
    glass.vertices = {v};
    glass.coefficients = {Eigen::Vector3d::UnitZ()};
    glass.offset = world(v, 2) + (v % 2 ? 0.01 : -0.01);  // below / above the glass
    glass.weight = 5.0;
    rows.push_back(glass);
  }
  const FootSurfaceCost cost(model, std::make_shared<SuprEvaluator>(model), rows, nb, 0.004);
  std::vector<const double*> parameters = {p.rotation.data(), p.translation.data(), p.pose.data(),
                                           p.betas.data()};
  // Central differences, step 1e-7; tolerance 1e-5 of max(1, |derivative|).
  ExpectJacobianMatchesCentralDifferences(cost, parameters, 1e-7, 1e-5);
}

// The analytic vertex Jacobian equals the Jet (automatic differentiation) one, every block
// and with subsets of blocks active, with and without rest offsets: |difference| <= 1e-10 of
// max(1, |entry|) (both exact up to rounding).
TEST(FitCosts, AnalyticVertexJacobianEqualsAutomaticDifferentiation) {
  const SuprModel model = SmallModel();
  const FootVertexJacobian analytic(model);
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, 0.003);
  VertexMatrix offsets(model.num_vertices(), 3);
  for (int i = 0; i < offsets.size(); ++i) offsets.data()[i] = noise(rng);
  const bool subsets[3][4] = {{true, true, true, true}, {false, false, true, false},
                              {true, false, false, true}};
  for (int seed = 0; seed < 3; ++seed) {
    const FootFitParams p = RandomParams(model, 2 + seed, 20 + static_cast<uint32_t>(seed));
    for (const auto& active : subsets) {
      const VertexMatrix* with_offsets = &offsets;
      for (const VertexMatrix* rest : {static_cast<const VertexMatrix*>(nullptr), with_offsets}) {
        VertexMatrix x_jet, x_analytic;
        Eigen::MatrixXd j_jet;
        RowMajorMatrix j_analytic;
        FootWorldVerticesJacobian(model, p, active, &x_jet, &j_jet, rest);
        analytic.Evaluate(p, active, &x_analytic, &j_analytic, rest);
        ASSERT_EQ(j_analytic.rows(), j_jet.rows());
        ASSERT_EQ(j_analytic.cols(), j_jet.cols());
        EXPECT_LT((x_analytic - x_jet).cwiseAbs().maxCoeff(), 1e-12);
        for (Eigen::Index r = 0; r < j_jet.rows(); ++r) {
          for (Eigen::Index c = 0; c < j_jet.cols(); ++c) {
            ASSERT_NEAR(j_analytic(r, c), j_jet(r, c), 1e-10 * std::max(1.0, std::abs(j_jet(r, c))))
                << "seed " << seed << " row " << r << " column " << c;
          }
        }
      }
    }
  }
}

TEST(FitCosts, RobustResidualIsCauchy) {
  const double c = 0.004;
  for (double e : {-0.02, -0.003, 1e-9, 0.001, 0.05}) {
    double psi, dpsi;
    FootSurfaceCost::Robust(e, c, &psi, &dpsi);
    EXPECT_NEAR(psi * psi, c * c * std::log1p(e * e / (c * c)), 1e-15) << e;
    double psi_h, psi_l, unused;
    FootSurfaceCost::Robust(e + 1e-9, c, &psi_h, &unused);
    FootSurfaceCost::Robust(e - 1e-9, c, &psi_l, &unused);
    EXPECT_NEAR(dpsi, (psi_h - psi_l) / 2e-9, 1e-5) << e;
  }
}

TEST(FitCosts, JointLimitsAreZeroInsideAndLinearOutside) {
  const SuprModel model = SmallModel();
  Eigen::VectorXd low = Eigen::VectorXd::Constant(36, -0.5), high = Eigen::VectorXd::Constant(36, 0.4);
  std::unique_ptr<ceres::CostFunction> cost(JointLimitCost::Create(low, high, 2.0));
  Eigen::VectorXd pose = Eigen::VectorXd::Zero(36);
  pose[0] = 0.6;   // 0.2 over
  pose[1] = -0.8;  // 0.3 under
  pose[2] = 0.1;   // inside
  const double* parameters[] = {pose.data()};
  Eigen::VectorXd residuals(36);
  ASSERT_TRUE(cost->Evaluate(parameters, residuals.data(), nullptr));
  EXPECT_NEAR(residuals[0], 0.4, 1e-12);
  EXPECT_NEAR(residuals[1], -0.6, 1e-12);
  EXPECT_EQ(residuals[2], 0.0);
  pose[3] = 0.4 + 1e-3;  // just outside, away from the kink
  ExpectJacobianMatchesCentralDifferences(*cost, {pose.data()}, 1e-7, 1e-6);
}

TEST(FitCosts, BadRowsAreRejected) {
  const SuprModel model = SmallModel();
  SurfaceRow row;
  row.vertices = {model.num_vertices()};
  row.coefficients = {Eigen::Vector3d::UnitZ()};
  EXPECT_THROW(FootSurfaceCost(model, std::make_shared<SuprEvaluator>(model), {row}, 0, 0.004),
               InvalidArgument);
  EXPECT_THROW(FootSurfaceCost(model, std::make_shared<SuprEvaluator>(model), {}, 0, 0.004),
               InvalidArgument);
}


// The deformer stage's constant rest-pose offsets: the cost's Jacobians still match central
// differences, and the offsets move the world vertices by the skinning rotation of each vertex
// (residuals change by the rows' coefficients times those displacements).
TEST(FitCosts, SurfaceCostWithRestOffsetsMatchesNumericDifferentiation) {
  const SuprModel model = SmallModel();
  const int nb = 3;
  FootFitParams p = RandomParams(model, nb, 11);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.003);
  VertexMatrix offsets(model.num_vertices(), 3);
  for (int i = 0; i < offsets.size(); ++i) offsets.data()[i] = noise(rng);
  const SuprEvaluator evaluator(model);
  const VertexMatrix plain = FootWorldVertices(evaluator, p);
  const VertexMatrix moved = FootWorldVertices(evaluator, p, &offsets);
  // |x(offsets) - x| = |T_v delta_v| with T_v's 3x3 a blend of rotations: close to |delta_v|.
  for (int v = 0; v < model.num_vertices(); ++v) {
    const double shift = (moved.row(v) - plain.row(v)).norm();
    EXPECT_NEAR(shift, offsets.row(v).norm(), 0.5 * offsets.row(v).norm() + 1e-12) << v;
  }
  std::vector<SurfaceRow> rows;
  for (int v = 0; v < model.num_vertices(); ++v) {
    SurfaceRow row;
    row.vertices = {v};
    row.coefficients = {Eigen::Vector3d(0.3, -0.2, 0.9).normalized()};
    row.offset = row.coefficients[0].dot(plain.row(v).transpose()) + noise(rng);
    row.weight = 4.0;
    rows.push_back(row);
  }
  const FootSurfaceCost with(model, std::make_shared<SuprEvaluator>(model), rows, nb, 0.004,
                             offsets);
  std::vector<const double*> parameters = {p.rotation.data(), p.translation.data(), p.pose.data(),
                                           p.betas.data()};
  ExpectJacobianMatchesCentralDifferences(with, parameters, 1e-7, 1e-5);
  // The Jet path (with Jacobians) and the evaluator path (without) see the same offsets.
  std::vector<double> r_plain(rows.size()), r_jet(rows.size());
  ASSERT_TRUE(with.Evaluate(parameters.data(), r_plain.data(), nullptr));
  std::vector<std::vector<double>> jac(4);
  std::vector<double*> jac_ptrs;
  for (int b = 0; b < 4; ++b) {
    jac[b].resize(rows.size() * static_cast<size_t>(with.parameter_block_sizes()[b]));
    jac_ptrs.push_back(jac[b].data());
  }
  ASSERT_TRUE(with.Evaluate(parameters.data(), r_jet.data(), jac_ptrs.data()));
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_NEAR(r_plain[i], r_jet[i], 1e-12);
  EXPECT_THROW(FootSurfaceCost(model, std::make_shared<SuprEvaluator>(model), rows, nb, 0.004,
                               VertexMatrix::Zero(5, 3)),
               InvalidArgument);
}
}  // namespace
}  // namespace footscan
