#include "sim/motions.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>

#include "core/options.h"

namespace footscan {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
// The heel pitch over which the load moves onto the forefoot before the heel leaves the glass.
constexpr double kHeelUnloadPitchRad = 0.03;
// Joints of the SUPR-Foot tree (fitting/foot_template.h): ankle, then toes.
constexpr int kAnkle = 1;
constexpr int ToeProximal(int toe) { return 3 + 2 * toe; }
constexpr int ToeDistal(int toe) { return 4 + 2 * toe; }

struct MotionName {
  MotionType type;
  const char* name;
};
constexpr std::array<MotionName, 5> kNames = {{{MotionType::kQuietStanding, "quiet_standing"},
                                               {MotionType::kRocking, "rocking"},
                                               {MotionType::kAnkleFlexion, "ankle_flexion"},
                                               {MotionType::kToeCurl, "toe_curl"},
                                               {MotionType::kHeelRaise, "heel_raise"}}};

// The seeded random choices of a motion: amplitude factors and phases.
struct MotionRandom {
  std::array<double, 3> amplitude{};  // 1 +- jitter
  std::array<double, 3> phase{};      // radians
  std::array<double, 3> frequency_hz{};  // quiet standing sway frequencies
};

MotionRandom DrawRandom(const MotionOptions& options) {
  std::mt19937_64 rng(options.seed * 0xD1B54A32D192ED03ull + static_cast<uint64_t>(options.type));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  MotionRandom random;
  for (int k = 0; k < 3; ++k) {
    random.amplitude[k] = 1.0 + options.jitter * (2.0 * unit(rng) - 1.0);
    random.phase[k] = kTwoPi * unit(rng);
    random.frequency_hz[k] = 0.1 + 0.4 * unit(rng);
  }
  return random;
}

// Shares of heel and forefoot for a centre of mass at c (0 heel, 1 forefoot).
void SetCom(double com, MotionFrame& frame) {
  frame.com_fraction = std::clamp(com, 0.0, 1.0);
  frame.heel_share = 1.0 - frame.com_fraction;
  frame.forefoot_share = frame.com_fraction;
}

}  // namespace

std::string_view MotionTypeName(MotionType type) {
  for (const MotionName& entry : kNames) {
    if (entry.type == type) return entry.name;
  }
  return "?";
}

std::optional<MotionType> ParseMotionType(std::string_view name) {
  for (const MotionName& entry : kNames) {
    if (name == entry.name) return entry.type;
  }
  return std::nullopt;
}

std::vector<MotionType> AllMotionTypes() {
  std::vector<MotionType> types;
  for (const MotionName& entry : kNames) types.push_back(entry.type);
  return types;
}

void MotionOptions::Check() const {
  OptionChecker check("MotionOptions");
  check.Greater("duration_s", duration_s, 0.0);
  check.Greater("frame_rate_hz", frame_rate_hz, 0.0);
  check.Greater("period_s", period_s, 0.0);
  check.InRange("load_fraction", load_fraction, 0.0, 1.0);
  check.InRange("ankle_amplitude_rad", ankle_amplitude_rad, 0.0, 0.6);
  check.InRange("toe_amplitude_rad", toe_amplitude_rad, 0.0, 0.8);
  check.InRange("heel_raise_rad", heel_raise_rad, 0.0, 0.6);
  check.InRange("jitter", jitter, 0.0, 0.5);
  check.GreaterEqual("num_joints", num_joints, 13);
}

MotionFrame EvaluateMotion(const MotionOptions& options, double time_s) {
  const MotionRandom random = DrawRandom(options);
  MotionFrame frame;
  frame.time_s = time_s;
  frame.pose = Eigen::VectorXd::Zero(3 * options.num_joints);
  frame.load_fraction = options.load_fraction;
  // Ankle flexion is a rotation about the model's x axis (across the foot): > 0 plantar
  // flexion (toes down relative to the shank), < 0 dorsiflexion; likewise for the toes.
  double& ankle = frame.pose[3 * kAnkle];
  const double cycle = kTwoPi * time_s / options.period_s;
  switch (options.type) {
    case MotionType::kQuietStanding: {
      double sway = 0.0;
      for (int k = 0; k < 3; ++k) {
        sway += random.amplitude[k] / 3.0 *
                std::sin(kTwoPi * random.frequency_hz[k] * time_s + random.phase[k]);
      }
      SetCom(0.4 + 0.04 * sway, frame);
      ankle = -0.02 * sway;
      break;
    }
    case MotionType::kRocking: {
      const double swing = -std::cos(cycle);  // -1 at t = 0: over the heel
      SetCom(0.5 + 0.4 * swing, frame);
      ankle = -0.15 * random.amplitude[0] * swing;  // shank leans forward: dorsiflexion
      break;
    }
    case MotionType::kAnkleFlexion: {
      const double swing = std::sin(cycle + random.phase[0]);
      ankle = options.ankle_amplitude_rad * random.amplitude[0] * swing;
      SetCom(0.4 - 0.3 * swing, frame);  // plantar flexion puts the shank back, over the heel
      break;
    }
    case MotionType::kToeCurl: {
      const double swing = std::sin(cycle + random.phase[0]);
      const double amplitude = options.toe_amplitude_rad * random.amplitude[0];
      for (int toe = 0; toe < 5; ++toe) {
        // Curl (swing > 0): distal joints flex down, proximal slightly; extension: proximal up.
        const double curl = std::max(swing, 0.0), extend = std::max(-swing, 0.0);
        frame.pose[3 * ToeProximal(toe)] = 0.15 * amplitude * curl - amplitude * extend;
        frame.pose[3 * ToeDistal(toe)] = amplitude * curl;
      }
      SetCom(0.45, frame);
      break;
    }
    case MotionType::kHeelRaise: {
      const double pitch = options.heel_raise_rad * random.amplitude[0] * 0.5 * (1.0 - std::cos(cycle));
      SetCom(0.45 + 0.55 * std::min(pitch / kHeelUnloadPitchRad, 1.0), frame);
      if (pitch > kHeelUnloadPitchRad) frame.heel_lift_rad = pitch - kHeelUnloadPitchRad;
      // The toes stay flat while the foot pitches about the ball; the shank stays nearly upright.
      for (int toe = 0; toe < 5; ++toe) frame.pose[3 * ToeProximal(toe)] = -frame.heel_lift_rad;
      ankle = 0.6 * frame.heel_lift_rad;
      break;
    }
  }
  return frame;
}

Motion MakeMotion(const MotionOptions& options) {
  options.Check();
  Motion motion;
  motion.options = options;
  const int count = std::max(1, static_cast<int>(std::lround(options.duration_s * options.frame_rate_hz)));
  motion.frames.reserve(count);
  for (int k = 0; k < count; ++k) {
    motion.frames.push_back(EvaluateMotion(options, k / options.frame_rate_hz));
  }
  return motion;
}

}  // namespace footscan
