# The host runtime (libperfuse_runtime.so): its answers against the core's (runtime_test, which opens it
# with dlopen beside perfuse_core), its std::thread backend on its own (parallel_std_test), and what it
# needs and exports (runtime_library: readelf and nm, as a host's loader sees it).
perfuse_add_gtest(runtime_test runtime_test.cpp LIBS ${CMAKE_DL_LIBS})
target_include_directories(runtime_test PRIVATE ${PROJECT_SOURCE_DIR}/core/c_api)
target_compile_definitions(runtime_test PRIVATE PERFUSE_RUNTIME_LIBRARY="$<TARGET_FILE:perfuse_runtime>"
                                               PERFUSE_VERSION_STRING="${PROJECT_VERSION}"
                                               PERFUSE_OIIOTOOL="${PERFUSE_OIIOTOOL}")
add_dependencies(runtime_test perfuse_runtime)

add_executable(parallel_std_test parallel_std_test.cpp ${PROJECT_SOURCE_DIR}/core/src/base/threads_std.cpp
                                 ${PROJECT_SOURCE_DIR}/core/src/base/error.cpp)
target_include_directories(parallel_std_test PRIVATE ${PROJECT_SOURCE_DIR}/core/include)
target_link_libraries(parallel_std_test PRIVATE GTest::gtest_main Threads::Threads)
gtest_discover_tests(parallel_std_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS cpp)
add_dependencies(perfuse_cpp_tests parallel_std_test)

# The library, and the copy inside each Blender add-on zip (what a user installs).
set(runtime_checked $<TARGET_FILE:perfuse_runtime>)
if(PERFUSE_BUILD_BLENDER_ADDON)
  list(APPEND runtime_checked ${PERFUSE_ADDON_ZIP}
       ${PROJECT_BINARY_DIR}/blender_addon/perfuse-${PROJECT_VERSION}-extension.zip)
endif()
# (Not in the sanitizer configuration: a sanitized library needs the sanitizer's runtime, and is not shipped.)
if(NOT PERFUSE_SANITIZE)
  add_test(NAME runtime_library
           COMMAND ${PERFUSE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_runtime_library.py ${runtime_checked})
  set_tests_properties(runtime_library PROPERTIES LABELS cpp)
endif()
