"""Runs a Blender script in the bpy module (Blender as a Python module, PyPI's `bpy` wheel), as far as
possible the way the Blender program runs it:

    blender -b --factory-startup --python-exit-code 1 [FILE.blend] -P SCRIPT -- ARGS...
    VENV/bin/python bpy_launcher.py [--open FILE.blend] SCRIPT -- ARGS...       (the same, for the module)

The module has no executable, no window and no command line of its own, so this launcher does what
those options do: factory settings (startup file and preferences: --factory-startup), then the .blend
(when given), then the script with sys.argv ending in `-- ARGS` (what addon_checks.py reads), and exit
status 1 on any exception (--python-exit-code 1). It prints the Blender version first.

The user folders come from the environment the caller sets (BLENDER_USER_RESOURCES and friends), as for
the program.
"""
import argparse
import runpy
import sys
import traceback


def main():
    argv = sys.argv[1:]
    own, rest = (argv[:argv.index("--")], argv[argv.index("--"):]) if "--" in argv else (argv, [])
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--open", metavar="FILE.blend", help="a .blend to open after the factory settings")
    parser.add_argument("script", help="the Python script to run (as -P SCRIPT)")
    args = parser.parse_args(own)

    import bpy

    print(f"Blender {bpy.app.version_string} (bpy module {bpy.__file__})", flush=True)
    bpy.ops.wm.read_factory_settings(use_empty=False)  # --factory-startup: factory startup file and preferences
    if args.open:
        bpy.ops.wm.open_mainfile(filepath=args.open, load_ui=False)
    sys.argv = [sys.executable, *rest]
    try:
        runpy.run_path(args.script, run_name="__main__")
    except SystemExit:  # the script's own exit status
        sys.stdout.flush()
        raise
    except BaseException:
        traceback.print_exc()
        sys.stdout.flush()
        sys.stderr.flush()
        sys.exit(1)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
