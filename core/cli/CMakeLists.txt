# The `perfuse` command. Each verb is one file; main.cpp wires them and owns the exit-code contract.
add_executable(perfuse_cli main.cpp verb_info.cpp verb_convert.cpp)
set_target_properties(perfuse_cli PROPERTIES OUTPUT_NAME perfuse)
target_link_libraries(perfuse_cli PRIVATE perfuse::core CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
target_compile_options(perfuse_cli PRIVATE -Wall -Wextra)
install(TARGETS perfuse_cli EXPORT PerfuseTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
