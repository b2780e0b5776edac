# Chromophore inversion (docs/science.md §3): normalised skin table, table-mesh inverse with fold detection, nearest
# (nanoflann, header-only), natural neighbour over our own Delaunay triangulation, bilinear, the dense
# inverse grid, per-pixel maps, and the thesis' §3.4.2 / §3.5 evaluation (docs/inversion.md).
find_path(PERFUSE_NANOFLANN_INCLUDE nanoflann.hpp)
if(NOT PERFUSE_NANOFLANN_INCLUDE)
  message(FATAL_ERROR "Perfuse needs nanoflann (Debian package libnanoflann-dev): run scripts/install_deps.sh")
endif()
target_include_directories(perfuse_capture PRIVATE ${PERFUSE_NANOFLANN_INCLUDE})
target_sources(perfuse_capture PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/delaunay_triangulation.cpp
  ${CMAKE_CURRENT_LIST_DIR}/normalised_skin_table.cpp
  ${CMAKE_CURRENT_LIST_DIR}/skin_inverse.cpp
  ${CMAKE_CURRENT_LIST_DIR}/invert_photo.cpp
  ${CMAKE_CURRENT_LIST_DIR}/invert_sequence.cpp
  ${CMAKE_CURRENT_LIST_DIR}/inversion_outputs.cpp
  ${CMAKE_CURRENT_LIST_DIR}/fold_resolution.cpp
  ${CMAKE_CURRENT_LIST_DIR}/inversion_plots.cpp
  ${CMAKE_CURRENT_LIST_DIR}/inversion_evaluation.cpp
  ${CMAKE_CURRENT_LIST_DIR}/inversion_study.cpp
  ${CMAKE_CURRENT_LIST_DIR}/fold_survey.cpp)
