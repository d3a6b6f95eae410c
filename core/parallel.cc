#include "core/parallel.h"

#include <tbb/global_control.h>
#include <tbb/info.h>

#include <memory>
#include <mutex>

namespace footscan {

namespace {
std::mutex g_mutex;
std::unique_ptr<tbb::global_control> g_control;
}  // namespace

void SetNumThreads(int num_threads) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_control.reset();
  if (num_threads > 0) {
    g_control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                      static_cast<size_t>(num_threads));
  }
}

int NumThreads() {
  return static_cast<int>(
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

}  // namespace footscan
