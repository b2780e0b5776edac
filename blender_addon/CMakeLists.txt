# The installable Blender add-on zips, built into the build tree (build/blender_addon/) with the host runtime
# (libperfuse_runtime.so: nothing but libc, libm and the loader, so it loads beside Blender's own
# OpenImageIO, OpenColorIO and oneTBB; docs/host_runtime.md).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
file(GLOB_RECURSE PERFUSE_ADDON_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/perfuse_blender/*.py ${CMAKE_CURRENT_SOURCE_DIR}/perfuse_blender/*.toml
     ${PROJECT_SOURCE_DIR}/core/python/perfuse/*.py)
set(PERFUSE_ADDON_ZIP ${PROJECT_BINARY_DIR}/blender_addon/perfuse_blender-${PROJECT_VERSION}.zip
    CACHE INTERNAL "The Blender 3.x add-on zip")
set(PERFUSE_EXTENSION_ZIP ${PROJECT_BINARY_DIR}/blender_addon/perfuse-${PROJECT_VERSION}-extension.zip
    CACHE INTERNAL "The Blender 4.2+ extension zip")
add_custom_command(
  OUTPUT ${PERFUSE_ADDON_ZIP} ${PERFUSE_EXTENSION_ZIP}
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/build_zip.py --library $<TARGET_FILE:perfuse_runtime>
          --out ${PROJECT_BINARY_DIR}/blender_addon
  DEPENDS perfuse_runtime ${PERFUSE_ADDON_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/build_zip.py
  COMMENT "Blender add-on zips")
add_custom_target(blender_addon_zip ALL DEPENDS ${PERFUSE_ADDON_ZIP})
# Installed beside the other hosts' files: share/perfuse/blender/ (install the zip from Blender's preferences).
install(FILES ${PERFUSE_ADDON_ZIP} ${PERFUSE_EXTENSION_ZIP}
        DESTINATION ${CMAKE_INSTALL_DATADIR}/perfuse/blender COMPONENT perfuse_blender)
