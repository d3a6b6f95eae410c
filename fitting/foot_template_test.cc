// The foot template: SUPR-Foot sizes, a manifold outward mesh with one opening, a foot's
// proportions, sparse normalised weights, and parameters that do what they say.
#include "fitting/foot_template.h"

#include "core/error.h"
#include "core/mesh.h"

#include <gtest/gtest.h>

#include <set>

namespace footscan {
namespace {

TEST(FootTemplate, HasSuprFootSizesAndOneOpeningAtTheLegCut) {
  const FootTemplate foot = BuildFootTemplate();
  EXPECT_EQ(foot.vertices.rows(), kFootNumVertices);
  EXPECT_EQ(foot.faces.rows(), kFootNumFaces);
  EXPECT_EQ(foot.joints.rows(), kFootNumJoints);
  EXPECT_EQ(static_cast<int>(foot.leg_cut_loop.size()), kFootLegCutEdges);
  const TriMesh mesh = MeshFromArrays(foot.vertices, foot.faces);  // throws if non-manifold
  const MeshStats stats = ComputeMeshStats(mesh);
  EXPECT_EQ(stats.boundary_edges, static_cast<size_t>(kFootLegCutEdges));
  // Every vertex is used, none is a complex (non-manifold) vertex.
  for (const auto vh : mesh.vertices()) {
    EXPECT_TRUE(mesh.is_manifold(vh)) << vh.idx();
    EXPECT_GT(mesh.valence(vh), 2u) << vh.idx();
  }
  // The boundary vertices are exactly the leg cut loop, all at its height.
  std::set<int> boundary;
  for (const auto vh : mesh.vertices()) {
    if (mesh.is_boundary(vh)) boundary.insert(vh.idx());
  }
  EXPECT_EQ(boundary, std::set<int>(foot.leg_cut_loop.begin(), foot.leg_cut_loop.end()));
}

TEST(FootTemplate, FacesPointOutwards) {
  const FootTemplate foot = BuildFootTemplate();
  // Signed volume about a point of the planar cut (the opening adds nothing): > 0 outward.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (int v : foot.leg_cut_loop) origin += foot.vertices.row(v).transpose();
  origin /= kFootLegCutEdges;
  double volume = 0;
  for (Eigen::Index f = 0; f < foot.faces.rows(); ++f) {
    const Eigen::Vector3d a = foot.vertices.row(foot.faces(f, 0)).transpose() - origin;
    const Eigen::Vector3d b = foot.vertices.row(foot.faces(f, 1)).transpose() - origin;
    const Eigen::Vector3d c = foot.vertices.row(foot.faces(f, 2)).transpose() - origin;
    volume += a.dot(b.cross(c)) / 6;
  }
  // An adult foot with a 5 cm leg stub holds roughly 0.8 to 1.6 litres.
  EXPECT_GT(volume, 0.6e-3);
  EXPECT_LT(volume, 1.8e-3);
  // The sole faces point down: the lowest face's normal has a negative y.
  Eigen::Index lowest = 0;
  double lowest_y = 1e9;
  for (Eigen::Index f = 0; f < foot.faces.rows(); ++f) {
    double y = 0;
    for (int k = 0; k < 3; ++k) y += foot.vertices(foot.faces(f, k), 1);
    if (y < lowest_y) lowest_y = y, lowest = f;
  }
  const Eigen::Vector3d a = foot.vertices.row(foot.faces(lowest, 0)).transpose();
  const Eigen::Vector3d b = foot.vertices.row(foot.faces(lowest, 1)).transpose();
  const Eigen::Vector3d c = foot.vertices.row(foot.faces(lowest, 2)).transpose();
  EXPECT_LT((b - a).cross(c - a).y(), 0);
}

TEST(FootTemplate, ProportionsFollowTheParameters) {
  FootShapeParams params;
  params.length_m = 0.27;
  const FootTemplate foot = BuildFootTemplate(params);
  const Eigen::Vector3d low = foot.vertices.colwise().minCoeff().transpose();
  const Eigen::Vector3d high = foot.vertices.colwise().maxCoeff().transpose();
  EXPECT_NEAR(high.z() - low.z(), 0.27, 1e-9);  // length, heel to the longest toe
  EXPECT_NEAR(low.z(), 0.0, 1e-12);
  EXPECT_NEAR(low.y(), 0.0, 1e-9);  // the sole touches y = 0
  // Breadth of the whole foot within 5 mm of the ball breadth.
  EXPECT_NEAR(high.x() - low.x(), params.ball_width_ratio * 0.27, 0.005);
  // The big toe (the foremost vertex) is on the medial (+x) side.
  Eigen::Index front = 0;
  foot.vertices.col(2).maxCoeff(&front);
  EXPECT_GT(foot.vertices(front, 0), 0.01);
  // The stub reaches 0.5 L above the sole.
  EXPECT_NEAR(high.y(), 0.5 * 0.27, 1e-3);
}

TEST(FootTemplate, JointsFormTheSuprFootTree) {
  const FootTemplate foot = BuildFootTemplate();
  ASSERT_EQ(foot.parents.size(), 13u);
  EXPECT_EQ(foot.parents[0], -1);
  EXPECT_EQ(foot.parents[kFootAnkle], kFootRoot);
  EXPECT_EQ(foot.parents[kFootBall], kFootAnkle);
  for (int t = 0; t < 5; ++t) {
    EXPECT_EQ(foot.parents[FootToeProximal(t)], kFootBall);
    EXPECT_EQ(foot.parents[FootToeDistal(t)], FootToeProximal(t));
    // Toes run forward: distal ahead of proximal ahead of the ball.
    EXPECT_GT(foot.joints(FootToeDistal(t), 2), foot.joints(FootToeProximal(t), 2));
    EXPECT_GT(foot.joints(FootToeProximal(t), 2), foot.joints(kFootBall, 2));
  }
  EXPECT_GT(foot.joints(kFootRoot, 1), foot.joints(kFootAnkle, 1));
  EXPECT_EQ(foot.joint_names[0], "right_root");
  EXPECT_EQ(foot.joint_names[FootToeDistal(4)], "right_toe5_distal");
}

TEST(FootTemplate, WeightsAreSparseNormalisedAndFollowTheParts) {
  const FootTemplate foot = BuildFootTemplate();
  for (Eigen::Index v = 0; v < foot.weights.rows(); ++v) {
    EXPECT_NEAR(foot.weights.row(v).sum(), 1.0, 1e-12) << v;
    EXPECT_LE((foot.weights.row(v).array() > 0).count(), 4) << v;
    EXPECT_GE(foot.weights.row(v).minCoeff(), 0.0) << v;
  }
  // The leg cut follows the root only; the foremost (big toe tip) vertex its distal joint.
  for (int v : foot.leg_cut_loop) EXPECT_DOUBLE_EQ(foot.weights(v, kFootRoot), 1.0);
  Eigen::Index front = 0;
  foot.vertices.col(2).maxCoeff(&front);
  EXPECT_GT(foot.weights(front, FootToeDistal(0)), 0.99);
  // The heel's back follows the ankle.
  Eigen::Index back = 0;
  foot.vertices.col(2).minCoeff(&back);
  EXPECT_GT(foot.weights(back, kFootAnkle), 0.9);
}

TEST(FootTemplate, RejectsParametersOutOfRange) {
  FootShapeParams params;
  params.length_m = 0.05;
  EXPECT_THROW(BuildFootTemplate(params), InvalidArgument);
  params = {};
  params.toe_tip_ratio = {0.9, 0.9, 0.9, 0.85, 0.8};
  EXPECT_THROW(BuildFootTemplate(params), InvalidArgument);
}

TEST(FootTemplate, IsDeterministic) {
  const FootTemplate a = BuildFootTemplate(), b = BuildFootTemplate();
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.weights, b.weights);
}

}  // namespace
}  // namespace footscan
