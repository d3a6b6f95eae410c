#include "sim/subjects.h"

#include <gtest/gtest.h>

#include "sim/contact_deformation.h"
#include "sim/motions.h"

namespace footscan {
namespace {

// The rest foot stands on the glass at the plate's centre, heel towards -x.
TEST(Subjects, RestPlacementOnTheGlass) {
  const Subject subject = MakeSubject(SubjectOptions{});
  const SuprOutput rest = subject.evaluator->Evaluate(subject.Params(Eigen::VectorXd::Zero(39)));
  const VertexMatrix world = TransformVertices(subject.world_from_model, rest.vertices);
  EXPECT_NEAR(world.col(2).minCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(world.col(0).minCoeff() + world.col(0).maxCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(world.col(1).minCoeff() + world.col(1).maxCoeff(), 0.0, 1e-12);
  EXPECT_GT(subject.foot_length_m, 0.20);
  EXPECT_LT(subject.foot_length_m, 0.32);
  EXPECT_EQ(subject.num_vertices(), 266);
  EXPECT_EQ(subject.num_fine_vertices(), 4151);
  // Heel (fraction 0) behind the toes (fraction 1) along world +x.
  int heel = 0, toe = 0;
  subject.length_fraction().minCoeff(&heel);
  subject.length_fraction().maxCoeff(&toe);
  EXPECT_LT(world(heel, 0), world(toe, 0));
}

TEST(Subjects, SeededShapes) {
  SubjectOptions options;
  options.seed = 5;
  const Subject a = MakeSubject(options), b = MakeSubject(options);
  options.seed = 6;
  const Subject c = MakeSubject(options);
  EXPECT_EQ(a.betas, b.betas);
  EXPECT_GT((a.betas - c.betas).norm(), 0.1);
  EXPECT_LE(a.betas.cwiseAbs().maxCoeff(), options.beta_clip);
}

// A left foot in a motion is the mirror (world y -> -y) of the right foot of the same seed,
// deformation included.
TEST(Subjects, LeftIsMirrorOfRight) {
  SubjectOptions options;
  options.seed = 2;
  const Subject right = MakeSubject(options);
  options.side = FootSide::kLeft;
  const Subject left = MakeSubject(options);
  EXPECT_EQ(left.betas, right.betas);
  MotionOptions motion_options;
  motion_options.type = MotionType::kAnkleFlexion;
  const MotionFrame frame = EvaluateMotion(motion_options, 0.3);
  const FootFrame r = SimulateFootFrame(right, frame);
  const FootFrame l = SimulateFootFrame(left, frame);
  VertexMatrix mirrored = r.deformation.coarse_vertices;
  mirrored.col(1) *= -1.0;
  EXPECT_LT((l.deformation.coarse_vertices - mirrored).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(l.deformation.coarse_contact, r.deformation.coarse_contact);
  // Fine meshes as point sets (the subdivision may number the edge vertices differently).
  double worst = 0.0;
  for (int i = 0; i < l.deformation.fine_vertices.rows(); ++i) {
    Eigen::Vector3d p = r.deformation.fine_vertices.row(i);
    p.y() = -p.y();
    double nearest = 1e9;
    for (int j = 0; j < l.deformation.fine_vertices.rows(); ++j) {
      nearest = std::min(nearest, (l.deformation.fine_vertices.row(j).transpose() - p).squaredNorm());
    }
    worst = std::max(worst, nearest);
  }
  EXPECT_LT(std::sqrt(worst), 1e-9);
}

}  // namespace
}  // namespace footscan
