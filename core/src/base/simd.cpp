// simd.cpp — the run-time kernel choice of perfuse/base/simd.h.
#include "perfuse/base/simd.h"

#include <cstdlib>
#include <string_view>

namespace perfuse {

bool cpu_has_avx2_fma() {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool has = [] {
    const char* simd = std::getenv("PERFUSE_SIMD");
    if (simd && std::string_view(simd) == "sse") return false;
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return has;
#else
  return false;
#endif
}

}  // namespace perfuse
