# The Maya plugin and the Houdini asset against recorded stand-ins of the host APIs (neither host runs
# here), on the real host runtime library, plus their files and their install. PERFUSE_BUILD_DIR lets the install test run `cmake --install`.
perfuse_add_pytest(hosts tests/hosts)
set_property(TEST hosts APPEND PROPERTY ENVIRONMENT "PERFUSE_BUILD_DIR=${PROJECT_BINARY_DIR}")
# The adapters run on what Maya and Houdini would load: the host runtime, not libperfuse.so.
set_property(TEST hosts APPEND PROPERTY ENVIRONMENT "PERFUSE_LIBRARY=$<TARGET_FILE:perfuse_runtime>")
