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

# The modules, each its own target (an OBJECT library perfuse_<module>) with its declared dependencies:
# base <- image <- color <- spectral; image <- geometry; image <- blend <- rig (docs/architecture.md,
# "Layers"; the test module_layers checks the picture against these targets). A module's include path
# holds only its own and its dependencies' public headers (a folder of links per module,
# <build>/core/module_include/<module>/perfuse/<dependency>), so an upward include fails to compile;
# its private headers stay in src/<module>/. perfuse_core, the static library everything links, is the
# modules' objects together; libperfuse.so and the host runtime are built from it and from the same
# sources as before.
set(PERFUSE_MODULES base image color spectral geometry blend rig)
set(PERFUSE_MODULE_DEPENDS_base "")
set(PERFUSE_MODULE_DEPENDS_image base)
set(PERFUSE_MODULE_DEPENDS_color image)
set(PERFUSE_MODULE_DEPENDS_spectral color)
set(PERFUSE_MODULE_DEPENDS_geometry image)
set(PERFUSE_MODULE_DEPENDS_blend image)
set(PERFUSE_MODULE_DEPENDS_rig blend)
# Third-party libraries each module compiles against (what perfuse_core linked before, split by user).
set(PERFUSE_MODULE_LIBRARIES_base fmt::fmt Threads::Threads)
set(PERFUSE_MODULE_LIBRARIES_image OpenImageIO::OpenImageIO fmt::fmt)
set(PERFUSE_MODULE_LIBRARIES_color OpenColorIO::OpenColorIO fmt::fmt)
set(PERFUSE_MODULE_LIBRARIES_spectral fmt::fmt)
set(PERFUSE_MODULE_LIBRARIES_geometry fmt::fmt)
set(PERFUSE_MODULE_LIBRARIES_blend fmt::fmt)
set(PERFUSE_MODULE_LIBRARIES_rig fmt::fmt)

# perfuse_module_closure(module out): the module and every module below it.
function(perfuse_module_closure module out)
  set(closure ${module})
  foreach(dependency IN LISTS PERFUSE_MODULE_DEPENDS_${module})
    perfuse_module_closure(${dependency} below)
    list(APPEND closure ${below})
  endforeach()
  list(REMOVE_DUPLICATES closure)
  set(${out} ${closure} PARENT_SCOPE)
endfunction()

add_library(perfuse_core STATIC)
# Each module lists its own sources in src/<module>/sources.cmake, so adding a module touches only its
# own folder. perfuse_module_sources(RUNTIME ... CORE_ONLY ... RUNTIME_ONLY ...): RUNTIME sources go into
# the module (so perfuse_core) and the host runtime, CORE_ONLY into the module, RUNTIME_ONLY into the host
# runtime (the std::thread and compiled-in OpenEXR implementations of what perfuse_core does with oneTBB
# and OpenImageIO). A module with no host-runtime part calls target_sources(${PERFUSE_MODULE_TARGET} ...)
# directly; its third-party libraries go on ${PERFUSE_MODULE_TARGET} too.
set(PERFUSE_RUNTIME_SOURCES "")
macro(perfuse_module_sources)
  cmake_parse_arguments(PERFUSE_MODULE "" "" "RUNTIME;CORE_ONLY;RUNTIME_ONLY" ${ARGN})
  target_sources(${PERFUSE_MODULE_TARGET} PRIVATE ${PERFUSE_MODULE_RUNTIME} ${PERFUSE_MODULE_CORE_ONLY})
  list(APPEND PERFUSE_RUNTIME_SOURCES ${PERFUSE_MODULE_RUNTIME} ${PERFUSE_MODULE_RUNTIME_ONLY})
