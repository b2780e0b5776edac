target_sources(perfuse_core PRIVATE ${CMAKE_CURRENT_LIST_DIR}/color_config.cpp)
