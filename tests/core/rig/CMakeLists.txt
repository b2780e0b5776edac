perfuse_add_gtest(rig_test weights_test.cpp build_rig_test.cpp rig_folder_test.cpp rig_graph_test.cpp
                  rig_states_test.cpp rig_blending_test.cpp build_rig_folder_test.cpp
                  evaluate_sequence_test.cpp)
# The evaluation's baseline (SSE2) kernels, which AVX2 machines otherwise never run: the whole suite again.
add_test(NAME rig_test_baseline_kernels COMMAND rig_test)
set_tests_properties(rig_test_baseline_kernels PROPERTIES ENVIRONMENT "PERFUSE_SIMD=sse" LABELS cpp)

# The libFuzzer target for the rig.json loader needs clang (libFuzzer is clang's). The loader's own
# sources are compiled into it with coverage instrumentation; the rest comes from perfuse_core. The test
# runs it briefly from a seed corpus (a valid rig.json), on a copy so the checked-in corpus stays as is.
find_program(PERFUSE_CLANGXX clang++)
if(PERFUSE_CLANGXX AND NOT DEFINED PERFUSE_CLANG_HAS_LIBFUZZER)
  # Whether this clang++ links libFuzzer (its runtime ships separately on some systems).
  set(probe ${CMAKE_CURRENT_BINARY_DIR}/libfuzzer_probe)
  file(WRITE ${probe}.cpp "#include <cstddef>\n#include <cstdint>\n"
       "extern \"C\" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) { return 0; }\n")
  execute_process(COMMAND ${PERFUSE_CLANGXX} -fsanitize=fuzzer,address ${probe}.cpp -o ${probe}
                  RESULT_VARIABLE probe_result OUTPUT_QUIET ERROR_QUIET)
  if(probe_result EQUAL 0)
    set(PERFUSE_CLANG_HAS_LIBFUZZER ON CACHE BOOL "clang++ links -fsanitize=fuzzer")
  else()
    set(PERFUSE_CLANG_HAS_LIBFUZZER OFF CACHE BOOL "clang++ links -fsanitize=fuzzer")
  endif()
endif()
# (In the PERFUSE_FUZZ configuration tests/fuzz builds this target with the others.)
if(PERFUSE_CLANGXX AND PERFUSE_CLANG_HAS_LIBFUZZER AND NOT PERFUSE_FUZZ)
  set(fuzz_binary ${CMAKE_CURRENT_BINARY_DIR}/rig_json_fuzz)
  set(fuzz_sources ${CMAKE_CURRENT_SOURCE_DIR}/rig_json_fuzz.cpp ${PROJECT_SOURCE_DIR}/core/src/rig/rig_folder.cpp
                   ${PROJECT_SOURCE_DIR}/core/src/rig/weights.cpp)
  add_custom_command(
    OUTPUT ${fuzz_binary}
    COMMAND ${PERFUSE_CLANGXX} -std=c++17 -g -O1 -fsanitize=fuzzer,address -I${PROJECT_SOURCE_DIR}/core/include
            ${fuzz_sources} -o ${fuzz_binary} $<TARGET_FILE:perfuse_core> -lOpenImageIO -lOpenImageIO_Util
            -lOpenColorIO -lfmt -ltbb -lpthread
    DEPENDS ${fuzz_sources} perfuse_core
    COMMENT "Building the rig.json fuzz target with clang"
    VERBATIM)
  # The target is named apart from the binary: Ninja refuses a phony target and a file of one path.
  add_custom_target(rig_json_fuzz_build ALL DEPENDS ${fuzz_binary})
  add_test(NAME rig_json_fuzz
           COMMAND sh -c "rm -rf corpus && cp -r '${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus' corpus && \
'${fuzz_binary}' -runs=20000 -max_len=8192 -rss_limit_mb=1024 corpus"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(rig_json_fuzz PROPERTIES LABELS fuzz TIMEOUT 120)
endif()
