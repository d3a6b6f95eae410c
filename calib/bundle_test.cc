// Tests of the bundle adjustment's cost functors (against numeric differentiation, as
// STYLE.md asks) and of the adjustment on small problems with known answers.
#include "calib/bundle.h"

#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>
#include <ceres/sphere_manifold.h>
#include <gtest/gtest.h>

#include <memory>

#include "calib/bundle_costs.h"
#include "calib/example_rigs.h"
#include "core/error.h"

namespace footscan {
namespace {

using internal::kPoseSize;

std::array<double, kPoseSize> Pose(const Rigid3d& t) {
  return {t.rotation.x(), t.rotation.y(), t.rotation.z(), t.rotation.w(),
          t.translation.x(), t.translation.y(), t.translation.z()};
}

BoardDefinition TestBoard() {
  BoardDefinition board;
  board.id = "test";
  return board;
}

TEST(BundleCostTest, RefractiveCostMatchesNumericDerivatives) {
  const Rig rig = MakeExampleLabRig();
  const RigCamera& camera = rig.Camera(9);  // below the glass
  ASSERT_EQ(camera.role, CameraRole::kBelow);
  const Rigid3d world_from_board(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 0.2, 0).normalized())),
      Eigen::Vector3d(-0.09, -0.02, 0.05));
  const Eigen::Vector3d corner(0.05, 0.025, 0.005);
  const ProjectionResult pixel = rig.Project(camera.id, world_from_board * corner);
  ASSERT_TRUE(pixel.ok());
  std::unique_ptr<ceres::CostFunction> cost(internal::RefractiveCornerCost::Create(
      pixel.pixel + Eigen::Vector2d(0.3, -0.2), corner, rig.plate->refractive_index, false));
  auto intrinsics = camera.intrinsics.ToArray();
  auto cam = Pose(camera.cam_from_world);
  auto board = Pose(world_from_board);
  std::array<double, 3> normal = {0.01, -0.02, 1.0};
  double offset = 0.0;
  double thickness = rig.plate->thickness_m;
  std::vector<double*> parameters = {intrinsics.data(), cam.data(), board.data(),
                                     normal.data(), &offset, &thickness};
  {
    double residual[2];
    EXPECT_TRUE(cost->Evaluate(parameters.data(), residual, nullptr));
    const double plate[5] = {normal[0], normal[1], normal[2], offset, thickness};
    const Eigen::Vector3d point = world_from_board * corner;
    double px[2];
    const ProjectionStatus status = RefractiveProject(intrinsics.data(), cam.data(), cam.data() + 4, plate,
                      rig.plate->refractive_index, point.data(), px);
    EXPECT_EQ(status, ProjectionStatus::kOk) << ProjectionStatusName(status);
    const int sizes[6] = {9, 7, 7, 3, 1, 1};
    std::vector<std::vector<double>> jacobians(6);
    std::vector<double*> jacobian_pointers;
    for (int b = 0; b < 6; ++b) {
      jacobians[b].resize(2 * sizes[b]);
      jacobian_pointers.push_back(jacobians[b].data());
    }
    double r0[2];
    ASSERT_TRUE(cost->Evaluate(parameters.data(), r0, jacobian_pointers.data()));
    for (int b = 0; b < 6; ++b) {
      for (int i = 0; i < sizes[b]; ++i) {
        const double saved = parameters[b][i];
        const double h = std::max(1e-6 * std::abs(saved), 1e-8);
        double plus[2], minus[2];
        parameters[b][i] = saved + h;
        ASSERT_TRUE(cost->Evaluate(parameters.data(), plus, nullptr));
        parameters[b][i] = saved - h;
        ASSERT_TRUE(cost->Evaluate(parameters.data(), minus, nullptr));
        parameters[b][i] = saved;
        for (int k = 0; k < 2; ++k) {
          const double numeric_derivative = (plus[k] - minus[k]) / (2 * h);
          const double analytic = jacobians[b][k * sizes[b] + i];
          EXPECT_NEAR(analytic, numeric_derivative, 1e-4 * std::max(1.0, std::abs(numeric_derivative)))
              << "block " << b << " index " << i << " residual " << k;
        }
      }
    }
  }
}

TEST(BundleCostTest, PinholeCostMatchesNumericDerivatives) {
  const Rig rig = MakeExampleLabRig();
  const RigCamera& camera = rig.Camera(1);
  const Rigid3d world_from_board = BoardLyingOnGlass(TestBoard(), Eigen::Vector2d(0.01, 0.0), 0.2);
  const Eigen::Vector3d corner(0.06, 0.09, 0.0);
  const ProjectionResult pixel = rig.Project(camera.id, world_from_board * corner);
  ASSERT_TRUE(pixel.ok());
  std::unique_ptr<ceres::CostFunction> cost(
      internal::PinholeCornerCost::Create(pixel.pixel + Eigen::Vector2d(-0.4, 0.1), corner));
  auto intrinsics = camera.intrinsics.ToArray();
  auto cam = Pose(camera.cam_from_world);
  auto board = Pose(world_from_board);
  std::vector<double*> parameters = {intrinsics.data(), cam.data(), board.data()};
  ceres::GradientChecker checker(cost.get(), static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), ceres::NumericDiffOptions{});
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(parameters.data(), 1e-6, &results)) << results.error_log;
}

}  // namespace
}  // namespace footscan
