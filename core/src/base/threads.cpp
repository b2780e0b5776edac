#include "perfuse/base/threads.h"

#include <tbb/global_control.h>
#include <tbb/info.h>

#include <OpenImageIO/imageio.h>

#include <memory>
#include <mutex>

#include "perfuse/base/error.h"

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
  OIIO::attribute("threads", nthreads);
}

int default_threads() {
  std::lock_guard<std::mutex> lock(g_threads_mutex);
  return g_threads > 0 ? g_threads : tbb::info::default_concurrency();
}

}  // namespace perfuse
