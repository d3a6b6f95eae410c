#include "core/progress.h"

#include <gtest/gtest.h>

#include <atomic>

#include "core/parallel.h"

namespace footscan {
namespace {

TEST(Progress, LineShowsCountRateAndEta) {
  ProgressReporter progress("reconstruct", 100, ProgressReporter::Mode::kNever);
  progress.Advance(50);
  EXPECT_EQ(progress.FormatLine(4.0),
            "reconstruct  [############            ]  50/100  12.5/s  ETA 4.0s");
  progress.Advance(50);
  EXPECT_EQ(progress.FormatLine(8.0),
            "reconstruct  [########################] 100/100  12.5/s  done in 8.0s");
}

TEST(Progress, SilentWhenNotATerminal) {
  // ctest sets FOOTSCAN_PROGRESS=0 and stderr is not a TTY here.
  ProgressReporter progress("x", 10);
  EXPECT_FALSE(progress.enabled());
}

TEST(Progress, CountsFromManyThreads) {
  ProgressReporter progress("parallel", 10000, ProgressReporter::Mode::kNever);
  ParallelFor(0, 10000, [&](size_t) { progress.Advance(); });
  EXPECT_EQ(progress.done(), 10000u);
}

TEST(Progress, FormatDuration) {
  EXPECT_EQ(FormatDuration(0.84), "0.8s");
  EXPECT_EQ(FormatDuration(42), "42s");
  EXPECT_EQ(FormatDuration(185), "3m05s");
  EXPECT_EQ(FormatDuration(3720), "1h02m");
}

TEST(Parallel, ThreadLimitIsApplied) {
  SetNumThreads(1);
  EXPECT_EQ(NumThreads(), 1);
  std::atomic<int> sum{0};
  ParallelForRange(0, 100, [&](size_t b, size_t e) { sum += static_cast<int>(e - b); }, 7);
  EXPECT_EQ(sum.load(), 100);
  SetNumThreads(0);
  EXPECT_GE(NumThreads(), 1);
}

}  // namespace
}  // namespace footscan
