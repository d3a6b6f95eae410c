// Time budgets of tests that run against the clock (a recorder fed by simulated cameras at a
// frame rate, a child process that must reach a state within a deadline), at sanitizer speed.
// FOOTSCAN_TEST_TIME_SCALE (a number in [1, 100], default 1; `make ci-tsan` sets it) says how
// many times slower than an idle release build the code runs: a test multiplies its
// wall-clock budgets by it and divides the rates of its simulated hardware by it, so the same
// number of frames, pulses and kills is made and checked against the same pass criteria, only
// spread over more time (docs/reliability-tsan-fuzz.md).
#pragma once

#include <chrono>
#include <cstdlib>
#include <string>

#include "core/error.h"

namespace footscan {

inline constexpr char kTestTimeScaleVariable[] = "FOOTSCAN_TEST_TIME_SCALE";

// The factor from the environment; 1 when the variable is unset or empty. A value that is not
// a number in [1, 100] is an InvalidArgument naming the variable.
inline double TestTimeScale() {
  const char* text = std::getenv(kTestTimeScaleVariable);
  if (text == nullptr || *text == '\0') return 1.0;
  char* end = nullptr;
  const double scale = std::strtod(text, &end);
  if (end == text || *end != '\0' || !(scale >= 1.0 && scale <= 100.0)) {
    throw InvalidArgument(std::string(kTestTimeScaleVariable) + " = '" + text +
                          "': must be a number in [1, 100] (how many times slower than a "
                          "release build the tests run, e.g. 10 under ThreadSanitizer)");
  }
  return scale;
}

// `budget` times the scale, for deadlines.
template <typename Rep, typename Period>
std::chrono::milliseconds ScaledBudget(std::chrono::duration<Rep, Period> budget) {
  const double ms = std::chrono::duration<double, std::milli>(budget).count() * TestTimeScale();
  return std::chrono::milliseconds(static_cast<int64_t>(ms));
}

}  // namespace footscan
