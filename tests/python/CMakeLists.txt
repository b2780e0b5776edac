# The ctypes binding (core/python/perfuse) over the freshly built libperfuse.so, in Debian's python3: its
# native backend (test_binding, test_rig_binding, test_host) and its numpy backend against the native one
# (test_numpy_exr, test_numpy_backend; docs/python_fallback.md).
perfuse_add_pytest(python_binding tests/python)
