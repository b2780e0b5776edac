// perfuse/base/parallel.h — the one way the core splits work across threads (oneTBB).
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <string>

#include "perfuse/base/error.h"

namespace perfuse {

// Runs body(begin, end) over [0, count) in chunks of at least `grain`, on `nthreads` threads: 0 the
// process default (perfuse::set_default_threads), 1 the calling thread only, n > 1 an arena of n.
// Throws Error(kInvalidArgument) for a negative nthreads.
template <class Body>
void parallel_chunks(int count, int grain, int nthreads, const Body& body) {
  if (nthreads < 0) {
    throw Error(ErrorCode::kInvalidArgument, "nthreads must be >= 0, got " + std::to_string(nthreads));
  }
  if (count <= 0) return;
  if (nthreads == 1 || count <= grain) {
    body(0, count);
    return;
  }
  auto run = [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, count, grain > 0 ? grain : 1),
                      [&](const tbb::blocked_range<int>& range) { body(range.begin(), range.end()); });
  };
  if (nthreads > 1) {
    tbb::task_arena(nthreads).execute(run);
  } else {
    run();
  }
}

}  // namespace perfuse
