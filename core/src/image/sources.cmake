# core/image — planar float maps, their ops, and file I/O: OpenImageIO in libperfuse (io.cpp), a
# compiled-in OpenEXR reader and writer (tinyexr + static zlib) in the host runtime (io_exr.cpp).
perfuse_module_sources(
  RUNTIME ${CMAKE_CURRENT_LIST_DIR}/map.cpp ${CMAKE_CURRENT_LIST_DIR}/map_algo.cpp
          ${CMAKE_CURRENT_LIST_DIR}/io_common.cpp
  CORE_ONLY ${CMAKE_CURRENT_LIST_DIR}/io.cpp
  RUNTIME_ONLY ${CMAKE_CURRENT_LIST_DIR}/io_exr.cpp)
