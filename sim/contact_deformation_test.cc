#include "sim/contact_deformation.h"

#include <gtest/gtest.h>

#include <iostream>

#include "core/error.h"

namespace footscan {
namespace {

const Subject& RightSubject() {
  static const Subject subject = MakeSubject(SubjectOptions{});
  return subject;
}

MotionFrame LoadedFrame(double load, double com) {
  MotionFrame frame;
  frame.pose = Eigen::VectorXd::Zero(39);
  frame.load_fraction = load;
  frame.com_fraction = com;
  frame.heel_share = 1.0 - com;
  frame.forefoot_share = com;
  return frame;
}

// Largest displacement (mm) of the fine vertices in a length-fraction range.
double MaxDisplacementMm(const FootFrame& frame, const Subject& subject, double low, double high) {
  const Eigen::VectorXd fraction = subject.subdivision->fine_from_coarse * subject.length_fraction();
  double best = 0.0;
  for (int v = 0; v < frame.fine_rigid.rows(); ++v) {
    if (fraction[v] < low || fraction[v] > high) continue;
    best = std::max(best, (frame.deformation.fine_vertices.row(v) - frame.fine_rigid.row(v)).norm());
  }
  return 1000.0 * best;
}

void ExpectOnOrAboveGlass(const VertexMatrix& vertices, const std::vector<uint8_t>& contact) {
  ASSERT_EQ(contact.size(), static_cast<size_t>(vertices.rows()));
  for (int v = 0; v < vertices.rows(); ++v) {
    ASSERT_GE(vertices(v, 2), 0.0) << "vertex " << v << " below the glass";
    if (contact[v]) {
      EXPECT_LE(vertices(v, 2), kContactEpsilonM) << v;
    } else {
      EXPECT_GT(vertices(v, 2), kContactEpsilonM) << v;
    }
  }
}

// Under the whole body weight the heel (com over the heel) and the ball (com over the
// forefoot) deform by 5-12 mm, and the unloaded region barely at all.
TEST(ContactDeformation, FullLoadMagnitudeAtHeelAndBall) {
  const Subject& subject = RightSubject();
  const FootFrame heel = SimulateFootFrame(subject, LoadedFrame(1.0, 0.0));
  const FootFrame ball = SimulateFootFrame(subject, LoadedFrame(1.0, 1.0));
  const double heel_mm = MaxDisplacementMm(heel, subject, 0.0, 0.3);
  const double ball_mm = MaxDisplacementMm(ball, subject, 0.55, 0.85);
  std::cout << "heel " << heel_mm << " mm, ball " << ball_mm << " mm, heel beta "
            << heel.deformation.bulge_gain << ", contact area "
            << heel.deformation.contact_area_m2 * 1e4 << " cm2, ball area "
            << ball.deformation.contact_area_m2 * 1e4 << " cm2\n";
  EXPECT_GE(heel_mm, 5.0);
  EXPECT_LE(heel_mm, 12.0);
  EXPECT_GE(ball_mm, 5.0);
  EXPECT_LE(ball_mm, 12.0);
  EXPECT_LT(MaxDisplacementMm(heel, subject, 0.55, 0.85), 1.0);
  EXPECT_LT(MaxDisplacementMm(ball, subject, 0.0, 0.3), 1.0);
  EXPECT_NEAR(heel.deformation.max_penetration_m, ContactOptions{}.heel_sink_m, 0.0005);
}

TEST(ContactDeformation, ContactLabelsExactlyOnTheGlass) {
  const Subject& subject = RightSubject();
  for (double com : {0.0, 0.4, 1.0}) {
    const FootFrame frame = SimulateFootFrame(subject, LoadedFrame(0.5, com));
    ExpectOnOrAboveGlass(frame.deformation.fine_vertices, frame.deformation.fine_contact);
    ExpectOnOrAboveGlass(frame.deformation.coarse_vertices, frame.deformation.coarse_contact);
    int fine_contacts = 0, coarse_contacts = 0;
    for (uint8_t c : frame.deformation.fine_contact) fine_contacts += c;
    for (uint8_t c : frame.deformation.coarse_contact) coarse_contacts += c;
    EXPECT_GT(fine_contacts, 20) << com;
    EXPECT_GT(coarse_contacts, 3) << com;
    // Every vertex the rigid foot had below the glass is in contact.
    for (int v = 0; v < frame.fine_rigid.rows(); ++v) {
      if (frame.fine_rigid(v, 2) < 0.0) {
        EXPECT_TRUE(frame.deformation.fine_contact[v]) << v;
      }
    }
  }
}

TEST(ContactDeformation, ZeroWithoutContact) {
  const Subject& subject = RightSubject();
  const FootFrame unloaded = SimulateFootFrame(subject, LoadedFrame(0.0, 0.4));
  // Without load the foot only touches the glass: nothing beyond rounding (1e-12 m) moves.
  EXPECT_LT(unloaded.deformation.max_penetration_m, 1e-12);
  EXPECT_LT(MaxDisplacementMm(unloaded, subject, -1.0, 2.0), 1e-9);
  // A foot lifted off the glass: nothing moves, nothing is in contact.
  VertexMatrix fine = unloaded.fine_rigid, coarse = unloaded.coarse_rigid;
  fine.col(2).array() += 0.01;
  coarse.col(2).array() += 0.01;
  const ContactDeformation lifted =
      DeformOnGlass(fine, subject.subdivision->fine_faces, coarse, ContactOptions{});
  EXPECT_EQ((lifted.fine_vertices - fine).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((lifted.coarse_vertices - coarse).cwiseAbs().maxCoeff(), 0.0);
  for (uint8_t c : lifted.fine_contact) EXPECT_EQ(c, 0);
  for (uint8_t c : lifted.coarse_contact) EXPECT_EQ(c, 0);
}

TEST(ContactDeformation, GrowsWithLoad) {
  const Subject& subject = RightSubject();
  double previous_mm = -1.0, previous_area = -1.0;
  for (double load : {0.1, 0.3, 0.6, 1.0}) {
    const FootFrame frame = SimulateFootFrame(subject, LoadedFrame(load, 0.2));
    const double heel_mm = MaxDisplacementMm(frame, subject, 0.0, 0.3);
    EXPECT_GT(heel_mm, previous_mm + 0.3) << load;
    EXPECT_GT(frame.deformation.contact_area_m2, previous_area) << load;
    previous_mm = heel_mm;
    previous_area = frame.deformation.contact_area_m2;
  }
}

TEST(ContactDeformation, RoughlyVolumePreserving) {
  const Subject& subject = RightSubject();
  const FootFrame frame = SimulateFootFrame(subject, LoadedFrame(1.0, 0.3));
  const ContactDeformation& d = frame.deformation;
  const double lost = d.rigid_volume_m3 - d.pressed_volume_m3;
  std::cout << "pressed volume " << lost * 1e6 << " cm3, after bulge "
            << (d.rigid_volume_m3 - d.deformed_volume_m3) * 1e6 << " cm3, beta " << d.bulge_gain
            << "\n";
  EXPECT_GT(lost, 1e-6);  // pressing alone loses more than 1 cm^3
  EXPECT_LT(std::abs(d.deformed_volume_m3 - d.rigid_volume_m3), 0.05 * lost);
  EXPECT_GT(d.bulge_gain, 0.0);
  EXPECT_LT(d.bulge_gain, ContactOptions{}.max_bulge_gain);
}

// The coarse model mesh follows the same field: its displacement agrees with the fine mesh's
// at the fine vertices that stand for the coarse ones.
TEST(ContactDeformation, CoarseAndFineConsistent) {
  const Subject& subject = RightSubject();
  const FootFrame frame = SimulateFootFrame(subject, LoadedFrame(1.0, 0.5));
  double worst_mm = 0.0;
  for (int v = 0; v < subject.num_vertices(); ++v) {
    const Eigen::Vector3d coarse =
        frame.deformation.coarse_vertices.row(v) - frame.coarse_rigid.row(v);
    const Eigen::Vector3d fine = frame.deformation.fine_vertices.row(v) - frame.fine_rigid.row(v);
    worst_mm = std::max(worst_mm, 1000.0 * (coarse - fine).norm());
  }
  std::cout << "coarse vs fine displacement, worst " << worst_mm << " mm\n";
  EXPECT_LT(worst_mm, 4.0);
}

TEST(ContactDeformation, SameInputSameOutput) {
  const Subject& subject = RightSubject();
  const FootFrame a = SimulateFootFrame(subject, LoadedFrame(0.7, 0.6));
  const FootFrame b = SimulateFootFrame(subject, LoadedFrame(0.7, 0.6));
  EXPECT_EQ(a.deformation.fine_vertices, b.deformation.fine_vertices);
  EXPECT_EQ(a.deformation.fine_contact, b.deformation.fine_contact);
}

// Every motion keeps the foot on (never below) the glass, touching it, with deformations in
// the range of the paper (up to about 1 cm).
TEST(ContactDeformation, EveryMotionOnTheGlass) {
  const Subject& subject = RightSubject();
  for (MotionType type : AllMotionTypes()) {
    MotionOptions options;
    options.type = type;
    for (double t : {0.0, 0.4, 0.8, 1.0, 1.5}) {
      const FootFrame frame = SimulateFootFrame(subject, EvaluateMotion(options, t));
      ExpectOnOrAboveGlass(frame.deformation.fine_vertices, frame.deformation.fine_contact);
      ExpectOnOrAboveGlass(frame.deformation.coarse_vertices, frame.deformation.coarse_contact);
      EXPECT_GT(frame.deformation.contact_area_m2, 1e-4) << MotionTypeName(type) << " t " << t;
      EXPECT_LT(MaxDisplacementMm(frame, subject, -1.0, 2.0), 13.0) << MotionTypeName(type) << t;
    }
  }
}

TEST(ContactDeformation, OptionsNameTheField) {
  ContactOptions options;
  options.smoothing_radius_m = 0.0;
  try {
    options.Check();
    ADD_FAILURE();
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("smoothing_radius_m"), std::string::npos);
  }
}

}  // namespace
}  // namespace footscan
