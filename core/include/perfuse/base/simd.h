// perfuse/base/simd.h — which vector kernels this process runs.
//
// The build targets baseline x86-64 (SSE2). A hot kernel that gains from AVX2 has a second version
// compiled with __attribute__((target("avx2,fma"))) and is chosen at run time by cpu_has_avx2_fma().
// PERFUSE_SIMD=sse in the environment keeps the baseline kernels, so a benchmark can run both side by side
// and a test can check that both give the same answer.
#pragma once

namespace perfuse {

// True where the CPU has AVX2 and FMA and PERFUSE_SIMD is not "sse" (read once per process).
bool cpu_has_avx2_fma();

}  // namespace perfuse
