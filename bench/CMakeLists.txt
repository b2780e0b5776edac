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
