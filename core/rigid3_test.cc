#include "core/rigid3.h"

#include <gtest/gtest.h>

namespace footscan {
namespace {

Rigid3d Example() {
  return Rigid3d::FromAngleAxis(Eigen::Vector3d(0.3, -0.2, 0.9), Eigen::Vector3d(0.1, -0.4, 0.35));
}

TEST(Rigid3d, InverseUndoesTransform) {
  const Rigid3d cam_from_world = Example();
  const Eigen::Vector3d point_in_world(0.05, 0.02, 0.01);
  const Eigen::Vector3d point_in_cam = cam_from_world * point_in_world;
  EXPECT_LT((cam_from_world.Inverse() * point_in_cam - point_in_world).norm(), 1e-15);
}

TEST(Rigid3d, CompositionAppliesRightToLeft) {
  const Rigid3d cam_from_world = Example();
  const Rigid3d world_from_foot =
      Rigid3d::FromAngleAxis(Eigen::Vector3d(0, 0, M_PI / 2), Eigen::Vector3d(0, 0, 0.02));
  const Eigen::Vector3d point_in_foot(0.2, 0.0, 0.0);
  const Eigen::Vector3d expected = cam_from_world * (world_from_foot * point_in_foot);
  EXPECT_LT(((cam_from_world * world_from_foot) * point_in_foot - expected).norm(), 1e-15);
  // A quarter turn about z takes +x to +y.
  EXPECT_LT((world_from_foot * point_in_foot - Eigen::Vector3d(0, 0.2, 0.02)).norm(), 1e-15);
}

TEST(Rigid3d, CameraCentreIsInverseTranslation) {
  const Rigid3d cam_from_world = Example();
  const Eigen::Vector3d centre = cam_from_world.InverseTranslation();
  EXPECT_LT((cam_from_world * centre).norm(), 1e-15);
}

TEST(Rigid3d, MatrixAndAngleAxisRoundTrip) {
  const Rigid3d transform = Example();
  const Rigid3d from_matrix = Rigid3d::FromMatrix(transform.ToMatrix3x4());
  EXPECT_LT(RotationDistance(transform, from_matrix), 1e-12);
  EXPECT_LT((transform.AngleAxis() - Eigen::Vector3d(0.3, -0.2, 0.9)).norm(), 1e-12);
  EXPECT_LT((transform.ToMatrix4().topRightCorner<3, 1>() - transform.translation).norm(), 0.0 + 1e-15);
}

}  // namespace
}  // namespace footscan
