# The modules' layering, enforced by the build (core/CMakeLists.txt) and checked here:
# - layers_upward_include: a file compiled with the image module's include path includes a rig header;
#   the build of that probe must fail for the reason "no such file" (an upward include does not compile;
#   GCC says "perfuse/rig/rig.h: No such file or directory", clang "'perfuse/rig/rig.h' file not found");
# - layers_downward_include: the control, rig's include path with rig's own and lower headers, compiles;
# - module_layers: docs/architecture.md's "Layers" picture against the targets' declared dependencies
#   (<build>/core/module_graph.txt, written from the targets), and no module's sources reach another
#   module's private headers or a module above it (read from the #include lines: a second method).
foreach(probe upward downward)
  add_library(layers_probe_${probe} OBJECT EXCLUDE_FROM_ALL ${probe}_include.cpp)
endforeach()
target_include_directories(layers_probe_upward PRIVATE $<TARGET_PROPERTY:perfuse_image,INTERFACE_INCLUDE_DIRECTORIES>)
target_include_directories(layers_probe_downward PRIVATE $<TARGET_PROPERTY:perfuse_rig,INTERFACE_INCLUDE_DIRECTORIES>)
add_test(NAME layers_upward_include
         COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target layers_probe_upward)
set_tests_properties(layers_upward_include PROPERTIES
                     PASS_REGULAR_EXPRESSION "perfuse/rig/rig\\.h(: No such file or directory|' file not found)"
                     LABELS cpp)
add_test(NAME layers_downward_include
         COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target layers_probe_downward)
set_tests_properties(layers_downward_include PROPERTIES LABELS cpp)
# The two probes build into one tree: not at the same time.
set_tests_properties(layers_upward_include layers_downward_include PROPERTIES RESOURCE_LOCK layers_probe)

add_test(NAME module_layers
         COMMAND ${PERFUSE_DEBIAN_PYTHON} -m pytest -q -p no:cacheprovider tests/architecture
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(module_layers PROPERTIES
                     ENVIRONMENT "PERFUSE_MODULE_GRAPH=${PERFUSE_MODULE_GRAPH_FILE}" LABELS "python;docs")

# function_lengths: no function over 80 lines in core/ and none over 60 in core/cli/ (issue 24), as a
# ratchet over tests/architecture/long_functions.txt (scripts/check_function_lengths.py; lizard from
# .venv/tools, which scripts/install_deps.sh makes through scripts/install_test_tools.sh).
add_test(NAME function_lengths
         COMMAND ${PROJECT_SOURCE_DIR}/.venv/tools/bin/python scripts/check_function_lengths.py
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(function_lengths PROPERTIES LABELS "python;docs")
