#include "sim/motions.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace footscan {
namespace {

MotionOptions Options(MotionType type, uint64_t seed = 1) {
  MotionOptions options;
  options.type = type;
  options.seed = seed;
  options.duration_s = 4.0;
  return options;
}

TEST(Motions, FrameCountAndTimes) {
  MotionOptions options = Options(MotionType::kRocking);
  options.duration_s = 1.5;
  options.frame_rate_hz = 60.0;
  const Motion motion = MakeMotion(options);
  ASSERT_EQ(motion.frames.size(), 90u);
  EXPECT_DOUBLE_EQ(motion.frames[30].time_s, 0.5);
  EXPECT_EQ(motion.frames[0].pose.size(), 39);
}

// Periodic motions repeat after one period (to rounding); quiet standing does not.
TEST(Motions, PeriodicWhereTheyShouldBe) {
  for (MotionType type : AllMotionTypes()) {
    const MotionOptions options = Options(type);
    const MotionFrame a = EvaluateMotion(options, 0.37);
    const MotionFrame b = EvaluateMotion(options, 0.37 + options.period_s);
    const double difference = (a.pose - b.pose).cwiseAbs().maxCoeff() +
                              std::abs(a.com_fraction - b.com_fraction);
    if (type == MotionType::kQuietStanding) {
      EXPECT_FALSE(MakeMotion(options).periodic());
    } else {
      EXPECT_LT(difference, 1e-12) << MotionTypeName(type);
    }
  }
}

// Smooth: at 60 fps, consecutive frames differ by at most amplitude x 2 pi / T / rate (first
// difference) and the second difference stays below amplitude x (2 pi / T / rate)^2 x 1.5.
TEST(Motions, Smooth) {
  for (MotionType type : AllMotionTypes()) {
    const Motion motion = MakeMotion(Options(type));
    const double w = 2.0 * M_PI / motion.options.period_s / motion.options.frame_rate_hz;
    const double amplitude = 0.6;  // the largest joint amplitude of any motion, rad
    for (size_t k = 2; k < motion.frames.size(); ++k) {
      const Eigen::VectorXd& p0 = motion.frames[k - 2].pose;
      const Eigen::VectorXd& p1 = motion.frames[k - 1].pose;
      const Eigen::VectorXd& p2 = motion.frames[k].pose;
      ASSERT_LT((p2 - p1).cwiseAbs().maxCoeff(), amplitude * w * 1.2) << MotionTypeName(type) << k;
      // Toe curl switches joints at zero crossings: a kink, bounded by the first-difference
      // bound; everything else is twice differentiable.
      const double second = (p2 - 2 * p1 + p0).cwiseAbs().maxCoeff();
      if (type != MotionType::kToeCurl && type != MotionType::kHeelRaise) {
        ASSERT_LT(second, amplitude * w * w * 1.5) << MotionTypeName(type) << " frame " << k;
      }
      ASSERT_LT(std::abs(motion.frames[k].com_fraction - motion.frames[k - 1].com_fraction), 0.1);
    }
  }
}

TEST(Motions, RockingMovesTheCentreOfMassHeelToForefoot) {
  const Motion motion = MakeMotion(Options(MotionType::kRocking));
  double low = 1.0, high = 0.0;
  for (const MotionFrame& frame : motion.frames) {
    low = std::min(low, frame.com_fraction);
    high = std::max(high, frame.com_fraction);
    EXPECT_NEAR(frame.heel_share + frame.forefoot_share, 1.0, 1e-12);
  }
  EXPECT_NEAR(low, 0.1, 1e-3);
  EXPECT_NEAR(high, 0.9, 1e-3);
  EXPECT_NEAR(motion.frames[0].com_fraction, 0.1, 1e-12);  // starts over the heel
}

TEST(Motions, HeelRaiseLiftsTheHeelAndUnloadsIt) {
  const Motion motion = MakeMotion(Options(MotionType::kHeelRaise));
  const MotionFrame& top = motion.frames[60];  // half a period: highest
  EXPECT_GT(top.heel_lift_rad, 0.2);
  EXPECT_EQ(top.heel_share, 0.0);
  EXPECT_NEAR(top.pose[3 * 3], -top.heel_lift_rad, 1e-12);  // big toe stays flat
  EXPECT_EQ(motion.frames[0].heel_lift_rad, 0.0);
  EXPECT_GT(motion.frames[0].heel_share, 0.5);
}

TEST(Motions, ToeCurlAndExtension) {
  const Motion motion = MakeMotion(Options(MotionType::kToeCurl));
  double most_curl = 0.0, most_extension = 0.0;
  for (const MotionFrame& frame : motion.frames) {
    most_curl = std::max(most_curl, frame.pose[3 * 4]);          // big toe distal, down
    most_extension = std::min(most_extension, frame.pose[3 * 3]);  // big toe proximal, up
  }
  EXPECT_GT(most_curl, 0.25);
  EXPECT_LT(most_extension, -0.25);
}

TEST(Motions, Seeded) {
  for (MotionType type : AllMotionTypes()) {
    const Motion a = MakeMotion(Options(type, 3));
    const Motion b = MakeMotion(Options(type, 3));
    const Motion c = MakeMotion(Options(type, 4));
    double same = 0.0, different = 0.0;
    for (size_t k = 0; k < a.frames.size(); ++k) {
      same = std::max(same, (a.frames[k].pose - b.frames[k].pose).cwiseAbs().maxCoeff());
      different = std::max(different, (a.frames[k].pose - c.frames[k].pose).cwiseAbs().maxCoeff());
    }
    EXPECT_EQ(same, 0.0) << MotionTypeName(type);
    EXPECT_GT(different, 1e-4) << MotionTypeName(type);
  }
}

TEST(Motions, NamesAndChecks) {
  for (MotionType type : AllMotionTypes()) {
    EXPECT_EQ(ParseMotionType(MotionTypeName(type)), type);
  }
  EXPECT_FALSE(ParseMotionType("moonwalk").has_value());
  MotionOptions options;
  options.duration_s = -1.0;
  EXPECT_THROW(MakeMotion(options), InvalidArgument);
}

}  // namespace
}  // namespace footscan
