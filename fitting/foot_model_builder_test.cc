// The project's own foot model: SUPR-Foot structure, a shape space whose first coefficients
// mean size and breadth, a regressor that follows the shape, volume-keeping pose correctives,
// byte-identical files per seed and a mirrored left foot.
#include "fitting/foot_model_builder.h"

#include "core/error.h"
#include "core/file_util.h"
#include "fitting/supr_forward.h"
#include "fitting/supr_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <span>

namespace footscan {
namespace {

const FootModelBuild& DefaultBuild() {
  static const FootModelBuild build = BuildFootModel();
  return build;
}

SuprPoints<double> Forward(const SuprModel& model, const std::vector<double>& pose,
                           const std::vector<double>& betas = {}) {
  return SuprForward<double>(model, std::span<const double>(pose), std::span<const double>(betas),
                             std::span<const double>())
      .vertices;
}

double VolumeAbout(const SuprPoints<double>& vertices, const FaceMatrix& faces,
                   const Eigen::Vector3d& origin) {
  double volume = 0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0)).transpose() - origin;
    const Eigen::Vector3d b = vertices.row(faces(f, 1)).transpose() - origin;
    const Eigen::Vector3d c = vertices.row(faces(f, 2)).transpose() - origin;
    volume += a.dot(b.cross(c)) / 6;
  }
  return volume;
}

TEST(FootModelBuilder, HasTheSuprFootStructure) {
  const FootModelBuild& build = DefaultBuild();
  const SuprModel& model = build.model;
  EXPECT_NO_THROW(ValidateSuprModel(model, "built foot model"));
  EXPECT_EQ(model.num_vertices(), 266);
  EXPECT_EQ(model.num_faces(), 515);
  EXPECT_EQ(model.num_joints(), 13);
  EXPECT_EQ(model.num_shape_coeffs(), 20);
  EXPECT_EQ(model.posedirs.rows(), 3 * 266);
  EXPECT_EQ(model.posedirs.cols(), 4 * 13);
  EXPECT_EQ(model.j_regressor.cols(), 3 * 266 + 1);
  EXPECT_EQ(model.name, "footscan-foot-right");
  EXPECT_GT(build.summary.explained_variance, 0.99);
}

TEST(FootModelBuilder, FirstCoefficientsMeanSizeAndBreadth) {
  const FootModelBuildSummary& summary = DefaultBuild().summary;
  EXPECT_GT(summary.size_correlation, 0.99);
  EXPECT_GT(summary.width_correlation, 0.95);
  const SuprModel& model = DefaultBuild().model;
  const std::vector<double> rest(39, 0.0);
  const auto extent = [&](const std::vector<double>& betas, int axis) {
    const SuprPoints<double> v = Forward(model, rest, betas);
    return v.col(axis).maxCoeff() - v.col(axis).minCoeff();
  };
  // Length uniform in [220, 300] mm has a standard deviation of 23 mm: beta_1 = +1 is about
  // that much longer; beta_2 = +1 is broader at (nearly) the same length.
  const double mean_length = extent({}, 2);
  EXPECT_NEAR(extent({1.0}, 2) - mean_length, 0.023, 0.004);
  EXPECT_NEAR(mean_length, 0.26, 0.005);
  EXPECT_GT(extent({0.0, 1.0}, 0) - extent({}, 0), 0.002);
  EXPECT_NEAR(extent({0.0, 1.0}, 2), mean_length, 0.002);
}

TEST(FootModelBuilder, RegressorFollowsUnseenShapes) {
  const SuprModel& model = DefaultBuild().model;
  double squared = 0;
  int count = 0;
  for (const FootShapeParams& params : SampleFootPopulation(/*seed=*/987, 30)) {
    const FootTemplate foot = BuildFootTemplate(params);
    Eigen::VectorXd x(3 * 266 + 1);
    x << Eigen::Map<const Eigen::VectorXd>(foot.vertices.data(), 3 * 266), 1.0;
    const Eigen::VectorXd joints = model.j_regressor * x;
    for (int j = 0; j < 13; ++j) {
      squared += (joints.segment<3>(3 * j) - foot.joints.row(j).transpose()).squaredNorm();
      ++count;
    }
  }
  EXPECT_LT(std::sqrt(squared / count), 0.002);  // RMS joint error under 2 mm
  // Each joint is a convex combination of vertices (weights >= 0 summing to 1 per axis).
  for (int r = 0; r < 39; ++r) {
    const Eigen::VectorXd w = model.j_regressor.row(r).head(3 * 266).transpose();
    EXPECT_GE(w.minCoeff(), 0.0) << r;
    EXPECT_NEAR(w.sum(), 1.0, 1e-9) << r;
    EXPECT_LE((w.array() > 0).count(), 16) << r;
  }
}

