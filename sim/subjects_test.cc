#include "sim/subjects.h"

#include <gtest/gtest.h>

#include <map>
#include <utility>

#include "sim/contact_deformation.h"
#include "sim/motions.h"
#include "core/error.h"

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

// Every directed edge of a closed, consistently oriented mesh appears once, and its reverse once.
bool ClosedAndOriented(const FaceMatrix& faces) {
  std::map<std::pair<int, int>, int> count;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) ++count[{faces(f, c), faces(f, (c + 1) % 3)}];
  }
  for (const auto& [edge, n] : count) {
    const auto reverse = count.find({edge.second, edge.first});
    if (n != 1 || reverse == count.end() || reverse->second != 1) return false;
  }
  return true;
}

// The foot with its shank is one closed surface, outward, reaching the top height everywhere,
// and leaning with the ankle: the shank's axis is the root joint's, which the rocking motion
// tilts in the world (the foot stays flat on the glass).
TEST(Subjects, ShankClosesTheLegCut) {
  const Subject subject = MakeSubject(SubjectOptions{});
  ASSERT_EQ(subject.leg_cut_loop.size(), 60u);  // the model's 15-edge opening, 2 Loop levels
  MotionOptions motion;
  motion.type = MotionType::kRocking;
  std::vector<Eigen::Vector3d> axes;
  for (double t : {0.0, 0.5}) {
    const FootFrame foot = SimulateFootFrame(subject, EvaluateMotion(motion, t));
    const int n = 60, rings = subject.shank_rings;
    ASSERT_EQ(foot.shank.vertices.rows(), (rings + 1) * n + 1);
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(foot.shank.vertices.row(i), foot.deformation.fine_vertices.row(subject.leg_cut_loop[i]));
      EXPECT_GE(foot.shank.vertices(rings * n + i, 2), subject.shank_top_m - 1e-12);
    }
    EXPECT_LT(foot.shank.vertices.middleRows(rings * n, n).col(2).minCoeff(), subject.shank_top_m + 0.03);
    VertexMatrix vertices;
    FaceMatrix faces;
    WeldShank(foot.deformation.fine_vertices, subject.subdivision->fine_faces, subject.leg_cut_loop,
              foot.shank, vertices, faces);
    EXPECT_EQ(vertices.rows(), 4151 + rings * n + 1);
    EXPECT_TRUE(ClosedAndOriented(faces));
    // Outward: positive volume (divergence theorem), and larger than the open foot's alone.
    const Eigen::Vector3d reference(0, 0, 0);
    const double volume = MeshVolume(vertices, faces, reference);
    EXPECT_GT(volume, 1e-3);  // > 1 litre: foot plus 0.35 m of shank
    EXPECT_LT(volume, 6e-3);
    // Nothing of the shank near the glass: the contact is the foot's alone.
    EXPECT_GT(foot.shank.vertices.col(2).minCoeff(), 0.05);
    axes.push_back((foot.shank.vertices.row(rings * n) - foot.shank.vertices.row(0)).normalized());
  }
  // The rocking shank leans: at t = 0 and t = 0.5 s its axis differs by 0.05-0.4 rad.
  const double angle = std::acos(std::clamp(axes[0].dot(axes[1]), -1.0, 1.0));
  EXPECT_GT(angle, 0.05);
  EXPECT_LT(angle, 0.4);
  SubjectOptions no_shank;
  no_shank.shank = false;
  const FootFrame bare = SimulateFootFrame(MakeSubject(no_shank), EvaluateMotion(motion, 0.0));
  EXPECT_EQ(bare.shank.vertices.rows(), 0);
}

TEST(Subjects, SingleBoundaryLoopRejectsClosedAndSplitBorders) {
  FaceMatrix tetrahedron(4, 3);
  tetrahedron << 0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2;
  EXPECT_THROW(SingleBoundaryLoop(tetrahedron), FailedPrecondition);
  FaceMatrix two(2, 3);
  two << 0, 1, 2, 3, 4, 5;
  EXPECT_THROW(SingleBoundaryLoop(two), FailedPrecondition);
  EXPECT_EQ(SingleBoundaryLoop(tetrahedron.topRows(1)).size(), 3u);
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
