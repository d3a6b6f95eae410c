// Parallel loops on oneTBB's scheduler, shared by every module. The number of worker threads
// is process-wide (SetNumThreads, the CLI's --threads); 0 means all cores.
//
//   ParallelFor(0, num_pixels, [&](size_t i) { ... });
//   ParallelForRange(0, rows, [&](size_t begin, size_t end) { for (...) ... }, /*grain=*/16);
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstddef>

namespace footscan {

// Limits the worker threads of all later parallel loops (0 = hardware concurrency).
void SetNumThreads(int num_threads);
// The number of threads parallel loops may use now.
int NumThreads();

template <typename Function>
void ParallelFor(size_t begin, size_t end, const Function& function, size_t grain = 1) {
  if (end <= begin) return;
  tbb::parallel_for(tbb::blocked_range<size_t>(begin, end, grain),
                    [&](const tbb::blocked_range<size_t>& range) {
                      for (size_t i = range.begin(); i != range.end(); ++i) function(i);
                    });
}

template <typename Function>
void ParallelForRange(size_t begin, size_t end, const Function& function, size_t grain = 1) {
  if (end <= begin) return;
  tbb::parallel_for(tbb::blocked_range<size_t>(begin, end, grain),
                    [&](const tbb::blocked_range<size_t>& range) {
                      function(range.begin(), range.end());
                    });
}

}  // namespace footscan
