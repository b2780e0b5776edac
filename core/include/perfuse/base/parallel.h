// perfuse/base/parallel.h — the one way the core splits work across threads.
//
// The header names no threading library: the work is handed to parallel_chunks_erased(), which the
// library the code is linked into defines. libperfuse (and the CLI) use oneTBB
// (core/src/base/threads_tbb.cpp); the host runtime, which must load in a host's process beside the
// host's own oneTBB, uses plain std::thread workers (core/src/base/threads_std.cpp).
#pragma once

#include <string>

#include "perfuse/base/error.h"

namespace perfuse {

namespace detail {
// A borrowed callable body(begin, end): the type-erased form parallel_chunks hands to the backend.
struct ChunkBody {
  const void* body;
  void (*call)(const void* body, int begin, int end);
  void operator()(int begin, int end) const { call(body, begin, end); }
};
// Defined by the threading backend: runs body over [0, count) in chunks of at least `grain` (>= 1) on
// `nthreads` threads (0: the process default, > 1: at most that many). Exceptions thrown by the body
// reach the caller (the first one, when several chunks throw).
void parallel_chunks_erased(int count, int grain, int nthreads, ChunkBody body);
}  // namespace detail

// Runs body(begin, end) over [0, count) in chunks of at least `grain`, on `nthreads` threads: 0 the
// process default (perfuse::set_default_threads), 1 the calling thread only, n > 1 at most n.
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
  detail::parallel_chunks_erased(
      count, grain > 0 ? grain : 1, nthreads,
      {&body, [](const void* b, int begin, int end) { (*static_cast<const Body*>(b))(begin, end); }});
}

}  // namespace perfuse
