# Spectral calibration from a colour chart (docs/science.md §2.1): charts, patch sampling, spring interpolation of
# uneven illumination, the Finlayson–Hubel solver, chart photo simulation (docs/calibration.md). The
# ColorChecker 24 reflectances (core/data/charts/, with their citation) are compiled into the library.
set(PERFUSE_CHARTS_DIR ${CMAKE_CURRENT_LIST_DIR}/../../../data/charts)
file(READ ${PERFUSE_CHARTS_DIR}/colorchecker24.csv PERFUSE_CHART_COLORCHECKER24)
configure_file(${CMAKE_CURRENT_LIST_DIR}/builtin_charts.cpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_charts.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PERFUSE_CHARTS_DIR}/colorchecker24.csv)

target_sources(perfuse_capture PRIVATE
  ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_charts.cpp
  ${CMAKE_CURRENT_LIST_DIR}/chart.cpp
  ${CMAKE_CURRENT_LIST_DIR}/nnls.cpp
  ${CMAKE_CURRENT_LIST_DIR}/homography.cpp
  ${CMAKE_CURRENT_LIST_DIR}/spring_interpolation.cpp
  ${CMAKE_CURRENT_LIST_DIR}/spectral_calibration.cpp
  ${CMAKE_CURRENT_LIST_DIR}/camera_prior.cpp
  ${CMAKE_CURRENT_LIST_DIR}/chart_sampling.cpp
  ${CMAKE_CURRENT_LIST_DIR}/chart_simulation.cpp
  ${CMAKE_CURRENT_LIST_DIR}/skin_photo_simulation.cpp
  ${CMAKE_CURRENT_LIST_DIR}/dark_current.cpp
  ${CMAKE_CURRENT_LIST_DIR}/curve_plot.cpp)
target_link_libraries(perfuse_capture PRIVATE Eigen3::Eigen)
