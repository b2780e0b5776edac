# core/base — errors, atomic writes, progress, threads, frame lists, SIMD dispatch. Layers: none below.
# Threads: oneTBB in libperfuse, std::thread in the host runtime (perfuse/base/parallel.h).
perfuse_module_sources(
  RUNTIME ${CMAKE_CURRENT_LIST_DIR}/error.cpp ${CMAKE_CURRENT_LIST_DIR}/atomic_file.cpp
          ${CMAKE_CURRENT_LIST_DIR}/progress.cpp ${CMAKE_CURRENT_LIST_DIR}/frame_list.cpp
          ${CMAKE_CURRENT_LIST_DIR}/simd.cpp
  CORE_ONLY ${CMAKE_CURRENT_LIST_DIR}/threads_tbb.cpp
  RUNTIME_ONLY ${CMAKE_CURRENT_LIST_DIR}/threads_std.cpp)
