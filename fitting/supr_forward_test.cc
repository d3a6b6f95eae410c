#include "fitting/supr_forward.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <random>

#include "fitting/supr_test_models.h"

namespace footscan {
namespace {

SuprModel SmallModel(uint32_t seed = 3) {
  return MakeRandomSuprModel({.num_vertices = 60, .num_joints = 6, .num_shape_coeffs = 5,
                              .seed = seed});
}

SuprParams RandomParams(const SuprModel& model, int num_betas, uint32_t seed,
                        double pose_scale = 0.6) {
  std::mt19937 rng(seed);
  auto symmetric = [&]() { return 2.0 * (rng() / 4294967296.0) - 1.0; };
  SuprParams params = SuprParams::Zero(model, num_betas);
  for (int i = 0; i < params.pose.size(); ++i) params.pose(i) = pose_scale * symmetric();
  for (int i = 0; i < params.betas.size(); ++i) params.betas(i) = 2.0 * symmetric();
  params.trans = Eigen::Vector3d(symmetric(), symmetric(), symmetric()) * 0.1;
  return params;
}

// An independent transcription of SUPR-FORMAT.md steps 1-8 with Eigen matrices and 4x4
// homogeneous transforms, used as the numeric reference.
struct Reference {
  Eigen::MatrixXd vertices;  // V x 3
  Eigen::MatrixXd joints;    // J x 3
};

Reference ReferenceForward(const SuprModel& m, const SuprParams& p) {
  const int nv = m.num_vertices(), nj = m.num_joints(), nb = static_cast<int>(p.betas.size());
  Eigen::VectorXd shaped(3 * nv);
  for (int v = 0; v < nv; ++v) {
    for (int a = 0; a < 3; ++a) {
      double sum = m.v_template(v, a);
      for (int b = 0; b < nb; ++b) sum += m.shapedirs(3 * v + a, b) * p.betas(b);
      shaped(3 * v + a) = sum;
    }
  }
  Eigen::VectorXd homogeneous(3 * nv + 1);
  homogeneous << shaped, 1.0;
  const Eigen::VectorXd rest = m.j_regressor * homogeneous;
  Eigen::VectorXd features(4 * nj);
  std::vector<Eigen::Matrix4d> local(nj, Eigen::Matrix4d::Identity());
  for (int j = 0; j < nj; ++j) {
    const Eigen::Vector3d theta = p.pose.segment<3>(3 * j);
    const double a = (theta + Eigen::Vector3d::Constant(1e-8)).norm();
    const Eigen::Vector3d n = theta / a;
    features.segment<4>(4 * j) << std::sin(a / 2) * n, std::cos(a / 2) - 1;
    const Eigen::Quaterniond q(std::cos(a / 2), std::sin(a / 2) * n.x(), std::sin(a / 2) * n.y(),
                               std::sin(a / 2) * n.z());
    local[j].topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
    Eigen::Vector3d offset = rest.segment<3>(3 * j);
    if (m.parents[j] >= 0) offset -= rest.segment<3>(3 * m.parents[j]);
    local[j].topRightCorner<3, 1>() = offset;
  }
  const Eigen::VectorXd posed = shaped + m.posedirs * features;
  std::vector<Eigen::Matrix4d> global(nj);
  for (int j = 0; j < nj; ++j) {
    global[j] = m.parents[j] < 0 ? local[j] : Eigen::Matrix4d(global[m.parents[j]] * local[j]);
  }
  Reference out;
  out.joints.resize(nj, 3);
  std::vector<Eigen::Matrix4d> skin(nj);
  for (int j = 0; j < nj; ++j) {
    out.joints.row(j) = (global[j].topRightCorner<3, 1>() + p.trans).transpose();
    Eigen::Vector4d rest_h;
    rest_h << rest.segment<3>(3 * j), 0.0;
    skin[j] = global[j];
    skin[j].col(3) -= global[j] * rest_h;
  }
  out.vertices.resize(nv, 3);
  for (int v = 0; v < nv; ++v) {
    Eigen::Matrix4d t = Eigen::Matrix4d::Zero();
    for (int j = 0; j < nj; ++j) t += m.weights(v, j) * skin[j];
    Eigen::Vector4d x;
    x << posed.segment<3>(3 * v), 1.0;
    out.vertices.row(v) = ((t * x).head<3>() + p.trans).transpose();
  }
  return out;
}

TEST(SuprForwardTest, RestPoseAndZeroShapeGiveTheTemplate) {
  const SuprModel model = SmallModel();
  const SuprOutput out = SuprForward(model, SuprParams::Zero(model, 5));
  EXPECT_LT((out.vertices - model.v_template).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((out.v_posed - model.v_template).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((out.joints - out.rest_joints).cwiseAbs().maxCoeff(), 1e-12);
  const SuprOutput fast = SuprEvaluator(model).Evaluate(SuprParams::Zero(model, 0));
  EXPECT_LT((fast.vertices - model.v_template).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(SuprForwardTest, FeaturesAreScalarLastQuaternionMinusIdentity) {
  const double theta[3] = {0.3, -0.2, 0.5};
  double rotation[9], features[4];
  SuprJointRotation(theta, rotation, features);
  const Eigen::Vector3d t(theta[0], theta[1], theta[2]);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(t.norm(), t.normalized()));
  // The 1e-8 offset changes the angle by about 1e-8 rad.
  EXPECT_NEAR(features[0], q.x(), 1e-8);
  EXPECT_NEAR(features[1], q.y(), 1e-8);
  EXPECT_NEAR(features[2], q.z(), 1e-8);
  EXPECT_NEAR(features[3], q.w() - 1.0, 1e-8);
  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> r(rotation);
  EXPECT_LT((r - q.toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(SuprForwardTest, PosedJointsFollowTheKinematicChain) {
  const SuprModel model = SmallModel();
  const SuprParams params = RandomParams(model, 5, 11);
  const SuprOutput out = SuprForward(model, params);
  // Joint positions from Rodrigues rotations composed along the tree.
  std::vector<Eigen::Matrix3d> global(model.num_joints());
  for (int j = 0; j < model.num_joints(); ++j) {
    const Eigen::Vector3d theta = params.pose.segment<3>(3 * j);
    const Eigen::Matrix3d r = Eigen::AngleAxisd(theta.norm(), theta.normalized()).matrix();
    const int p = model.parents[j];
    if (p < 0) {
      global[j] = r;
      EXPECT_LT((out.joints.row(j) - out.rest_joints.row(j) - params.trans.transpose()).norm(),
                1e-12);
      continue;
    }
    global[j] = global[p] * r;
    const Eigen::Vector3d expected =
        out.joints.row(p).transpose() +
        global[p] * (out.rest_joints.row(j) - out.rest_joints.row(p)).transpose();
    // Tolerance: the reference's 1e-8 angle offset times bone lengths of ~0.05 m.
    EXPECT_LT((out.joints.row(j).transpose() - expected).norm(), 1e-8) << "joint " << j;
  }
}

TEST(SuprForwardTest, RotatingOneJointMovesOnlyTheVerticesItSkins) {
  const SuprModel model = SmallModel(5);
  const int nj = model.num_joints();
  for (int joint = 0; joint < nj; ++joint) {
    // The joint's subtree: rotating it moves everything the subtree skins.
    std::vector<bool> in_subtree(nj, false);
    in_subtree[joint] = true;
    for (int j = joint + 1; j < nj; ++j) in_subtree[j] = in_subtree[model.parents[j]];
    SuprParams params = SuprParams::Zero(model);
    params.pose.segment<3>(3 * joint) << 0.4, -0.3, 0.2;
    const SuprOutput out = SuprForward(model, params);
    for (int v = 0; v < model.num_vertices(); ++v) {
      double subtree_weight = 0;
      for (int j = 0; j < nj; ++j) subtree_weight += in_subtree[j] ? model.weights(v, j) : 0.0;
      const bool correctives = model.posedirs.block(3 * v, 4 * joint, 3, 4).norm() > 0;
      const double moved = (out.vertices.row(v) - model.v_template.row(v)).norm();
      if (subtree_weight == 0 && !correctives) {
        EXPECT_LT(moved, 1e-15) << "joint " << joint << " vertex " << v;
      } else if (subtree_weight > 0.05) {
        EXPECT_GT(moved, 1e-5) << "joint " << joint << " vertex " << v;
      }
    }
  }
}

TEST(SuprForwardTest, AgreesWithAnIndependentReference) {
  for (uint32_t seed = 1; seed <= 4; ++seed) {
    const SuprModel model = MakeRandomSuprModel(
        {.num_vertices = 120, .num_joints = 13, .num_shape_coeffs = 8, .seed = seed});
    const SuprParams params = RandomParams(model, 6, 100 + seed, 1.2);
    const Reference ref = ReferenceForward(model, params);
    const SuprOutput out = SuprForward(model, params);
    EXPECT_LT((out.vertices - ref.vertices).cwiseAbs().maxCoeff(), 1e-10) << seed;
    EXPECT_LT((out.joints - ref.joints).cwiseAbs().maxCoeff(), 1e-10) << seed;
    const SuprOutput fast = SuprEvaluator(model).Evaluate(params);
    EXPECT_LT((fast.vertices - ref.vertices).cwiseAbs().maxCoeff(), 1e-10) << seed;
  }
}

TEST(SuprForwardTest, FastPathAgreesWithTemplatePath) {
  const SuprModel model = MakeRandomSuprModel(
      {.num_vertices = 400, .num_joints = 13, .num_shape_coeffs = 16, .posedirs_fraction = 0.5,
       .seed = 9});
  const SuprEvaluator evaluator(model);
  EXPECT_LE(evaluator.stats().max_joints_per_vertex, 4);
  EXPECT_LT(evaluator.stats().posedirs_nonzeros, model.posedirs.size() / 2);
  SuprWorkspace workspace;
  SuprOutput fast;
  for (uint32_t seed = 0; seed < 5; ++seed) {
    // Alternate shapes so the shape cache is both used and invalidated.
    const SuprParams params = RandomParams(model, seed % 2 ? 16 : 3, 20 + seed / 2);
    evaluator.Evaluate(params, workspace, fast);
    const SuprOutput slow = SuprForward(model, params);
    EXPECT_LT((fast.vertices - slow.vertices).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((fast.joints - slow.joints).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((fast.v_shaped - slow.v_shaped).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((fast.v_posed - slow.v_posed).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((fast.rest_joints - slow.rest_joints).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(SuprForwardTest, FastPathReusesCallerBuffers) {
  const SuprModel model = SmallModel();
  const SuprEvaluator evaluator(model);
  SuprWorkspace workspace;
  SuprOutput out;
  evaluator.Evaluate(RandomParams(model, 5, 1), workspace, out);
  const double* vertices = out.vertices.data();
  const double* shaped = workspace.v_shaped.data();
  evaluator.Evaluate(RandomParams(model, 5, 2), workspace, out);
  EXPECT_EQ(out.vertices.data(), vertices);
  EXPECT_EQ(workspace.v_shaped.data(), shaped);
}

TEST(SuprForwardTest, BatchEqualsSingleFrames) {
  const SuprModel model = SmallModel();
  const SuprEvaluator evaluator(model);
  std::vector<SuprParams> frames;
  for (uint32_t i = 0; i < 40; ++i) frames.push_back(RandomParams(model, 3, 50 + i));
  std::vector<SuprOutput> outputs;
  evaluator.EvaluateBatch(frames, outputs);
  ASSERT_EQ(outputs.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const SuprOutput single = evaluator.Evaluate(frames[i]);
    EXPECT_EQ((outputs[i].vertices - single.vertices).cwiseAbs().maxCoeff(), 0.0) << i;
  }
}

// Rest-pose offsets (the deformation network's, paper Eq. 6) are added to v_posed before
// skinning: both paths agree, v_posed moves by exactly the offsets, and a vertex skinned by one
// joint moves by that joint's rotation of its offset.
TEST(SuprForwardTest, RestOffsetsAreAddedBeforeSkinning) {
  const SuprModel model = SmallModel(4);
  SuprParams params = RandomParams(model, 3, 31);
  const SuprOutput plain = SuprForward(model, params);
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0.0, 0.005);
  params.rest_offsets.resize(model.num_vertices(), 3);
  for (int i = 0; i < params.rest_offsets.size(); ++i) params.rest_offsets.data()[i] = noise(rng);
  const SuprOutput slow = SuprForward(model, params);
  const SuprOutput fast = SuprEvaluator(model).Evaluate(params);
  EXPECT_LT((fast.vertices - slow.vertices).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((slow.v_posed - plain.v_posed - params.rest_offsets).cwiseAbs().maxCoeff(), 1e-15);
  for (int v = 0; v < model.num_vertices(); ++v) {
    Eigen::Matrix3d blended = Eigen::Matrix3d::Zero();
    for (int j = 0; j < model.num_joints(); ++j) {
      blended += model.weights(v, j) * slow.joint_transforms[j].leftCols<3>();
    }
    const Eigen::Vector3d expected = blended * params.rest_offsets.row(v).transpose();
    EXPECT_LT((slow.vertices.row(v) - plain.vertices.row(v) - expected.transpose()).norm(), 1e-12);
  }
  params.rest_offsets = VertexMatrix::Zero(3, 3);
  EXPECT_THROW(SuprForward(model, params), InvalidArgument);
  EXPECT_THROW(SuprEvaluator(model).Evaluate(params), InvalidArgument);
}

TEST(SuprForwardTest, WrongSizesAreRejected) {
  const SuprModel model = SmallModel();
  SuprParams params = SuprParams::Zero(model);
  params.pose.resize(5);
  EXPECT_THROW(SuprForward(model, params), InvalidArgument);
  EXPECT_THROW(SuprEvaluator(model).Evaluate(params), InvalidArgument);
  params = SuprParams::Zero(model);
  params.betas = Eigen::VectorXd::Zero(model.num_shape_coeffs() + 1);
  EXPECT_THROW(SuprForward(model, params), InvalidArgument);
  EXPECT_THROW(SuprEvaluator(model).Evaluate(params), InvalidArgument);
}

// Jacobians of the jet path against central differences of the double path.
TEST(SuprForwardTest, JetJacobiansMatchNumericDifferentiation) {
  const SuprModel model = MakeRandomSuprModel(
      {.num_vertices = 20, .num_joints = 4, .num_shape_coeffs = 3, .seed = 4});
  constexpr int kNumPose = 12, kNumBetas = 3, kNumParams = kNumPose + kNumBetas + 3;
  using Jet = ceres::Jet<double, kNumParams>;
  // Include the rest pose of joint 0: the 1e-8 offset keeps the features differentiable.
  SuprParams params = RandomParams(model, kNumBetas, 77);
  params.pose.head<3>().setZero();
  std::vector<Jet> pose(kNumPose), betas(kNumBetas), trans(3);
  for (int i = 0; i < kNumPose; ++i) pose[i] = Jet(params.pose(i), i);
  for (int i = 0; i < kNumBetas; ++i) betas[i] = Jet(params.betas(i), kNumPose + i);
  for (int i = 0; i < 3; ++i) trans[i] = Jet(params.trans(i), kNumPose + kNumBetas + i);
  const SuprOutputT<Jet> jets = SuprForward<Jet>(model, pose, betas, trans);

  auto perturbed = [&](int k, double h) {
    SuprParams p = params;
    if (k < kNumPose) {
      p.pose(k) += h;
    } else if (k < kNumPose + kNumBetas) {
      p.betas(k - kNumPose) += h;
    } else {
      p.trans(k - kNumPose - kNumBetas) += h;
    }
    return SuprForward(model, p);
  };
  const double h = 1e-6;
  double worst = 0;
  for (int k = 0; k < kNumParams; ++k) {
    const SuprOutput plus = perturbed(k, h), minus = perturbed(k, -h);
    for (int v = 0; v < model.num_vertices(); ++v) {
      for (int a = 0; a < 3; ++a) {
        const double numeric = (plus.vertices(v, a) - minus.vertices(v, a)) / (2 * h);
        worst = std::max(worst, std::abs(jets.vertices(v, a).v[k] - numeric));
        EXPECT_NEAR(jets.vertices(v, a).a, SuprForward(model, params).vertices(v, a), 1e-15);
      }
    }
    for (int j = 0; j < model.num_joints(); ++j) {
      for (int a = 0; a < 3; ++a) {
        const double numeric = (plus.joints(j, a) - minus.joints(j, a)) / (2 * h);
        worst = std::max(worst, std::abs(jets.joints(j, a).v[k] - numeric));
      }
    }
  }
  // Central differences with h = 1e-6 on values of ~0.1 m: error ~1e-9 (truncation + rounding).
  EXPECT_LT(worst, 1e-7);
}

TEST(SuprForwardTest, WorldFromModelRotationPutsTheFootOnTheGlass) {
  const Eigen::Matrix3d world_from_model = WorldFromModelRotation();
  EXPECT_LT((world_from_model * world_from_model.transpose() - Eigen::Matrix3d::Identity()).norm(),
            1e-15);
  EXPECT_DOUBLE_EQ(world_from_model.determinant(), 1.0);
  // Model y (up) -> world z (up); model z (heel to toe) -> world x (heel to toe).
  EXPECT_EQ(world_from_model * Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ());
  EXPECT_EQ(world_from_model * Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  EXPECT_EQ(world_from_model * Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());
}

}  // namespace
}  // namespace footscan
