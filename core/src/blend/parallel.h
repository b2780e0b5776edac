// Internal to core/src/blend and core/src/rig: the thread contract of perfuse/image/map_algo.h.
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace perfuse::blend::detail {

// Runs body(begin, end) over [0, count) in chunks of at least `grain`, on nthreads threads
// (0: the process default, 1: the calling thread).
template <class Body>
void parallel_chunks(int count, int grain, int nthreads, const Body& body) {
  if (nthreads < 0) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("nthreads must be >= 0, got {}", nthreads));
  }
  if (nthreads == 1 || count <= grain) {
    if (count > 0) body(0, count);
    return;
  }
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

}  // namespace perfuse::blend::detail
