# core/blend — local statistics and histogram matching (docs/science.md §4). Layers: uses base and image only.
perfuse_module_sources(
  RUNTIME ${CMAKE_CURRENT_LIST_DIR}/disc_statistics.cpp
  CORE_ONLY ${CMAKE_CURRENT_LIST_DIR}/match.cpp)
# The disc statistics' output loop takes square roots of values it has clamped to >= 0: without errno
# the compiler vectorises it.
set_source_files_properties(${CMAKE_CURRENT_LIST_DIR}/disc_statistics.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
