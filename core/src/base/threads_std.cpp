// The std::thread backend of perfuse/base/threads.h and perfuse/base/parallel.h, for the host runtime
// (libperfuse_runtime): a host process (Blender, Maya, Houdini) has its own oneTBB, and a second copy
// in the same process is a known source of crashes, so the runtime brings none. Each parallel call
// starts its workers and joins them before it returns: nothing of ours runs in the host's process
// between calls, and unloading the library leaves no thread behind.
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/threads.h"

namespace perfuse {

namespace {
std::atomic<int> g_threads{0};

// The cores this process may run on (its affinity mask: a farm's cpuset), else the hardware's count.
int available_cores() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    const int count = CPU_COUNT(&set);
    if (count > 0) return count;
  }
  return std::max(1u, std::thread::hardware_concurrency());
}
}  // namespace

void set_default_threads(int nthreads) {
  if (nthreads < 0) {
    throw Error(ErrorCode::kInvalidArgument,
                "thread count must be 0 (all cores) or positive, got " + std::to_string(nthreads));
  }
  g_threads = nthreads;
}

int default_threads() {
  const int set = g_threads;
  return set > 0 ? set : available_cores();
}

int requested_threads() { return g_threads; }

namespace detail {

void parallel_chunks_erased(int count, int grain, int nthreads, ChunkBody body) {
  const int threads = nthreads > 0 ? nthreads : default_threads();
  // About four chunks a thread (an uneven row costs less), never smaller than the grain.
  const int chunk = std::max(grain, (count + threads * 4 - 1) / (threads * 4));
  const int chunks = (count + chunk - 1) / chunk;
  const int workers = std::min(threads, chunks);
  if (workers <= 1) {
    body(0, count);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto work = [&] {
    for (int i = next++; i < chunks; i = next++) {
      try {
        body(i * chunk, std::min(count, (i + 1) * chunk));
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = chunks;  // the other workers stop at their next chunk
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  try {
    for (int t = 1; t < workers; ++t)
      pool.emplace_back(work);
  } catch (...) {  // no thread could be started: the calling thread does the rest
  }
  work();
  for (std::thread& thread : pool)
    thread.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace detail

}  // namespace perfuse
