// The host runtime's std::thread backend of perfuse/base/parallel.h (core/src/base/threads_std.cpp),
// compiled here on its own: every index once, whatever the count, grain and threads; the body's
// exception reaches the caller; the thread count follows set_default_threads.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/threads.h"

namespace {

const std::thread::id caller = std::this_thread::get_id();

TEST(ParallelStd, CoversEveryIndexExactlyOnceInChunksOfAtLeastTheGrain) {
  for (int count : {1, 2, 7, 64, 1000, 4097}) {
    for (int grain : {1, 3, 16, 5000}) {
      for (int threads : {0, 1, 2, 3, 8}) {
        std::vector<std::atomic<int>> hits(count);
        std::atomic<int> short_chunks{0};
        perfuse::parallel_chunks(count, grain, threads, [&](int begin, int end) {
          if (end - begin < grain && end != count) ++short_chunks;
          for (int i = begin; i < end; ++i)
            ++hits[i];
        });
        for (int i = 0; i < count; ++i)
          ASSERT_EQ(hits[i].load(), 1) << "count " << count << " grain " << grain << " threads " << threads;
        EXPECT_EQ(short_chunks.load(), 0);
      }
    }
  }
}

TEST(ParallelStd, UsesSeveralThreadsAndAtMostTheNumberAsked) {
  std::mutex mutex;
  std::set<std::thread::id> ids;
  perfuse::parallel_chunks(64, 1, 3, [&](int, int) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    std::lock_guard<std::mutex> lock(mutex);
    ids.insert(std::this_thread::get_id());
  });
  EXPECT_GE(ids.size(), 2u);
  EXPECT_LE(ids.size(), 3u);
}

TEST(ParallelStd, TheBodysExceptionReachesTheCaller) {
  std::atomic<int> calls{0};
  EXPECT_THROW(perfuse::parallel_chunks(1000, 1, 4,
                                        [&](int begin, int) {
                                          ++calls;
                                          if (begin >= 500) throw std::runtime_error("chunk failed");
                                        }),
               std::runtime_error);
  EXPECT_GT(calls.load(), 0);
  EXPECT_THROW(perfuse::parallel_chunks(10, 1, -1, [](int, int) {}), perfuse::Error);
}

TEST(ParallelStd, KeepsItsWorkersFromCallToCall) {
  auto worker_ids = [] {
    std::mutex mutex;
    std::set<std::thread::id> ids;
    perfuse::parallel_chunks(64, 1, 3, [&](int, int) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      std::lock_guard<std::mutex> lock(mutex);
      if (std::this_thread::get_id() != caller) ids.insert(std::this_thread::get_id());
    });
    return ids;
  };
  const std::set<std::thread::id> first = worker_ids(), second = worker_ids();
  ASSERT_FALSE(second.empty());
  for (const auto& id : second)
    EXPECT_TRUE(first.count(id)) << "a new thread in the second call";
}

TEST(ParallelStd, NestedAndConcurrentCallsCoverEveryIndex) {
  // A parallel call inside a chunk runs on that chunk's thread; two callers at once both finish.
  std::vector<std::atomic<int>> hits(200 * 50);
  auto nested = [&] {
    perfuse::parallel_chunks(200, 1, 2, [&](int begin, int end) {
      for (int i = begin; i < end; ++i)
        perfuse::parallel_chunks(50, 1, 2, [&](int b, int e) {
          for (int j = b; j < e; ++j)
            ++hits[i * 50 + j];
        });
    });
  };
  std::thread other(nested);
  nested();
  other.join();
  for (std::size_t k = 0; k < hits.size(); ++k)
    ASSERT_EQ(hits[k].load(), 2) << k;
}

TEST(ParallelStd, TheDefaultThreadCountFollowsSetDefaultThreads) {
  EXPECT_GE(perfuse::default_threads(), 1);
  perfuse::set_default_threads(5);
  EXPECT_EQ(perfuse::default_threads(), 5);
  EXPECT_EQ(perfuse::requested_threads(), 5);
  perfuse::set_default_threads(0);
  EXPECT_EQ(perfuse::requested_threads(), 0);
  EXPECT_GE(perfuse::default_threads(), 1);
  EXPECT_THROW(perfuse::set_default_threads(-2), perfuse::Error);
}

}  // namespace
