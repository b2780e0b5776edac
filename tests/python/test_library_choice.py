"""Which C library the binding loads: inside a host (bpy, maya or hou imported, or $PERFUSE_HOST_RUNTIME=1)
only the host runtime libperfuse_runtime.so, never libperfuse.so and the OpenImageIO, OpenColorIO and
oneTBB it brings; elsewhere libperfuse.so. Each case is a fresh interpreter on the checkout's build."""
import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BUILD_LIB = REPO / "build" / "lib"


def loaded(prelude="", **env):
    """(perfuse.backend(), the shared objects of the process that are Perfuse's or OpenImageIO's)."""
    code = (f"{prelude}\nimport perfuse\nprint(perfuse.backend())\n"
            "maps = open('/proc/self/maps').read()\n"
            "print(sorted({l.split()[-1].rsplit('/', 1)[-1] for l in maps.splitlines() "
            "if 'libperfuse' in l or 'OpenImageIO' in l or 'libtbb' in l}))")
    environment = {k: v for k, v in os.environ.items() if k not in ("PERFUSE_LIBRARY", "PERFUSE_BACKEND")}
    environment.update(PYTHONPATH=str(REPO / "core" / "python"), **env)
    result = subprocess.run([sys.executable, "-c", code], env=environment, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    backend, libraries = result.stdout.strip().splitlines()
    return backend, ast.literal_eval(libraries)


@pytest.fixture(autouse=True)
def _built():
    for name in ("libperfuse.so", "libperfuse_runtime.so"):
        if not (BUILD_LIB / name).is_file():
            pytest.fail(f"{BUILD_LIB / name} is missing: build the project first (make build)")


def test_a_pipeline_script_loads_the_full_library():
    backend, libraries = loaded()
    assert backend.endswith("libperfuse.so)"), backend
    assert not any("runtime" in name for name in libraries), libraries
    assert any("OpenImageIO" in name for name in libraries), libraries


@pytest.mark.parametrize("host", ["bpy", "maya", "hou"])
def test_inside_a_host_only_the_runtime_is_loaded(host):
    backend, libraries = loaded(f"import sys, types; sys.modules['{host}'] = types.ModuleType('{host}')")
    assert backend.endswith("libperfuse_runtime.so)"), backend
    # Nothing of OpenImageIO, oneTBB or the full library enters the host's process through us.
    assert libraries == ["libperfuse_runtime.so.0.1.0"], libraries


def test_the_environment_decides_when_asked():
    backend, _ = loaded(PERFUSE_HOST_RUNTIME="1")
    assert backend.endswith("libperfuse_runtime.so)"), backend
    backend, _ = loaded("import sys, types; sys.modules['bpy'] = types.ModuleType('bpy')", PERFUSE_HOST_RUNTIME="0")
    assert backend.endswith("libperfuse.so)"), backend


def test_the_runtime_refuses_colour_naming_the_full_library():
    code = ("import perfuse, numpy\nm = perfuse.Map.from_array(numpy.ones((3, 2, 2), numpy.float32), ['R', 'G', 'B'])\n"
            "try:\n    m.transform('ACEScg')\nexcept perfuse.PerfuseError as e:\n    print('refused:', e)\n")
    environment = dict(os.environ, PYTHONPATH=str(REPO / "core" / "python"), PERFUSE_HOST_RUNTIME="1")
    environment.pop("PERFUSE_LIBRARY", None)
    result = subprocess.run([sys.executable, "-c", code], env=environment, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "refused:" in result.stdout and "libperfuse.so" in result.stdout, result.stdout
