// The oneTBB threading backend of perfuse/base/threads.h and perfuse/base/parallel.h (libperfuse, the
// CLI, the capture suite). The host runtime links core/src/base/threads_std.cpp instead.
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <memory>
#include <mutex>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/threads.h"

namespace perfuse {

namespace {
std::mutex g_threads_mutex;
std::unique_ptr<tbb::global_control> g_thread_limit;
int g_threads = 0;
}  // namespace

void set_default_threads(int nthreads) {
  if (nthreads < 0) {
    throw Error(ErrorCode::kInvalidArgument,
                "thread count must be 0 (all cores) or positive, got " + std::to_string(nthreads));
  }
  std::lock_guard<std::mutex> lock(g_threads_mutex);
  g_thread_limit.reset();
  if (nthreads > 0) {
    g_thread_limit =
        std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, nthreads);
  }
  g_threads = nthreads;
}

int default_threads() {
  std::lock_guard<std::mutex> lock(g_threads_mutex);
  return g_threads > 0 ? g_threads : tbb::info::default_concurrency();
}

int requested_threads() {
  std::lock_guard<std::mutex> lock(g_threads_mutex);
  return g_threads;
}

namespace detail {

void parallel_chunks_erased(int count, int grain, int nthreads, ChunkBody body) {
  auto run = [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, count, grain),
                      [&](const tbb::blocked_range<int>& range) { body(range.begin(), range.end()); });
  };
  if (nthreads > 1) {
    tbb::task_arena(nthreads).execute(run);
  } else {
    run();
  }
}

}  // namespace detail

}  // namespace perfuse
