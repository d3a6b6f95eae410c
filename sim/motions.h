// Motions of a foot standing on the glass, as sequences of model parameters at the rig's frame
// rate: the pose of every joint (of a right foot; subjects mirror it for the left), a
// translation, and the load signal that drives the contact deformation (sim/
// contact_deformation.h): the share of body weight on this foot and where the centre of mass
// lies along the foot (0 over the heel, 1 over the forefoot).
//
// Motions (all smooth; all but quiet standing periodic with `period_s`):
//  - kQuietStanding: postural sway, a seeded sum of three slow sinusoids (0.1-0.5 Hz) in the
//    centre of mass (+-0.04) and the ankle (+-0.02 rad).
//  - kRocking: the centre of mass moves from heel (0.1) to forefoot (0.9) and back,
//    c(t) = 0.5 - 0.4 cos(2 pi t / T); the shank leans with it (ankle -0.15 .. 0.15 rad).
//  - kAnkleFlexion: ankle dorsi/plantar flexion, +-0.25 rad (the foot stays on the glass, the
//    leg tilts over it), the centre of mass following the shank.
//  - kToeCurl: toes curl (distal joints down) and extend (proximal joints up), alternating.
//  - kHeelRaise: the heel rises to `heel_raise_rad` about the ball, toes stay flat on the glass,
//    the load moves onto the forefoot (over the first 0.03 rad), then the heel leaves the glass
//    (heel_lift_rad = pitch - 0.03).
// Every random choice (amplitude jitter of +-10 %, phases) comes from `seed`.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace footscan {

enum class MotionType { kQuietStanding, kRocking, kAnkleFlexion, kToeCurl, kHeelRaise };
std::string_view MotionTypeName(MotionType type);  // "quiet_standing", "rocking", ...
std::optional<MotionType> ParseMotionType(std::string_view name);
std::vector<MotionType> AllMotionTypes();

struct MotionOptions {
  MotionType type = MotionType::kRocking;
  double duration_s = 2.0;       // length of the sequence, seconds, > 0
  double frame_rate_hz = 60.0;   // the rig's trigger rate, > 0
  double period_s = 2.0;         // one cycle of the periodic motions, seconds, > 0
  double load_fraction = 0.5;    // share of body weight on this foot (0.5 both feet), [0, 1]
  double ankle_amplitude_rad = 0.25;   // kAnkleFlexion amplitude, [0, 0.6]
  double toe_amplitude_rad = 0.35;     // kToeCurl amplitude, [0, 0.8]
  double heel_raise_rad = 0.30;        // kHeelRaise maximum foot pitch, [0, 0.6]
  double jitter = 0.1;           // relative random amplitude jitter, [0, 0.5]
  uint64_t seed = 1;
  int num_joints = 13;           // joints of the model (SUPR-Foot: 13), >= 3 + 2 x 5

  void Check() const;  // throws InvalidArgument naming the field
};

struct MotionFrame {
  double time_s = 0.0;
  Eigen::VectorXd pose;          // 3J axis-angle (right foot), radians
  Eigen::Vector3d trans = Eigen::Vector3d::Zero();  // model translation, metres
  double load_fraction = 0.5;    // share of body weight on the foot, [0, 1]
  double com_fraction = 0.4;     // centre of mass along the foot, 0 heel .. 1 forefoot
  // Load shares of the two support regions, heel and forefoot (ball and toes), sum 1:
  double heel_share = 0.6;
  double forefoot_share = 0.4;
  // > 0: the heel is off the glass, the foot pitched heel-up about the ball by this angle
  // (then heel_share = 0); radians.
  double heel_lift_rad = 0.0;
};

struct Motion {
  MotionOptions options;
  std::vector<MotionFrame> frames;  // round(duration x rate) frames at t = k / rate
  bool periodic() const { return options.type != MotionType::kQuietStanding; }
};

Motion MakeMotion(const MotionOptions& options);
// One frame at an arbitrary time (what MakeMotion samples).
MotionFrame EvaluateMotion(const MotionOptions& options, double time_s);

}  // namespace footscan
