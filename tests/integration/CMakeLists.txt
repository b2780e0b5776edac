# The CLI end to end (pytest). The two longest files are their own ctest entries, so each stays well inside
# the time one test may take: output_policy (every writing verb run three times) and guides (every command
# of README.md and docs/guides/*.md, as printed).
add_test(NAME integration_cli
         COMMAND ${PERFUSE_DEBIAN_PYTHON} -m pytest -q -p no:cacheprovider tests/integration
                 --ignore=tests/integration/test_output_policy.py --ignore=tests/integration/test_guides.py
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(integration_cli PROPERTIES ENVIRONMENT "${PERFUSE_TEST_ENV}" LABELS "python;integration")
perfuse_add_pytest(output_policy tests/integration/test_output_policy.py)
perfuse_add_pytest(guides tests/integration/test_guides.py)
set_tests_properties(output_policy guides PROPERTIES LABELS "python;integration" TIMEOUT 900)
