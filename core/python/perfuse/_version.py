"""The project version (CMakeLists.txt's `project(perfuse VERSION ...)`), for the numpy backend, which has
no library to ask; tests/python/test_numpy_backend.py checks that the two agree."""

VERSION_INFO = (0, 1, 0)
VERSION = "%d.%d.%d" % VERSION_INFO
