// Part models separated from the synthetic full body (10475 vertices, 75 joints, SUPR's tree;
// fitting/supr_test_body.h): the joint set follows eq. 5 exactly, the right foot gets
// SUPR-Foot's 13 joints, and part poses reproduce the full model within the bound the
// regressor refit implies.
#include <Eigen/QR>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/error.h"
#include "fitting/part_model.h"
#include "fitting/part_region.h"
#include "fitting/supr_forward.h"
#include "fitting/supr_test_body.h"

namespace footscan {
namespace {

const SuprModel& Body() {
  static const SuprModel body = MakeSuprTestBody();
  return body;
}

std::vector<int> RegionOf(const SuprModel& m, BodyPart part) {
  return VerticesSkinnedBelow(m, PartRootJoint(m, part));
}

// Eq. 4 evaluated independently: does joint j have a non-zero weight (or activation) on the part?
bool HasWeight(const SuprModel& m, const std::vector<int>& part, int j) {
  for (int v : part) {
    if (m.weights(v, j) != 0.0) return true;
  }
  return false;
}
bool HasActivation(const SuprModel& m, const std::vector<int>& part, int j) {
  for (int v : part) {
    if (m.posedirs.block(3 * v, 4 * j, 3, 4).cwiseAbs().maxCoeff() != 0.0) return true;
  }
  return false;
}

class BodyParts : public ::testing::TestWithParam<BodyPart> {};

TEST_P(BodyParts, JointSetFollowsEquationFive) {
  const SuprModel& full = Body();
  const std::vector<int> part = RegionOf(full, GetParam());
  const std::vector<int> joints = PartJointSet(full, part);
  for (int j = 0; j < full.num_joints(); ++j) {
    const bool acts = HasWeight(full, part, j) || HasActivation(full, part, j);
    EXPECT_EQ(acts, std::find(joints.begin(), joints.end(), j) != joints.end())
        << BodyPartName(GetParam()) << " joint " << j << " " << full.joint_names[j];
  }
  EXPECT_LT(joints.size(), 30u);  // a part keeps a small subset of the 75 joints
}

TEST_P(BodyParts, PosesOfThePartsJointsReproduceTheFullModel) {
  const SuprModel& full = Body();
  const std::vector<int> part = RegionOf(full, GetParam());
  const PartSeparation sep = SeparatePartWithSummary(full, part, {});
  const std::vector<int>& kept = sep.summary.full_joint_ids;
  std::mt19937 rng(5);
  auto uniform = [&]() { return rng() / 4294967296.0 * 2.0 - 1.0; };
  double worst_mm = 0.0, worst_joint_mm = 0.0;
  for (int trial = 0; trial < 4; ++trial) {
    // Trials 0-1 at the mean shape, 2-3 with a full-model shape and its part coordinates.
    SuprParams full_params = SuprParams::Zero(full, full.num_shape_coeffs());
    SuprParams part_params = SuprParams::Zero(sep.model, sep.model.num_shape_coeffs());
    if (trial >= 2) {
      for (int b = 0; b < full.num_shape_coeffs(); ++b) full_params.betas[b] = 1.5 * uniform();
      const Eigen::VectorXd full_shape = full.shapedirs * full_params.betas;
      Eigen::VectorXd target(3 * part.size());
      for (size_t i = 0; i < part.size(); ++i)
        target.segment<3>(3 * i) = full_shape.segment<3>(3 * part[i]);
      part_params.betas = sep.model.shapedirs.colPivHouseholderQr().solve(target);
      // The part space spans the full model's shapes of the part (rank B, all kept).
      ASSERT_LT((sep.model.shapedirs * part_params.betas - target).cwiseAbs().maxCoeff(), 1e-9);
    }
    double angle_sum = 0.0;
    for (size_t k = 0; k < kept.size(); ++k) {
      for (int a = 0; a < 3; ++a) {
        const double value = 0.5 * uniform();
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
    if (trial < 2) {
      EXPECT_LE(1e3 * joint_error, sep.summary.regressor_mean_shape_max_mm + 1e-9) << "trial " << trial;
    }
    double vertex_error = 0.0;
    for (size_t i = 0; i < part.size(); ++i) {
      vertex_error = std::max(vertex_error, (p.vertices.row(i) - f.vertices.row(part[i])).norm());
    }
    // Docs/models.md: |dv| <= sum_k |theta_k| * max_k |dJ_k| (weights sum to 1).
    EXPECT_LE(vertex_error, angle_sum * joint_error + 1e-9) << "trial " << trial;
    worst_mm = std::max(worst_mm, 1e3 * vertex_error);
    worst_joint_mm = std::max(worst_joint_mm, 1e3 * joint_error);
  }
  // Measured on this body (docs/models.md): well under a millimetre.
  EXPECT_LT(worst_mm, 1.0) << BodyPartName(GetParam());
  RecordProperty("max_vertex_error_mm", std::to_string(worst_mm));
  RecordProperty("max_joint_error_mm", std::to_string(worst_joint_mm));
  RecordProperty("regressor_rms_mm", std::to_string(sep.summary.regressor_rms_mm));
  RecordProperty("regressor_max_mm", std::to_string(sep.summary.regressor_max_mm));
  RecordProperty("part_vertices", static_cast<int>(part.size()));
  RecordProperty("part_joints", static_cast<int>(kept.size()));
}

INSTANTIATE_TEST_SUITE_P(Parts, BodyParts,
                         ::testing::Values(BodyPart::kFootRight, BodyPart::kFootLeft,
                                           BodyPart::kHandRight, BodyPart::kHead),
                         [](const ::testing::TestParamInfo<BodyPart>& test) {
                           std::string name(BodyPartName(test.param));
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

// The right foot keeps SUPR-Foot's 13 joints (SUPR-FORMAT.md): the knee as root (by its
// weight on the top of the foot), the ankle, the ball and ten toe joints.
TEST(PartModelBody, RightFootHasSuprFootsJoints) {
  const SuprModel& full = Body();
  const PartSeparation sep =
      SeparatePartWithSummary(full, RegionOf(full, BodyPart::kFootRight), {});
  std::vector<int> expected = {5, 8, 11};
  for (int j = 65; j < 75; ++j) expected.push_back(j);
  EXPECT_EQ(sep.summary.full_joint_ids, expected);
  const std::string tree = FormatKinematicTree(sep.model);
  EXPECT_EQ(tree.substr(0, tree.find("right_toe1_distal")),
            "0 right_knee (root)\n  1 right_ankle (parent 0)\n    2 right_foot (parent 1)\n"
            "      3 right_toe1_proximal (parent 2)\n        4 ");
  EXPECT_EQ(sep.model.parents,
            (std::vector<int>{-1, 0, 1, 2, 3, 2, 5, 2, 7, 2, 9, 2, 11}));
  // Foot-sized: a few hundred vertices, a closed sole region of triangles.
  EXPECT_GT(sep.summary.num_part_vertices, 200);
  EXPECT_LT(sep.summary.num_part_vertices, 1200);
  EXPECT_GT(sep.summary.num_part_faces, sep.summary.num_part_vertices);
}

// The head's corrective region of the neck reaches head vertices and is driven by spine3's
// features (SUPR eq. 3, neighbours): spine3 has no weight on the head but must be kept.
TEST(PartModelBody, ActivationOnlyJointIsKept) {
  const SuprModel& full = Body();
  const std::vector<int> head = RegionOf(full, BodyPart::kHead);
  const PartSeparation sep = SeparatePartWithSummary(full, head, {});
  std::vector<int> activation_only;
  for (int j : sep.summary.joints_by_activation) {
    const auto& w = sep.summary.joints_by_weight;
    if (std::find(w.begin(), w.end(), j) == w.end()) activation_only.push_back(j);
  }
  ASSERT_FALSE(activation_only.empty());
  for (int j : activation_only) {
    EXPECT_FALSE(HasWeight(full, head, j));
    EXPECT_TRUE(HasActivation(full, head, j));
    const auto& kept = sep.summary.full_joint_ids;
    EXPECT_NE(std::find(kept.begin(), kept.end(), j), kept.end()) << "joint " << j;
  }
}

// Both directions of eq. 5 on the right foot: the hip above the foot's root, given a single
// weight or a single activation on one foot vertex, joins the part (as its new root); without
// them it never does.
TEST(PartModelBody, InjectedWeightOrActivationAddsTheJoint) {
  const SuprModel& body = Body();
  const std::vector<int> foot = RegionOf(body, BodyPart::kFootRight);
  const std::vector<int> before = PartJointSet(body, foot);
  const int right_hip = 2;
  ASSERT_EQ(std::count(before.begin(), before.end(), right_hip), 0);
  const int v = foot[foot.size() / 2];
  for (const bool by_weight : {true, false}) {
    SuprModel full = body;
    if (by_weight) {
      Eigen::Index owner = 0;
      full.weights.row(v).maxCoeff(&owner);
      full.weights(v, owner) -= 1e-6;  // rows still sum to 1
      full.weights(v, right_hip) += 1e-6;
    } else {
      full.posedirs(3 * v + 1, 4 * right_hip + 2) = 1e-7;
    }
    const std::vector<int> after = PartJointSet(full, foot);
    EXPECT_EQ(after.size(), before.size() + 1);
    EXPECT_EQ(after.front(), right_hip);
    const PartSeparation sep = SeparatePartWithSummary(full, foot, {});
    const auto& w = sep.summary.joints_by_weight;
    EXPECT_EQ(std::count(w.begin(), w.end(), right_hip), by_weight ? 1 : 0);
    EXPECT_EQ(sep.model.joint_names[0], "right_hip");
    EXPECT_EQ(sep.model.parents[1], 0);  // the knee hangs off the hip
    EXPECT_EQ(sep.model.num_joints(), static_cast<int>(after.size()));
  }
  // A joint of another chain (the left wrist) is in the eq. 5 set too, but the set is then no
  // tree: separation refuses with a message instead of writing an invalid file.
  SuprModel full = body;
  full.posedirs(3 * v, 4 * 20) = 1e-7;
  const std::vector<int> forest = PartJointSet(full, foot);
  EXPECT_EQ(std::count(forest.begin(), forest.end(), 20), 1);
  try {
    SeparatePart(full, foot, {});
    ADD_FAILURE() << "a forest was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("left_wrist"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace footscan
