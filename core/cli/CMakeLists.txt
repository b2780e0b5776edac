# The `perfuse` command. Each verb is one file, verb_<name>.cpp, that registers itself (see verbs.h);
# main.cpp wires them and owns the exit-code contract.
file(GLOB PERFUSE_CLI_VERBS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/verb_*.cpp)
add_executable(perfuse_cli main.cpp ${PERFUSE_CLI_VERBS})
set_target_properties(perfuse_cli PROPERTIES OUTPUT_NAME perfuse)
target_link_libraries(perfuse_cli PRIVATE perfuse::core perfuse::capture CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
target_compile_options(perfuse_cli PRIVATE -Wall -Wextra)
install(TARGETS perfuse_cli EXPORT PerfuseTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
