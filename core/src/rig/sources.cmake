# core/rig — the appearance rig: build, wheel, evaluation, folder on disk, host graph (docs/science.md §4; thesis §4, §5).
# Layers: uses base, image and blend.
perfuse_module_sources(
  RUNTIME ${CMAKE_CURRENT_LIST_DIR}/weights.cpp
          ${CMAKE_CURRENT_LIST_DIR}/haemoglobin.cpp
          ${CMAKE_CURRENT_LIST_DIR}/rig_folder.cpp
          ${CMAKE_CURRENT_LIST_DIR}/rig_graph.cpp
          ${CMAKE_CURRENT_LIST_DIR}/weights_curve.cpp
  CORE_ONLY ${CMAKE_CURRENT_LIST_DIR}/build_rig.cpp
            ${CMAKE_CURRENT_LIST_DIR}/build_rig_folder.cpp
            ${CMAKE_CURRENT_LIST_DIR}/evaluate_sequence.cpp)
target_link_libraries(${PERFUSE_MODULE_TARGET} PRIVATE nlohmann_json::nlohmann_json)
