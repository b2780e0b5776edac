# core/base — errors, atomic writes, progress, threads, frame lists, sequences (frame patterns, the output
# policy, per-frame failures), file kinds, SIMD dispatch. Layers: none below.
# Threads: oneTBB in libperfuse, std::thread in the host runtime (perfuse/base/parallel.h).
perfuse_module_sources(
  RUNTIME ${CMAKE_CURRENT_LIST_DIR}/error.cpp ${CMAKE_CURRENT_LIST_DIR}/atomic_file.cpp
          ${CMAKE_CURRENT_LIST_DIR}/progress.cpp ${CMAKE_CURRENT_LIST_DIR}/frame_list.cpp
          ${CMAKE_CURRENT_LIST_DIR}/simd.cpp ${CMAKE_CURRENT_LIST_DIR}/sequence.cpp
          ${CMAKE_CURRENT_LIST_DIR}/file_kind.cpp ${CMAKE_CURRENT_LIST_DIR}/input_limits.cpp
  CORE_ONLY ${CMAKE_CURRENT_LIST_DIR}/threads_tbb.cpp
  RUNTIME_ONLY ${CMAKE_CURRENT_LIST_DIR}/threads_std.cpp)
