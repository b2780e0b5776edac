# perfuse-farm (core/python/perfuse/farm) on a real Dask cluster: a scheduler and two workers on
# 127.0.0.1 started by the test, in Debian's python3 with python3-distributed (docs/farm.md).
perfuse_add_pytest(farm_dask tests/farm)
set_tests_properties(farm_dask PROPERTIES TIMEOUT 600 LABELS "python;farm")
