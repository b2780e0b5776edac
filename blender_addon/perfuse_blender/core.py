"""Finds the Perfuse core (the ctypes binding `perfuse` and libperfuse.so) for the add-on.

Where it looks, in order:
1. the add-on preference "Perfuse Python folder" (a folder holding the `perfuse` package, e.g. a
   checkout's core/python), with the preference "Library" (libperfuse.so) or $PERFUSE_LIBRARY;
2. $PERFUSE_PYTHON (the same folder, from the environment);
3. the copy bundled in the add-on zip: vendor/perfuse with vendor/perfuse/lib/libperfuse.so.

Nothing is imported until an operator needs it, so the add-on registers (and its panel explains what is
missing) even when the native library cannot be loaded.
"""

import importlib
import os
import sys
from pathlib import Path

ADDON_DIR = Path(__file__).resolve().parent
VENDOR_DIR = ADDON_DIR / "vendor"


class CoreMissing(RuntimeError):
    """The core could not be loaded; the message says what was tried and what to do."""


_state = {"module": None, "error": None}


def _preferences():
    try:
        import bpy
        addon = bpy.context.preferences.addons.get(__package__)
        return addon.preferences if addon else None
    except (ImportError, AttributeError):
        return None


def _python_folders():
    folders = []
    prefs = _preferences()
    if prefs is not None and prefs.python_folder:
        folders.append(("preference 'Perfuse Python folder'", Path(bpy_abspath(prefs.python_folder))))
    if os.environ.get("PERFUSE_PYTHON"):
        folders.append(("$PERFUSE_PYTHON", Path(os.environ["PERFUSE_PYTHON"])))
    folders.append(("the copy bundled in the add-on", VENDOR_DIR))
    return folders


def bpy_abspath(path):
    try:
        import bpy
        return bpy.path.abspath(path)
    except ImportError:
        return path


def load():
    """The `perfuse` module; raises CoreMissing with every place tried."""
    if _state["module"] is not None:
        return _state["module"]
    prefs = _preferences()
    if prefs is not None and prefs.library_path:
        os.environ["PERFUSE_LIBRARY"] = bpy_abspath(prefs.library_path)
    tried = []
    for where, folder in _python_folders():
        if not (folder / "perfuse" / "__init__.py").is_file():
            tried.append(f"{where}: {folder} has no perfuse/__init__.py")
            continue
        sys.path.insert(0, str(folder))
        try:
            for name in [n for n in sys.modules if n == "perfuse" or n.startswith("perfuse.")]:
                del sys.modules[name]
            module = importlib.import_module("perfuse")
            importlib.import_module("perfuse.host")
        except ImportError as error:  # PerfuseLibraryNotFound lists the library paths it tried
            tried.append(f"{where}: {folder}: {error}")
            sys.path.remove(str(folder))
            continue
        _state["module"], _state["error"] = module, None
        return module
    message = ("Perfuse: the core library (libperfuse.so and its Python binding) was not found.\n" +
               "\n".join("  " + line for line in tried) +
               "\nInstall the add-on zip built by the project (`make build`: build/blender_addon/), or set "
               "the add-on preferences 'Perfuse Python folder' / 'Library' (or $PERFUSE_PYTHON / "
               "$PERFUSE_LIBRARY) to a build of Perfuse.")
    _state["error"] = message
    raise CoreMissing(message)


def status():
    """(ok, text) for the preferences and panels."""
    try:
        perfuse = load()
    except CoreMissing as error:
        return False, str(error)
    return True, f"Perfuse {perfuse.version()} ({Path(perfuse.__file__).parent})\n{path_in_use(perfuse)}"


def path_in_use(perfuse):
    """One line for the panel: which path computes — the bundled native host runtime, or the numpy path
    (and why), which gives the same numbers more slowly (docs/python_fallback.md)."""
    backend = perfuse.backend()
    if backend.startswith("native"):
        return f"Core: native, {Path(backend[len('native ('):-1]).name}"
    return f"Core: numpy path, slower ({backend[len('numpy ('):-1]})"


def reset():
    _state["module"], _state["error"] = None, None
