# Google Benchmark for the core's hot paths, each next to a peer implementation in the same binary.
# One executable per bench/<module>_bench.cpp. Name pairs BM_<op>/perfuse and BM_<op>/peer_<who>:
# bench/run_peers.py runs them all and prints the median ratios.
file(GLOB PERFUSE_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(source IN LISTS PERFUSE_BENCHES)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE perfuse::core perfuse::capture benchmark::benchmark OpenImageIO::OpenImageIO)
  target_compile_definitions(${name} PRIVATE
    PERFUSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PERFUSE_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
endforeach()

# The inversion bench also needs nanoflann (header-only) and, where installed, CGAL as a speed and
# correctness peer for natural neighbour coordinates (GPL: a bench peer only, never linked by the product).
if(TARGET inversion_bench)
  target_include_directories(inversion_bench PRIVATE ${PERFUSE_NANOFLANN_INCLUDE})
  find_package(CGAL QUIET)
  if(CGAL_FOUND)
    target_link_libraries(inversion_bench PRIVATE CGAL::CGAL)
    target_compile_definitions(inversion_bench PRIVATE PERFUSE_HAVE_CGAL)
  endif()
endif()

# blend_bench's disc statistics peer: cv::filter2D in the same binary (OpenCV is the capture suite's
# dependency already; a bench peer only).
if(TARGET blend_bench)
  target_include_directories(blend_bench SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(blend_bench PRIVATE opencv_core opencv_imgproc)
endif()
