// The std::thread backend of perfuse/base/threads.h and perfuse/base/parallel.h, for the host runtime
// (libperfuse_runtime): a host process (Blender, Maya, Houdini) has its own oneTBB, and a second copy
// in the same process is a known source of crashes, so the runtime brings none. A small pool of
// workers (started on first use, idle on a condition variable between calls) does the chunks with the
// calling thread; unloading the library or leaving the process stops and joins them.
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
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

int requested_threads() {
  return g_threads;
}

namespace detail {

namespace {

// The runtime's workers: started on the first parallel call, kept for the next (a geometric-mode handler
// runs every frame, and starting threads each time made its cost jitter inside a host), stopped and
// joined when the library is unloaded or the process exits. One job at a time; a parallel call from a
// worker, or while another job runs, runs on its caller's thread.
class Pool {
 public:
  ~Pool() { stop(); }

  // Runs body over `chunks` chunks of `chunk` indices (the last one shorter) on `threads` threads (the
  // caller and threads - 1 workers); false when the pool is busy (the caller then does the work itself).
  bool run(int count, int chunk, int chunks, int threads, ChunkBody body, std::exception_ptr& failure) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (busy_ || t_in_worker) return false;
    busy_ = true;
    ensure(threads - 1);
    job_ = {count, chunk, chunks, body};
    next_ = 0;
    active_ = static_cast<int>(threads_.size());
    failure_ = nullptr;
    ++generation_;
    lock.unlock();
    wake_.notify_all();
    work();
    lock.lock();
    done_.wait(lock, [&] { return active_ == 0; });
    failure = failure_;
    busy_ = false;
    return true;
  }

 private:
  struct Job {
    int count = 0, chunk = 1, chunks = 0;
    ChunkBody body{nullptr, nullptr};
  };

  void ensure(int wanted) {  // with mutex_ held
    if (static_cast<int>(threads_.size()) == wanted) return;
    stop_locked_and_join();
    stopping_ = false;
    for (int t = 0; t < wanted; ++t) {
      try {
        threads_.emplace_back([this] { loop(); });
      } catch (...) {
        break;  // fewer workers: the caller does more
      }
    }
  }

  void stop() {
    std::unique_lock<std::mutex> lock(mutex_);
    stop_locked_and_join(&lock);
  }

  void stop_locked_and_join(std::unique_lock<std::mutex>* lock = nullptr) {
    stopping_ = true;
    std::vector<std::thread> threads = std::move(threads_);
    threads_.clear();
    if (lock) lock->unlock();
    wake_.notify_all();
    for (std::thread& thread : threads) {
      if (lock) {
        thread.join();
      } else {
        // Called with mutex_ held by this thread: the workers need it to see stopping_, so release it.
        mutex_.unlock();
        thread.join();
        mutex_.lock();
      }
    }
    if (lock) lock->lock();
  }

  void loop() {
    t_in_worker = true;
    std::uint64_t seen = 0;
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return stopping_ || generation_ != seen; });
      if (stopping_) return;
      seen = generation_;
      lock.unlock();
      work();
      lock.lock();
      if (--active_ == 0) done_.notify_all();
    }
  }

  void work() {
    for (int i = next_++; i < job_.chunks; i = next_++) {
      try {
        job_.body(i * job_.chunk, std::min(job_.count, (i + 1) * job_.chunk));
      } catch (...) {
        std::lock_guard<std::mutex> guard(failure_mutex_);
        if (!failure_) failure_ = std::current_exception();
        next_ = job_.chunks;  // the others stop at their next chunk
      }
    }
  }

  static thread_local bool t_in_worker;
  std::mutex mutex_, failure_mutex_;
  std::condition_variable wake_, done_;
  std::vector<std::thread> threads_;
  Job job_;
  std::atomic<int> next_{0};
  int active_ = 0;
  std::uint64_t generation_ = 0;
  bool busy_ = false, stopping_ = false;
  std::exception_ptr failure_;
};

thread_local bool Pool::t_in_worker = false;

Pool& pool() {
  static Pool instance;
  return instance;
}

}  // namespace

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
  std::exception_ptr failure;
  if (!pool().run(count, chunk, chunks, threads, body, failure)) {
    body(0, count);  // nested, or the pool is busy with another caller's job: this thread does it all
    return;
  }
  if (failure) std::rethrow_exception(failure);
}

}  // namespace detail

}  // namespace perfuse
