// The synthetic full-body model has SUPR's sizes, kinematic tree and structure, and a body
// and feet of plausible size.
#include "fitting/supr_test_body.h"

#include <gtest/gtest.h>

#include "core/error.h"

#include "fitting/part_region.h"
#include "fitting/supr_forward.h"
#include "fitting/supr_io.h"

namespace footscan {
namespace {

const SuprModel& Body() {
  static const SuprModel body = MakeSuprTestBody();
  return body;
}

TEST(SuprTestBody, HasSuprSizesAndStructure) {
  const SuprModel& m = Body();
  EXPECT_EQ(m.num_vertices(), 10475);
  EXPECT_EQ(m.num_joints(), 75);
  EXPECT_EQ(m.num_shape_coeffs(), 10);
  EXPECT_EQ(m.posedirs.rows(), 3 * 10475);
  EXPECT_EQ(m.posedirs.cols(), 4 * 75);
  EXPECT_EQ(m.j_regressor.rows(), 3 * 75);
  EXPECT_EQ(m.j_regressor.cols(), 3 * 10475 + 1);
  EXPECT_NO_THROW(ValidateSuprModel(m, "test body"));
  EXPECT_GE(m.faces.minCoeff(), 0);
  EXPECT_LT(m.faces.maxCoeff(), m.num_vertices());
  for (int v = 0; v < m.num_vertices(); ++v) {
    ASSERT_NEAR(m.weights.row(v).sum(), 1.0, 1e-12) << "vertex " << v;
    ASSERT_LE((m.weights.row(v).array() != 0.0).count(), 3) << "vertex " << v;
    ASSERT_GE(m.weights.row(v).minCoeff(), 0.0) << "vertex " << v;
  }
  // Sparse pose correctives (eq. 3): none for the root, under a tenth of the entries.
  EXPECT_EQ(m.posedirs.leftCols(4).cwiseAbs().maxCoeff(), 0.0);
  const double nonzero = static_cast<double>((m.posedirs.array() != 0.0).count());
  EXPECT_GT(nonzero, 0.0);
  EXPECT_LT(nonzero / static_cast<double>(m.posedirs.size()), 0.10);
  for (int j = 1; j < m.num_joints(); ++j) {
    EXPECT_GT(m.posedirs.middleCols(4 * j, 4).cwiseAbs().maxCoeff(), 0.0) << "joint " << j;
  }
}

// SMPL-X's tree (SUPR-FORMAT.md: 55 joints + 2 x 10 toes), checked on its landmarks.
TEST(SuprTestBody, KinematicTreeIsSuprs) {
  const SuprModel& m = Body();
  EXPECT_EQ(m.parents, SuprBodyJointParents());
  EXPECT_EQ(m.joint_names, SuprBodyJointNames());
  for (int j = 1; j < m.num_joints(); ++j) EXPECT_LT(m.parents[j], j);
  const std::vector<std::pair<int, int>> child_parent = {
      {1, 0},   {2, 0},   {3, 0},   {4, 1},   {5, 2},   {7, 4},   {8, 5},   {10, 7},
      {11, 8},  {12, 9},  {13, 9},  {14, 9},  {15, 12}, {16, 13}, {17, 14}, {20, 18},
      {21, 19}, {22, 15}, {23, 15}, {24, 15}, {25, 20}, {27, 26}, {37, 20}, {40, 21},
      {54, 53}, {55, 10}, {56, 55}, {57, 10}, {65, 11}, {66, 65}, {73, 11}, {74, 73}};
  for (const auto& [child, parent] : child_parent) {
    EXPECT_EQ(m.parents[child], parent) << "joint " << child << " " << m.joint_names[child];
  }
  EXPECT_EQ(m.joint_names[8], "right_ankle");
  EXPECT_EQ(m.joint_names[21], "right_wrist");
  EXPECT_EQ(m.joint_names[15], "head");
  EXPECT_EQ(m.joint_names[65], "right_toe1_proximal");
  EXPECT_EQ(m.joint_names[74], "right_toe5_distal");
}

TEST(SuprTestBody, RegressorGivesTheRestJointsAndTheBodyHasPlausibleSize) {
  const SuprModel& m = Body();
  const SuprOutput rest = SuprForward(m, SuprParams::Zero(m));
  // Ring means are the joints: the right ankle 9 cm up, the head at 1.6 m, wrists 0.7 m out.
  EXPECT_NEAR(rest.rest_joints(8, 1), 0.09, 1e-12);
  EXPECT_NEAR(rest.rest_joints(15, 1), 1.60, 1e-12);
  EXPECT_NEAR(rest.rest_joints(21, 0), -0.70, 1e-12);
  const double height = m.v_template.col(1).maxCoeff() - m.v_template.col(1).minCoeff();
  EXPECT_GT(height, 1.7);
  EXPECT_LT(height, 1.9);
  // The right foot (vertices skinned below the ankle): 24-28 cm long, 8-11 cm wide.
  const std::vector<int> foot = VerticesSkinnedBelow(m, PartRootJoint(m, BodyPart::kFootRight));
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (int v : foot) {
    lo = lo.cwiseMin(m.v_template.row(v).transpose());
    hi = hi.cwiseMax(m.v_template.row(v).transpose());
  }
  EXPECT_GT(hi.z() - lo.z(), 0.24);
  EXPECT_LT(hi.z() - lo.z(), 0.28);
  EXPECT_GT(hi.x() - lo.x(), 0.08);
  EXPECT_LT(hi.x() - lo.x(), 0.11);
  EXPECT_LT(hi.x(), 0.0);  // the right foot is on the body's right (-x)
  RecordProperty("right_foot_vertices", static_cast<int>(foot.size()));
  RecordProperty("faces", m.num_faces());
}

TEST(SuprTestBody, ShapeDirectionsMoveTheBodyPlausibly) {
  const SuprModel& m = Body();
  for (int b = 0; b < m.num_shape_coeffs(); ++b) {
    const double largest = m.shapedirs.col(b).cwiseAbs().maxCoeff();
    EXPECT_GT(largest, 0.003) << "direction " << b;  // millimetres to centimetres per unit
    EXPECT_LT(largest, 0.06) << "direction " << b;
  }
  // Direction 4 lengthens the feet: the toes move forward, the knees do not move.
  SuprParams params = SuprParams::Zero(m, m.num_shape_coeffs());
  params.betas[4] = 1.0;
  const SuprOutput out = SuprForward(m, params);
  const SuprOutput rest = SuprForward(m, SuprParams::Zero(m));
  EXPECT_GT(out.rest_joints(74, 2) - rest.rest_joints(74, 2), 0.005);
  EXPECT_NEAR(out.rest_joints(5, 2), rest.rest_joints(5, 2), 1e-12);
}

TEST(SuprTestBody, IsDeterministicAndChecksOptions) {
  SuprTestBodyOptions options;
  options.num_shape_coeffs = 3;
  const SuprModel a = MakeSuprTestBody(options), b = MakeSuprTestBody(options);
  EXPECT_EQ(a.num_shape_coeffs(), 3);
  EXPECT_EQ(a.posedirs, b.posedirs);
  EXPECT_EQ(a.shapedirs, b.shapedirs);
  options.num_shape_coeffs = -1;
  EXPECT_THROW(MakeSuprTestBody(options), InvalidArgument);
}

}  // namespace
}  // namespace footscan
