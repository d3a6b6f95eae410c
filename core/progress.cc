#include "core/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace footscan {

namespace {
bool ProgressAllowedByEnvironment() {
  const char* env = std::getenv("FOOTSCAN_PROGRESS");
  if (env != nullptr && (std::strcmp(env, "0") == 0 || std::strcmp(env, "off") == 0)) return false;
  if (std::getenv("CI") != nullptr) return false;
  return true;
}
}  // namespace

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 10) return fmt::format("{:.1f}s", seconds);
  const long total = std::lround(seconds);
  if (total < 60) return fmt::format("{}s", total);
  if (total < 3600) return fmt::format("{}m{:02d}s", total / 60, total % 60);
  return fmt::format("{}h{:02d}m", total / 3600, (total % 3600) / 60);
}

ProgressReporter::ProgressReporter(std::string label, size_t total, Mode mode)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()) {
  switch (mode) {
    case Mode::kAlways: enabled_ = true; break;
    case Mode::kNever: enabled_ = false; break;
    case Mode::kAuto: enabled_ = ProgressAllowedByEnvironment() && ::isatty(STDERR_FILENO) == 1; break;
  }
  last_draw_ = start_ - std::chrono::seconds(1);
}

ProgressReporter::~ProgressReporter() { Finish(); }

void ProgressReporter::Advance(size_t n) {
  done_.fetch_add(n);
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  if (now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  Draw(false);
}

void ProgressReporter::SetStatus(std::string status) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_ = std::move(status);
}

void ProgressReporter::Finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (enabled_) Draw(true);
}

std::string ProgressReporter::FormatLine(double elapsed_s) const {
  const size_t done = std::min(done_.load(), total_ == 0 ? done_.load() : total_);
  const double rate = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  constexpr int kWidth = 24;
  std::string line = label_;
  if (total_ > 0) {
    const double fraction = static_cast<double>(done) / static_cast<double>(total_);
    const int filled = static_cast<int>(std::floor(fraction * kWidth));
    line += fmt::format("  [{}{}] {:>{}}/{}", std::string(filled, '#'),
                        std::string(kWidth - filled, ' '), done, std::to_string(total_).size(), total_);
    const double eta = rate > 0 ? static_cast<double>(total_ - done) / rate : NAN;
    line += fmt::format("  {:.1f}/s  {}", rate, done == total_ ? "done in " + FormatDuration(elapsed_s)
                                                              : "ETA " + FormatDuration(eta));
  } else {
    line += fmt::format("  {}  {:.1f}/s  {}", done, rate, FormatDuration(elapsed_s));
  }
  if (!status_.empty()) line += "  " + status_;
  return line;
}

void ProgressReporter::Draw(bool final_draw) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::fprintf(stderr, "\r\033[2K%s%s", FormatLine(elapsed).c_str(), final_draw ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace footscan
