# libFuzzer targets, one per parser Perfuse wrote (issue 26; docs/hardening.md, docs/input_formats.md).
# Built only in the PERFUSE_FUZZ configuration (clang, cmake/PerfuseSanitizers.cmake): the libraries are
# compiled with ASan + UBSan and -fsanitize=fuzzer-no-link, each target links -fsanitize=fuzzer. Each has a
# seed corpus in corpus/<name>/. ctest runs every target briefly on a copy of its corpus (label fuzz);
# `make fuzz` runs them longer (scripts/run_fuzzers.sh).
set(PERFUSE_FUZZ_TARGETS
    obj ply chart_csv chart_cgats spectral_table camera_response camera_json chart_samples weights_curve
    session_manifest take_manifest colmap_rig opencv_rig raw_tiff rig_json)
# Runs per target in the ctest smoke run: a few seconds each on this machine.
set(PERFUSE_FUZZ_SMOKE_RUNS 2000 CACHE STRING "libFuzzer -runs for each fuzz target under ctest")

add_custom_target(perfuse_fuzz_targets)
foreach(name ${PERFUSE_FUZZ_TARGETS})
  add_executable(${name}_fuzz ${name}_fuzz.cpp)
  target_link_libraries(${name}_fuzz PRIVATE perfuse::core perfuse::capture)
  target_include_directories(${name}_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # -fsanitize=fuzzer makes clang put -lstdc++ (for libFuzzer) ahead of the shared ASan runtime on the
  # link line, so libstdc++ would load first and the target would stop at start with "ASan runtime does
  # not come first in initial library list". -nostdlib++ drops the driver's -lstdc++; the one linked
  # here comes after the runtime (readelf -d: libclang_rt.asan first among NEEDED).
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer -nostdlib++)
  target_link_libraries(${name}_fuzz PRIVATE stdc++)
  set_target_properties(${name}_fuzz PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  add_dependencies(perfuse_fuzz_targets ${name}_fuzz)
  add_test(NAME fuzz_${name}
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/run_fuzzers.sh --runs ${PERFUSE_FUZZ_SMOKE_RUNS}
                   --bin ${PROJECT_BINARY_DIR}/fuzz --work ${CMAKE_CURRENT_BINARY_DIR}/work ${name})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 300)
endforeach()
