# Google Benchmark for the core's hot paths, each next to a peer implementation in the same binary.
# Name pairs BM_<op>/perfuse and BM_<op>/peer_<who>: bench/run_peers.py prints the median ratios.
add_executable(image_bench image_bench.cpp)
target_link_libraries(image_bench PRIVATE perfuse::core benchmark::benchmark OpenImageIO::OpenImageIO)
