# Tests mirror sources: tests/core/<module>/<name>_test.cpp for core/src/<module>/<name>.cpp.
# Every test asserts numbers against an independent expectation (analytic, published, a second method).
include(GoogleTest)

# Every GoogleTest executable (label cpp), so that the sanitizer configuration of `make test` builds just
# them and the fuzz targets (the Makefile's sanitize-build), not the CLI's and the hosts' packaging.
add_custom_target(perfuse_cpp_tests)

# perfuse_add_gtest(NAME source... [LIBS lib...]) — one GoogleTest executable, its tests registered with ctest.
function(perfuse_add_gtest name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE perfuse::core GTest::gtest_main ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/core)
  target_compile_definitions(${name} PRIVATE
    PERFUSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PERFUSE_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS cpp)
  add_dependencies(perfuse_cpp_tests ${name})
endfunction()

# Python and integration tests run in Debian's python3 with the freshly built library and CLI.
set(PERFUSE_TEST_ENV
  "PERFUSE_LIBRARY=$<TARGET_FILE:perfuse>"
  "PERFUSE_CLI=$<TARGET_FILE:perfuse_cli>"
  "PERFUSE_OIIOTOOL=${PERFUSE_OIIOTOOL}"
  "PYTHONPATH=${PROJECT_SOURCE_DIR}/core/python"
  "PYTHONDONTWRITEBYTECODE=1")

# perfuse_add_pytest(NAME path) — a pytest file or folder run by Debian's python3.
function(perfuse_add_pytest name path)
  add_test(NAME ${name}
           COMMAND ${PERFUSE_DEBIAN_PYTHON} -m pytest -q -p no:cacheprovider ${path}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${PERFUSE_TEST_ENV}" LABELS python)
endfunction()

add_subdirectory(core)
if(PERFUSE_FUZZ)
  add_subdirectory(fuzz)
endif()
add_subdirectory(python)
add_subdirectory(integration)
add_subdirectory(farm)
add_subdirectory(docs)
add_subdirectory(architecture)
if(PERFUSE_BUILD_MAYA_PLUGIN AND PERFUSE_BUILD_HOUDINI_HDA)
  add_subdirectory(hosts)
endif()
if(PERFUSE_BUILD_BLENDER_ADDON)
  add_subdirectory(blender)
endif()

if(PERFUSE_CLANG_FORMAT)
  add_test(NAME format COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_format.sh ${PERFUSE_CLANG_FORMAT}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(format PROPERTIES LABELS format)
endif()

# docs/cli.md is generated from the program's --help: it must agree with the program.
add_test(NAME cli_reference
         COMMAND ${PERFUSE_DEBIAN_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/cli_reference.py --check
                 --perfuse $<TARGET_FILE:perfuse_cli>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_reference PROPERTIES LABELS docs)

# The main job (make demo) on the bundled sample, its ground-truth errors against the documented figures.
perfuse_add_pytest(main_job tests/main_job)
