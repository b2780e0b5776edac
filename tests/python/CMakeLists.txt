# The ctypes binding (core/python/perfuse) over the freshly built libperfuse.so, in Debian's python3.
perfuse_add_pytest(python_binding tests/python)
