target_sources(${PERFUSE_MODULE_TARGET} PRIVATE ${CMAKE_CURRENT_LIST_DIR}/color_config.cpp)
