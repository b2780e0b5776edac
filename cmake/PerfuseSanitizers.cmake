# The sanitizer and fuzzing configurations (issue 26, docs/hardening.md). Both are separate build folders
# configured with clang; the normal (GCC) build is unchanged by them.
#
#   PERFUSE_SANITIZE=ON  every target compiled and linked with AddressSanitizer (LeakSanitizer included)
#                        and UndefinedBehaviorSanitizer; a UB report aborts like an ASan one, so a test
#                        that triggers either fails. The sanitizer runtime is the shared one
#                        (-shared-libsan), so libperfuse.so and the host runtime, linked with
#                        --no-undefined, link as they are; executables find it through their RUNPATH.
#   PERFUSE_FUZZ=ON      implies PERFUSE_SANITIZE; every target is also compiled with libFuzzer's coverage
#                        instrumentation (-fsanitize=fuzzer-no-link), and tests/fuzz builds one libFuzzer
#                        target per parser (perfuse_fuzz_targets) with its seed corpus.
#
# `make sanitize` and `make fuzz` (the Makefile) configure build-sanitize with both.
if(PERFUSE_FUZZ)
  set(PERFUSE_SANITIZE ON CACHE BOOL "" FORCE)
endif()
if(NOT PERFUSE_SANITIZE)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PERFUSE_SANITIZE / PERFUSE_FUZZ need clang (configure with CC=clang CXX=clang++; "
                      "Debian packages clang and libclang-rt-14-dev), not ${CMAKE_CXX_COMPILER_ID}")
endif()

set(PERFUSE_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
if(PERFUSE_FUZZ)
  list(APPEND PERFUSE_SANITIZER_FLAGS -fsanitize=fuzzer-no-link)
endif()
# Line tables are all a report needs for its file:line frames, and cost far less to compile and link than
# full -g (RelWithDebInfo's): the configuration is built by every `make test`.
foreach(lang C CXX)
  string(REGEX REPLACE "(^| )-g( |$)" " " CMAKE_${lang}_FLAGS_RELWITHDEBINFO "${CMAKE_${lang}_FLAGS_RELWITHDEBINFO}")
endforeach()
add_compile_options(${PERFUSE_SANITIZER_FLAGS} -gline-tables-only)
add_link_options(-fsanitize=address,undefined -shared-libsan)
execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libclang_rt.asan-x86_64.so
                OUTPUT_VARIABLE PERFUSE_ASAN_RUNTIME OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT EXISTS "${PERFUSE_ASAN_RUNTIME}")
  message(FATAL_ERROR "clang's AddressSanitizer runtime is missing (Debian package libclang-rt-14-dev)")
endif()
get_filename_component(PERFUSE_SANITIZER_RUNTIME_DIR ${PERFUSE_ASAN_RUNTIME} DIRECTORY)
add_link_options(-Wl,-rpath,${PERFUSE_SANITIZER_RUNTIME_DIR})
# The run-time options (ASAN_OPTIONS, UBSAN_OPTIONS, LSAN_OPTIONS) are set by the Makefile's sanitize and
# fuzz targets, for the build (GoogleTest's test discovery runs each test binary) and for ctest.
