#include "fitting/part_model.h"

#include "core/error.h"
#include "fitting/supr_forward.h"
#include "fitting/supr_io.h"
#include "fitting/supr_test_models.h"

#include <Eigen/QR>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

namespace footscan {
namespace {

constexpr int kJoints = 8;          // chain 0 (hip) .. 7 (toe), 0.1 m apart along -y
constexpr int kLevels = 36;         // vertex rings along the leg
constexpr int kRing = 8;            // vertices per ring
constexpr double kBone = 0.1;       // metres
constexpr double kPartY = -0.45;    // the part: vertices below this height
constexpr int kActivationOnly = 1;  // joint with posedirs but no weight on the part

// A leg-shaped chain model: joint j at y = -0.1 j; ring vertices between joints j and j+1
// are skinned by those two; posedirs only for skinning joints, plus joint kActivationOnly
// acting on one part vertex it has no weight on (eq. 5 must keep it).
SuprModel MakeChainModel() {
  std::mt19937 rng(7);
  auto uniform = [&]() { return rng() / 4294967296.0 * 2.0 - 1.0; };
  SuprModel m;
  m.name = "chain";
  const int nv = kLevels * kRing, nb = 6;
  for (int j = 0; j < kJoints; ++j) {
    m.parents.push_back(j - 1);
    m.joint_names.push_back("joint_" + std::to_string(j));
  }
  m.v_template.resize(nv, 3);
  m.weights = Eigen::MatrixXd::Zero(nv, kJoints);
  m.posedirs = Eigen::MatrixXd::Zero(3 * nv, 4 * kJoints);
  for (int l = 0; l < kLevels; ++l) {
    const double t = (kJoints - 1) * l / (kLevels - 1.0);  // position in bones
    const int j = std::min(static_cast<int>(t), kJoints - 2);
    const double s = t - j;
    for (int r = 0; r < kRing; ++r) {
      const int v = l * kRing + r;
      const double angle = 2.0 * M_PI * r / kRing;
      m.v_template.row(v) << 0.03 * std::cos(angle), -kBone * t, 0.03 * std::sin(angle);
      m.weights(v, j) = 1.0 - s;
      m.weights(v, j + 1) = s;
      for (int k : {j, j + 1}) {
        if (m.weights(v, k) == 0.0) continue;
        for (int e = 0; e < 12; ++e) m.posedirs(3 * v + e / 4, 4 * k + e % 4) = 0.002 * uniform();
      }
    }
  }
  const int activated = (kLevels - 2) * kRing;  // a vertex near the toe
  m.posedirs(3 * activated + 1, 4 * kActivationOnly + 2) = 0.001;
  m.shapedirs.resize(3 * nv, nb);
  for (int r = 0; r < 3 * nv; ++r) {
    for (int b = 0; b < nb; ++b) m.shapedirs(r, b) = 0.004 * uniform();
  }
  // Joint regressor: average of the ring closest to each joint.
  m.j_regressor = Eigen::MatrixXd::Zero(3 * kJoints, 3 * nv + 1);
  for (int j = 0; j < kJoints; ++j) {
    const int level = static_cast<int>(std::lround(j * (kLevels - 1.0) / (kJoints - 1)));
    for (int r = 0; r < kRing; ++r) {
      for (int a = 0; a < 3; ++a)
        m.j_regressor(3 * j + a, 3 * (level * kRing + r) + a) = 1.0 / kRing;
    }
  }
  m.faces.resize(2 * (kLevels - 1) * kRing, 3);
  int f = 0;
  for (int l = 0; l + 1 < kLevels; ++l) {
    for (int r = 0; r < kRing; ++r) {
      const int a = l * kRing + r, b = l * kRing + (r + 1) % kRing;
      m.faces.row(f++) << a, b, a + kRing;
      m.faces.row(f++) << b, b + kRing, a + kRing;
    }
  }
  return m;
}

std::vector<int> PartVertices(const SuprModel& m) {
  std::vector<int> part;
  for (int v = 0; v < m.num_vertices(); ++v) {
    if (m.v_template(v, 1) < kPartY) part.push_back(v);
  }
  return part;
}

TEST(PartModel, JointSetFollowsEquationFive) {
  const SuprModel full = MakeChainModel();
  const std::vector<int> part = PartVertices(full);
  const PartSeparation sep = SeparatePartWithSummary(full, part, {});
  // Weighted joints: the bones below y = -0.45 are 4-5 (partly), 5-6, 6-7: joints 4..7.
  EXPECT_EQ(sep.summary.joints_by_weight, (std::vector<int>{4, 5, 6, 7}));
  EXPECT_EQ(sep.summary.full_joint_ids, (std::vector<int>{1, 4, 5, 6, 7}));
  // Independent check per joint: kept iff a weight or an activation is non-zero.
  for (int j = 0; j < full.num_joints(); ++j) {
    bool acts = false;
    for (int v : part) {
      acts = acts || full.weights(v, j) != 0.0 ||
             full.posedirs.block(3 * v, 4 * j, 3, 4).cwiseAbs().maxCoeff() != 0.0;
    }
    const auto& kept = sep.summary.full_joint_ids;
    EXPECT_EQ(acts, std::find(kept.begin(), kept.end(), j) != kept.end()) << "joint " << j;
  }
  // Parents re-mapped to the nearest kept ancestor: 1 is root, 4 hangs off 1.
  EXPECT_EQ(sep.model.parents, (std::vector<int>{-1, 0, 1, 2, 3}));
  EXPECT_EQ(sep.model.joint_names[1], "joint_4");
  EXPECT_EQ(FormatKinematicTree(sep.model),
            "0 joint_1 (root)\n  1 joint_4 (parent 0)\n    2 joint_5 (parent 1)\n"
            "      3 joint_6 (parent 2)\n        4 joint_7 (parent 3)\n");
}

TEST(PartModel, WeightsPosedirsAndFacesAreRestricted) {
  const SuprModel full = MakeChainModel();
  const std::vector<int> part = PartVertices(full);
  const PartSeparation sep = SeparatePartWithSummary(full, part, {});
  const SuprModel& pm = sep.model;
  ASSERT_EQ(pm.num_vertices(), static_cast<int>(part.size()));
  const std::vector<int>& kept = sep.summary.full_joint_ids;
  for (size_t i = 0; i < part.size(); ++i) {
    EXPECT_NEAR(pm.weights.row(i).sum(), 1.0, 1e-12);
    for (size_t k = 0; k < kept.size(); ++k) {
      EXPECT_NEAR(pm.weights(i, k), full.weights(part[i], kept[k]), 1e-12);
      EXPECT_EQ(pm.posedirs.block(3 * i, 4 * k, 3, 4),
                full.posedirs.block(3 * part[i], 4 * kept[k], 3, 4));
    }
  }
  // Renormalisation only fixes round-off here: dropped joints have zero weight (eq. 5).
  EXPECT_LT(sep.summary.max_weight_renormalisation, 1e-12);
  // Faces: all triangles of the rings below the cut, every index in range.
  int expected = 0;
  for (int f = 0; f < full.num_faces(); ++f) {
    bool inside = true;
    for (int c = 0; c < 3; ++c) inside = inside && full.v_template(full.faces(f, c), 1) < kPartY;
    expected += inside;
  }
  EXPECT_EQ(pm.num_faces(), expected);
  EXPECT_GT(expected, 0);
  EXPECT_GE(pm.faces.minCoeff(), 0);
  EXPECT_LT(pm.faces.maxCoeff(), pm.num_vertices());
}

// Rotations of the part's joints only (others at rest), mean shape: the part model's
// vertices match the full model's part vertices. The only difference is the refit joints:
// with dJ the largest rest-joint error, v differs by at most sum_k |theta_k| * dJ (each
// A_i's translation error is sum over its chain of (R_parent - R_k) dJ_k, and
// |R_parent - R_k| = 2 sin(|theta_k| / 2) <= |theta_k|; weights sum to 1).
class PartPoses : public ::testing::TestWithParam<int> {};

TEST_P(PartPoses, ReproduceTheFullModel) {
  const SuprModel full = MakeChainModel();
  const std::vector<int> part = PartVertices(full);
  PartSeparationOptions options;
  options.regressor_neighbours = GetParam();
  const PartSeparation sep = SeparatePartWithSummary(full, part, options);
  const std::vector<int>& kept = sep.summary.full_joint_ids;
  std::mt19937 rng(3);
  double worst_mm = 0.0;
  for (int trial = 0; trial < 5; ++trial) {
    SuprParams full_params = SuprParams::Zero(full);
    SuprParams part_params = SuprParams::Zero(sep.model);
    double angle_sum = 0.0;
    for (size_t k = 0; k < kept.size(); ++k) {
      for (int a = 0; a < 3; ++a) {
        const double value = 0.6 * (rng() / 4294967296.0 * 2.0 - 1.0);
        full_params.pose[3 * kept[k] + a] = value;
        part_params.pose[3 * k + a] = value;
      }
      angle_sum += part_params.pose.segment<3>(3 * k).norm();
    }
    const SuprOutput f = SuprForward(full, full_params);
    const SuprOutput p = SuprForward(sep.model, part_params);
    double joint_error = 0.0;
    for (size_t k = 0; k < kept.size(); ++k) {
      joint_error =
          std::max(joint_error, (p.rest_joints.row(k) - f.rest_joints.row(kept[k])).norm());
    }
    EXPECT_LE(1e3 * joint_error, sep.summary.regressor_mean_shape_max_mm + 1e-9);
    double vertex_error = 0.0;
    for (size_t i = 0; i < part.size(); ++i) {
      vertex_error = std::max(vertex_error, (p.vertices.row(i) - f.vertices.row(part[i])).norm());
    }
    EXPECT_LE(vertex_error, angle_sum * joint_error + 1e-12) << "trial " << trial;
    worst_mm = std::max(worst_mm, 1e3 * vertex_error);
    EXPECT_LT(1e3 * vertex_error, GetParam() >= 6 ? 0.001 : 2.0) << "trial " << trial;
  }
  RecordProperty("max_vertex_error_mm", std::to_string(worst_mm));
  RecordProperty("mean_shape_joint_error_mm",
                 std::to_string(sep.summary.regressor_mean_shape_max_mm));
}

// K >= 6 neighbours span the chain's 6-dimensional shape space: the refit is exact; K = 2
// and 3 cannot, so the joints move and the vertex bound is exercised with real errors.
INSTANTIATE_TEST_SUITE_P(Neighbours, PartPoses, ::testing::Values(2, 3, 16));

TEST(PartModel, RegressorRefitAndShapeSpace) {
  const SuprModel full = MakeChainModel();
  const std::vector<int> part = PartVertices(full);
  const PartSeparation sep = SeparatePartWithSummary(full, part, {});
  // The chain's joints 4..7 are ring averages of part vertices: the refit is exact up to
  // the ridge; joint 1 lies far above the part and is refit from the nearest rings.
  EXPECT_LT(sep.summary.regressor_rms_mm, 0.01);
  EXPECT_LT(sep.summary.regressor_max_mm, 0.05);
  // Six full shape coefficients: the part space has rank 6 and keeps all of it.
  EXPECT_EQ(sep.summary.shape_rank, 6);
  EXPECT_EQ(sep.model.num_shape_coeffs(), 6);
  EXPECT_NEAR(sep.summary.shape_variance_kept, 1.0, 1e-12);
  // Any full-model shape of the part lies in the part space (least-squares residual ~ 0).
  Eigen::VectorXd beta(6);
  beta << 1.0, -2.0, 0.5, 0.3, -1.2, 2.0;
  const Eigen::VectorXd full_shape = full.shapedirs * beta;
  Eigen::VectorXd target(3 * part.size());
  for (size_t i = 0; i < part.size(); ++i)
    target.segment<3>(3 * i) = full_shape.segment<3>(3 * part[i]);
  const Eigen::VectorXd coeffs = sep.model.shapedirs.colPivHouseholderQr().solve(target);
  EXPECT_LT((sep.model.shapedirs * coeffs - target).cwiseAbs().maxCoeff(), 1e-10);
  // Truncation keeps the leading components.
  PartSeparationOptions options;
  options.num_shape_coeffs = 2;
  const PartSeparation small = SeparatePartWithSummary(full, part, options);
  EXPECT_EQ(small.model.num_shape_coeffs(), 2);
  EXPECT_GT(small.summary.shape_variance_kept, 2.0 / 6.0 - 0.1);
  EXPECT_LT(small.summary.shape_variance_kept, 1.0);
}

TEST(PartModel, SavesLoadsAndEvaluates) {
  const SuprModel full = MakeChainModel();
  PartSeparationOptions options;
  options.name = "chain-foot";
  const SuprModel part = SeparatePart(full, PartVertices(full), options);
  const std::filesystem::path path =
      std::filesystem::path(FOOTSCAN_BINARY_DIR) / "part_model_test_foot.npz";
  SaveSuprModel(path, part);
  const SuprModel loaded = LoadSuprModel(path);
  EXPECT_EQ(loaded.parents, part.parents);
  EXPECT_EQ(loaded.faces, part.faces);
  SuprParams params = SuprParams::Zero(loaded, loaded.num_shape_coeffs());
  params.pose.setConstant(0.2);
  params.betas.setConstant(0.5);
  const SuprOutput a = SuprEvaluator(loaded).Evaluate(params);
  const SuprOutput b = SuprForward(part, params);
  EXPECT_LT((a.vertices - b.vertices).cwiseAbs().maxCoeff(), 1e-12);
  std::filesystem::remove(path);
}

TEST(PartModel, RandomModelJointSetMatchesDefinition) {
  RandomSuprModelOptions ro;
  ro.num_vertices = 400;
  ro.num_joints = 20;
  ro.max_joints_per_vertex = 2;
  SuprModel full = MakeRandomSuprModel(ro);
  std::vector<int> part;
  for (int v = 0; v < ro.num_vertices; v += ro.num_joints) part.push_back(v);  // home joint 0
  const std::vector<int> joints = PartJointSet(full, part);
  ASSERT_LT(joints.size(), 20u);  // some joints must be absent for the test to mean anything
  for (int j = 0; j < full.num_joints(); ++j) {
    bool acts = false;
    for (int v : part) {
      acts = acts || full.weights(v, j) != 0.0 ||
             full.posedirs.block(3 * v, 4 * j, 3, 4).cwiseAbs().maxCoeff() != 0.0;
    }
    EXPECT_EQ(acts, std::find(joints.begin(), joints.end(), j) != joints.end()) << "joint " << j;
  }
  // Give an absent joint one tiny pose-corrective activation on one part vertex: eq. 5
  // must now keep it although its weight there is zero.
  int absent = 0;
  while (std::find(joints.begin(), joints.end(), absent) != joints.end()) ++absent;
  full.posedirs(3 * part[5] + 2, 4 * absent + 3) = 1e-9;
  const std::vector<int> with_activation = PartJointSet(full, part);
  EXPECT_EQ(with_activation.size(), joints.size() + 1);
  EXPECT_NE(std::find(with_activation.begin(), with_activation.end(), absent),
            with_activation.end());
  // A threshold above that activation drops it again.
  EXPECT_EQ(PartJointSet(full, part, 1e-8).size(), joints.size());
  const SuprModel pm = SeparatePart(full, part, {});
  EXPECT_EQ(pm.num_joints(), static_cast<int>(with_activation.size()));
  for (int k = 0; k < pm.num_joints(); ++k) EXPECT_LT(pm.parents[k], k);
}

// Fewer samples than shape coefficients: the sampled space has rank N, not B.
TEST(PartModel, ShapeRankIsLimitedBySamples) {
  const SuprModel full = MakeChainModel();
  PartSeparationOptions options;
  options.num_shape_samples = 4;
  const PartSeparation sep = SeparatePartWithSummary(full, PartVertices(full), options);
  EXPECT_EQ(sep.summary.shape_rank, 4);
  EXPECT_EQ(sep.model.num_shape_coeffs(), 4);
}

TEST(PartModel, RejectsBadInput) {
  const SuprModel full = MakeChainModel();
  EXPECT_THROW(SeparatePart(full, {}, {}), InvalidArgument);
  EXPECT_THROW(SeparatePart(full, {0, 0}, {}), InvalidArgument);
  EXPECT_THROW(SeparatePart(full, {full.num_vertices()}, {}), InvalidArgument);
  PartSeparationOptions options;
  options.regressor_neighbours = 0;
  EXPECT_THROW(SeparatePart(full, PartVertices(full), options), InvalidArgument);
}

}  // namespace
}  // namespace footscan