endmacro()
foreach(module IN LISTS PERFUSE_MODULES)
  set(PERFUSE_MODULE_TARGET perfuse_${module})
  add_library(${PERFUSE_MODULE_TARGET} OBJECT)
  set(root ${CMAKE_CURRENT_BINARY_DIR}/module_include/${module})
  file(REMOVE_RECURSE ${root})
  file(MAKE_DIRECTORY ${root}/perfuse)
  perfuse_module_closure(${module} visible)
  foreach(header_module IN LISTS visible)
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/include/perfuse/${header_module} ${root}/perfuse/${header_module}
         SYMBOLIC)
  endforeach()
  target_include_directories(${PERFUSE_MODULE_TARGET} PUBLIC ${root})
  foreach(dependency IN LISTS PERFUSE_MODULE_DEPENDS_${module})
    target_link_libraries(${PERFUSE_MODULE_TARGET} PUBLIC perfuse_${dependency})
  endforeach()
  target_link_libraries(${PERFUSE_MODULE_TARGET} PRIVATE ${PERFUSE_MODULE_LIBRARIES_${module}})
  target_compile_options(${PERFUSE_MODULE_TARGET} PRIVATE -Wall -Wextra)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${module}/sources.cmake)
    include(src/${module}/sources.cmake)
  endif()
  target_sources(perfuse_core PRIVATE $<TARGET_OBJECTS:${PERFUSE_MODULE_TARGET}>)
endforeach()
target_sources(perfuse_base PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp)
# oneTBB is in base's interface (parallel.h's oneTBB backend), as it is in perfuse_core's.
target_link_libraries(perfuse_base PUBLIC TBB::tbb)
target_sources(perfuse_color PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_config.cpp)
# The modules' declared dependencies as built, for the test that checks docs/architecture.md against them.
set(PERFUSE_MODULE_GRAPH "")
foreach(module IN LISTS PERFUSE_MODULES)
  get_target_property(linked perfuse_${module} LINK_LIBRARIES)
  list(FILTER linked INCLUDE REGEX "^perfuse_")
  list(TRANSFORM linked REPLACE "^perfuse_" "")
  list(JOIN linked " " linked)
  string(APPEND PERFUSE_MODULE_GRAPH "${module}: ${linked}\n")
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/module_graph.txt "${PERFUSE_MODULE_GRAPH}")
set(PERFUSE_MODULE_GRAPH_FILE ${CMAKE_CURRENT_BINARY_DIR}/module_graph.txt CACHE INTERNAL "")

add_library(perfuse::core ALIAS perfuse_core)
set_target_properties(perfuse_core PROPERTIES EXPORT_NAME core)
target_include_directories(perfuse_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(perfuse_core
  PUBLIC TBB::tbb
  PRIVATE OpenImageIO::OpenImageIO OpenColorIO::OpenColorIO fmt::fmt Threads::Threads Eigen3::Eigen
          nlohmann_json::nlohmann_json ${OPENSUBDIV_OSDCPU_LIBRARY})
target_compile_options(perfuse_core PRIVATE -Wall -Wextra)

add_library(perfuse SHARED c_api/perfuse_c.cpp c_api/perfuse_c_sequence.cpp c_api/perfuse_c_color.cpp)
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
# NEEDED list and its exports. -z nodelete: dlclose leaves it loaded, as no host unloads it (ctypes never
# does); unloading a library with its own libstdc++ would drop that libstdc++'s 72 704-byte exception
# pool, malloc'ed when it loads, on every load and close (LeakSanitizer's report in the HostRuntime tests).
find_path(PERFUSE_TINYEXR_INCLUDE_DIR tinyexr.h)
find_library(PERFUSE_ZLIB_STATIC NAMES libz.a)
if(NOT PERFUSE_TINYEXR_INCLUDE_DIR OR NOT PERFUSE_ZLIB_STATIC)
  message(FATAL_ERROR "The host runtime needs tinyexr.h (Debian package libtinyexr-dev) and a static zlib "
                      "(libz.a, Debian package zlib1g-dev): ${PERFUSE_INSTALL_HINT}")
endif()
add_library(perfuse_runtime SHARED ${PERFUSE_RUNTIME_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp
                                   c_api/perfuse_c.cpp c_api/perfuse_c_sequence.cpp)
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
                    -Wl,--exclude-libs,ALL -Wl,--as-needed -Wl,-z,nodelete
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
