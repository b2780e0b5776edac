# perfuse::core — the core (image, colour, spectral, geometry, blend, rig), a static library.
# perfuse::perfuse — the C ABI over it (libperfuse.so), for pipeline scripts, the farm and the CLI's peers.
# perfuse::runtime — the host runtime (libperfuse_runtime.so): the part of the C ABI a host (Blender, Maya,
#   Houdini) calls at animation time, built from the same sources with no shared library but the C
#   library, libm and the loader, so it loads beside the host's own OpenImageIO, OpenColorIO and oneTBB.

# The built-in OpenColorIO config is compiled in, so the library works wherever it is copied.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/ocio/perfuse.ocio PERFUSE_BUILTIN_OCIO_CONFIG)
configure_file(src/color/builtin_config.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_config.cpp @ONLY)
configure_file(src/base/version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/ocio/perfuse.ocio)

add_library(perfuse_core STATIC
  ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_config.cpp)
# Each module lists its own sources in src/<module>/sources.cmake, so adding a module touches only its
# own folder. perfuse_module_sources(RUNTIME ... CORE_ONLY ... RUNTIME_ONLY ...): RUNTIME sources go into
# perfuse_core and the host runtime, CORE_ONLY into perfuse_core, RUNTIME_ONLY into the host runtime (the
# std::thread and compiled-in OpenEXR implementations of what perfuse_core does with oneTBB and
# OpenImageIO). A module with no host-runtime part calls target_sources(perfuse_core ...) directly.
# Layers: base <- image <- color <- ...
set(PERFUSE_RUNTIME_SOURCES "")
macro(perfuse_module_sources)
  cmake_parse_arguments(PERFUSE_MODULE "" "" "RUNTIME;CORE_ONLY;RUNTIME_ONLY" ${ARGN})
  target_sources(perfuse_core PRIVATE ${PERFUSE_MODULE_RUNTIME} ${PERFUSE_MODULE_CORE_ONLY})
  list(APPEND PERFUSE_RUNTIME_SOURCES ${PERFUSE_MODULE_RUNTIME} ${PERFUSE_MODULE_RUNTIME_ONLY})
endmacro()
foreach(module base image color spectral geometry blend rig)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${module}/sources.cmake)
    include(src/${module}/sources.cmake)
  endif()
endforeach()
add_library(perfuse::core ALIAS perfuse_core)
set_target_properties(perfuse_core PROPERTIES EXPORT_NAME core)
target_include_directories(perfuse_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(perfuse_core
  PUBLIC TBB::tbb
  PRIVATE OpenImageIO::OpenImageIO OpenColorIO::OpenColorIO fmt::fmt Threads::Threads)
target_compile_options(perfuse_core PRIVATE -Wall -Wextra)

add_library(perfuse SHARED c_api/perfuse_c.cpp c_api/perfuse_c_color.cpp)
add_library(perfuse::perfuse ALIAS perfuse)
set_target_properties(perfuse PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(perfuse PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/c_api>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(perfuse PRIVATE perfuse_core)
target_link_options(perfuse PRIVATE -Wl,--no-undefined -Wl,--exclude-libs,ALL)
target_compile_options(perfuse PRIVATE -Wall -Wextra)

# The host runtime. The same sources as perfuse_core's runtime part, compiled again with header-only fmt,
# linked with tinyexr (compiled in, core/src/image/io_exr.cpp), a static zlib, a static libstdc++ and
# libgcc; only perfuse_* symbols exported (c_api/perfuse_runtime.map). tests/core/runtime checks its
# NEEDED list and its exports.
find_path(PERFUSE_TINYEXR_INCLUDE_DIR tinyexr.h)
find_library(PERFUSE_ZLIB_STATIC NAMES libz.a)
if(NOT PERFUSE_TINYEXR_INCLUDE_DIR OR NOT PERFUSE_ZLIB_STATIC)
  message(FATAL_ERROR "The host runtime needs tinyexr.h (Debian package libtinyexr-dev) and a static zlib "
                      "(libz.a, Debian package zlib1g-dev): ${PERFUSE_INSTALL_HINT}")
endif()
add_library(perfuse_runtime SHARED ${PERFUSE_RUNTIME_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp
                                   c_api/perfuse_c.cpp)
add_library(perfuse::runtime ALIAS perfuse_runtime)
set_target_properties(perfuse_runtime PROPERTIES
  EXPORT_NAME runtime VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/c_api/perfuse_runtime.map)
target_include_directories(perfuse_runtime
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/c_api> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${PERFUSE_TINYEXR_INCLUDE_DIR})
target_compile_definitions(perfuse_runtime PRIVATE PERFUSE_HOST_RUNTIME=1)
target_link_libraries(perfuse_runtime PRIVATE fmt::fmt-header-only nlohmann_json::nlohmann_json
                                              ${PERFUSE_ZLIB_STATIC} Threads::Threads)
target_link_options(perfuse_runtime PRIVATE -static-libstdc++ -static-libgcc -Wl,--no-undefined
                    -Wl,--exclude-libs,ALL -Wl,--as-needed
                    -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/c_api/perfuse_runtime.map)
target_compile_options(perfuse_runtime PRIVATE -Wall -Wextra)

add_subdirectory(capture)

install(TARGETS perfuse_core perfuse perfuse_runtime EXPORT PerfuseTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/perfuse DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES c_api/perfuse.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/perfuse)
# The Python binding goes beside the library's folder: <prefix>/lib/python3/dist-packages/perfuse.
install(DIRECTORY python/perfuse DESTINATION ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages
        PATTERN __pycache__ EXCLUDE)
# perfuse-farm (perfuse.farm, docs/farm.md): the binding's console entry, beside the perfuse command.
install(PROGRAMS python/scripts/perfuse-farm DESTINATION ${CMAKE_INSTALL_BINDIR})