TEST(FootModelBuilder, PoseCorrectivesAreSparseAndKeepTheVolume) {
  const SuprModel& model = DefaultBuild().model;
  // Nothing for the root, nothing on the leg cut, something for the ankle and every toe.
  EXPECT_EQ(model.posedirs.middleCols(0, 4).cwiseAbs().maxCoeff(), 0.0);
  for (int v = 0; v < 266; ++v) {
    if (model.weights(v, 0) == 1.0) {
      EXPECT_EQ(model.posedirs.middleRows(3 * v, 3).cwiseAbs().maxCoeff(), 0.0) << v;
    }
  }
  for (int j = 1; j < 13; ++j) {
    EXPECT_GT(model.posedirs.middleCols(4 * j, 4).cwiseAbs().maxCoeff(), 0.0) << j;
  }
  EXPECT_LT((model.posedirs.array() != 0).count(), model.posedirs.size() / 10);

  SuprModel plain = model;
  plain.posedirs.setZero();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  int n = 0;
  for (int v = 0; v < 266; ++v) {
    if (model.weights(v, 0) == 1.0) origin += model.v_template.row(v).transpose(), ++n;
  }
  origin /= n;
  const std::vector<double> rest(39, 0.0);
  const double v0 = VolumeAbout(Forward(model, rest), model.faces, origin);
  for (const auto& [joint, angle] :
       std::vector<std::pair<int, double>>{{1, 0.5}, {1, -0.4}, {3, 0.5}}) {
    std::vector<double> pose(39, 0.0);
    pose[3 * joint] = angle;  // flexion about the model's x axis
    const double with = VolumeAbout(Forward(model, pose), model.faces, origin);
    const double without = VolumeAbout(Forward(plain, pose), model.faces, origin);
    EXPECT_LT(std::abs(with - v0), 0.5 * std::abs(without - v0)) << joint << " " << angle;
  }
}

TEST(FootModelBuilder, SameSeedGivesTheSameFileBytes) {
  const auto dir = std::filesystem::temp_directory_path() / "footscan_foot_model_builder_test";
  std::filesystem::create_directories(dir);
  FootModelBuildOptions options;
  options.population_size = 60;
  options.num_components = 16;
  SaveSuprModel(dir / "a.npz", BuildFootModel(options).model);
  SaveSuprModel(dir / "b.npz", BuildFootModel(options).model);
  options.seed = 2;
  SaveSuprModel(dir / "c.npz", BuildFootModel(options).model);
  const std::string a = ReadFileToString(dir / "a.npz");
  EXPECT_EQ(a, ReadFileToString(dir / "b.npz"));
  EXPECT_NE(a, ReadFileToString(dir / "c.npz"));
  const SuprModel loaded = LoadSuprModel(dir / "a.npz");
  EXPECT_EQ(loaded.num_shape_coeffs(), 16);
  EXPECT_EQ(loaded.joint_names.size(), 13u);
  std::filesystem::remove_all(dir);
}

TEST(FootModelBuilder, LeftFootMirrorsTheRight) {
  const SuprModel& right = DefaultBuild().model;
  const SuprModel left = MirrorFootModel(right);
  EXPECT_EQ(left.name, "footscan-foot-left");
  EXPECT_EQ(left.joint_names[1], "left_ankle");
  std::vector<double> pose(39, 0.0), mirrored_pose(39, 0.0);
  for (int k = 0; k < 39; ++k) pose[k] = 0.1 * std::sin(1.7 * k + 0.3);
  for (int j = 0; j < 13; ++j) {
    mirrored_pose[3 * j] = pose[3 * j];
    mirrored_pose[3 * j + 1] = -pose[3 * j + 1];
    mirrored_pose[3 * j + 2] = -pose[3 * j + 2];
  }
  const std::vector<double> betas = {0.5, -1.0, 0.3};
  SuprPoints<double> expected = Forward(right, pose, betas);
  expected.col(0) *= -1;
  const SuprPoints<double> actual = Forward(left, mirrored_pose, betas);
  // 1 nm: the forward pass adds 1e-8 (1, 1, 1) to every axis-angle, which mirroring flips.
  EXPECT_LT((actual - expected).cwiseAbs().maxCoeff(), 1e-9);
  // Faces still point outwards: the mirrored volume keeps its sign.
  const Eigen::Vector3d origin(0, 0.1, 0.06);
  EXPECT_NEAR(VolumeAbout(left.v_template, left.faces, origin),
              VolumeAbout(right.v_template, right.faces, origin), 1e-12);
  EXPECT_EQ(MirrorFootModel(left).name, "footscan-foot-right");
}

TEST(FootModelBuilder, RejectsBadOptions) {
  FootModelBuildOptions options;
  options.num_components = 1;
  EXPECT_THROW(BuildFootModel(options), InvalidArgument);
  options = {};
  options.population_size = 10;
  EXPECT_THROW(BuildFootModel(options), InvalidArgument);
  EXPECT_THROW(ParseFootSide("middle"), InvalidArgument);
  EXPECT_EQ(ParseFootSide("left"), FootSide::kLeft);
}

}  // namespace
}  // namespace footscan
