# perfuse::capture — the capture suite (recorder, charts, calibration, inversion, camera evaluation,
# dark frames, sessions, fit) as its own library on top of perfuse::core. Heavy dependencies (Aravis,
# Embree, OpenCV) are linked here only, so a host never links them.
add_library(perfuse_capture STATIC)
add_library(perfuse::capture ALIAS perfuse_capture)
set_target_properties(perfuse_capture PROPERTIES EXPORT_NAME capture)
target_include_directories(perfuse_capture PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(perfuse_capture PUBLIC perfuse_core PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
target_compile_options(perfuse_capture PRIVATE -Wall -Wextra)

# Each component lists its sources in src/<component>/sources.cmake (target_sources on perfuse_capture).
file(GLOB PERFUSE_CAPTURE_COMPONENTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/sources.cmake)
foreach(fragment IN LISTS PERFUSE_CAPTURE_COMPONENTS)
  include(${fragment})
endforeach()

# The capture suite's version of the core's; what a camera's output does to a photo (chart simulation and the
# inversion study share it).
target_sources(perfuse_capture PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/capture_library.cpp
                                       ${CMAKE_CURRENT_SOURCE_DIR}/src/photo_degradation.cpp)

install(TARGETS perfuse_capture EXPORT PerfuseTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/perfuse DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
