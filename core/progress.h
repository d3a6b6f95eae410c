// Progress for long stages: a bar with count, rate and ETA on a terminal (stderr), silent
// when stderr is not a terminal, in tests (FOOTSCAN_PROGRESS=0) or when disabled. Thread-safe:
// workers call Advance() concurrently; redraws are rate-limited to 10 per second.
//
//   ProgressReporter progress("reconstruct", num_frames);
//   ParallelFor(0, num_frames, [&](size_t i) { ...; progress.Advance(); });
//   progress.Finish();
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace footscan {

class ProgressReporter {
 public:
  enum class Mode { kAuto, kAlways, kNever };

  ProgressReporter(std::string label, size_t total, Mode mode = Mode::kAuto);
  ~ProgressReporter();
  ProgressReporter(const ProgressReporter&) = delete;
  ProgressReporter& operator=(const ProgressReporter&) = delete;

  void Advance(size_t n = 1);
  // Extra text after the bar ("loss 0.0123").
  void SetStatus(std::string status);
  // Draws the final state and a newline (once; also called by the destructor).
  void Finish();

  size_t done() const { return done_.load(); }
  size_t total() const { return total_; }
  bool enabled() const { return enabled_; }

  // The line that would be drawn, for tests: "label  [#####     ]  50/100  12.5/s  ETA 4s".
  std::string FormatLine(double elapsed_s) const;

 private:
  void Draw(bool final_draw);

  std::string label_;
  size_t total_;
  bool enabled_;
  std::atomic<size_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex mutex_;
  std::string status_;
  bool finished_ = false;
};

// Formats a duration for people: "0.8s", "42s", "3m05s", "1h02m".
std::string FormatDuration(double seconds);

}  // namespace footscan
