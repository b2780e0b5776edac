# The binding and the add-on in every Blender the project supports, headless, one ctest test per Blender:
#   Debian's Blender program (3.4.1 on Debian 12)          blender_binding_3.4, blender_addon_3.4
#   PyPI's bpy module, one venv per version (4.5.18, 5.0.1) blender_binding_4.5, blender_addon_4.5, ...
# The venvs are .venv/blender-VERSION, made by scripts/install_blender_wheels.sh (run by install_deps.sh, so
# by `make test`) from scripts/requirements/blender-VERSION.txt. A missing venv fails its tests, never skips.
set(PERFUSE_BLENDER_TEST_ENV
    "${PERFUSE_TEST_ENV};PERFUSE_ADDON_ZIP=${PERFUSE_ADDON_ZIP};PERFUSE_EXTENSION_ZIP=${PERFUSE_EXTENSION_ZIP}")
set(PERFUSE_ADDON_PYTEST ${PERFUSE_DEBIAN_PYTHON} -m pytest -q -s -rs -p no:cacheprovider tests/blender/test_addon.py)

if(PERFUSE_BLENDER)
  execute_process(COMMAND ${PERFUSE_BLENDER} --version OUTPUT_VARIABLE blender_version_text ERROR_QUIET
                  TIMEOUT 60)
  if(NOT blender_version_text MATCHES "Blender ([0-9]+)\\.([0-9]+)\\.([0-9]+)")
    message(FATAL_ERROR "${PERFUSE_BLENDER} --version did not print a Blender version: ${blender_version_text}")
  endif()
  set(version "${CMAKE_MATCH_1}.${CMAKE_MATCH_2}")
  set(full_version "${CMAKE_MATCH_1}.${CMAKE_MATCH_2}.${CMAKE_MATCH_3}")
  # The binding inside the program's embedded Python (and Debian's numpy).
  add_test(NAME blender_binding_${version}
           COMMAND ${PERFUSE_BLENDER} -b --factory-startup --python-exit-code 1
                   -P ${PROJECT_SOURCE_DIR}/tests/blender/test_binding_blender.py)
  set_tests_properties(blender_binding_${version} PROPERTIES ENVIRONMENT "${PERFUSE_TEST_ENV}" LABELS blender)
  # The add-on end to end: installed from the zip the build made, one headless Blender session per check.
  add_test(NAME blender_addon_${version} COMMAND ${PERFUSE_ADDON_PYTEST} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(blender_addon_${version} PROPERTIES
                       ENVIRONMENT "${PERFUSE_BLENDER_TEST_ENV};PERFUSE_BLENDER=${PERFUSE_BLENDER};PERFUSE_BLENDER_VERSION=${full_version}"
                       LABELS blender TIMEOUT 900)
else()
  message(WARNING "Blender program tests skipped: no `blender` program was found on PATH "
                  "(Debian package blender; ${PERFUSE_INSTALL_HINT}), so blender_*_3.x are not registered.")
endif()

file(GLOB bpy_requirements CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scripts/requirements/blender-*.txt)
foreach(requirements ${bpy_requirements})
  get_filename_component(file_name ${requirements} NAME)
  string(REGEX REPLACE "^blender-(.*)\\.txt$" "\\1" full_version ${file_name})
  string(REGEX REPLACE "^([0-9]+\\.[0-9]+).*" "\\1" version ${full_version})
  set(python ${PROJECT_SOURCE_DIR}/.venv/blender-${full_version}/bin/python)
  if(NOT EXISTS ${python})
    # `make demo` does not make the venvs (its renders use Debian's Blender); `make test` does.
    message(STATUS "No venv with Blender ${full_version}'s bpy module (${python}): its tests will fail until "
                   "`make test` (or bash scripts/install_blender_wheels.sh ${full_version}) makes it")
  endif()
  add_test(NAME blender_binding_${version}
           COMMAND ${python} ${PROJECT_SOURCE_DIR}/tests/blender/bpy_launcher.py
                   ${PROJECT_SOURCE_DIR}/tests/blender/test_binding_blender.py)
  set_tests_properties(blender_binding_${version} PROPERTIES ENVIRONMENT "${PERFUSE_TEST_ENV}" LABELS blender
                       REQUIRED_FILES ${python})
  add_test(NAME blender_addon_${version} COMMAND ${PERFUSE_ADDON_PYTEST} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(blender_addon_${version} PROPERTIES
                       ENVIRONMENT "${PERFUSE_BLENDER_TEST_ENV};PERFUSE_BPY_PYTHON=${python};PERFUSE_BLENDER_VERSION=${full_version}"
                       LABELS blender TIMEOUT 900)
endforeach()
