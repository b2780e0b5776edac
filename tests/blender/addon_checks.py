"""The Blender add-on's checks, one per Blender session, run by tests/blender/test_addon.py:

    blender -b --factory-startup --python-exit-code 1 -P addon_checks.py -- CHECK ARGS.json
    VENV/bin/python bpy_launcher.py addon_checks.py -- CHECK ARGS.json          (the bpy module)

Every check raises on failure (Blender exits 1) and prints a PASS line (saying what it could not check in
this Blender, where something could not be). ARGS.json carries the paths the harness prepared (the rig, the zips, a
scratch folder) and the expected values it computed with the core. Runs in Blender 3.4 (the add-on from
the legacy zip, module perfuse_blender) and 4.2+ (from the extension zip, module
bl_ext.user_default.perfuse).
"""
import importlib
import json
import math
import statistics
import sys
import time
from pathlib import Path

import addon_utils
import bpy
import numpy as np

EXTENSIONS = bpy.app.version >= (4, 2, 0)  # Blender 4.2+ installs add-ons as extensions
REPOSITORY = "user_default"  # the local user repository every 4.2+ Blender has
ADDON = f"bl_ext.{REPOSITORY}.perfuse" if EXTENSIONS else "perfuse_blender"
# The EEVEE engine's identifier: 3.x BLENDER_EEVEE (legacy EEVEE), 4.2-4.5 BLENDER_EEVEE_NEXT, 5.0 BLENDER_EEVEE.
EEVEE = "BLENDER_EEVEE_NEXT" if (4, 2, 0) <= bpy.app.version < (5, 0, 0) else "BLENDER_EEVEE"


def check(condition, message):
    if not condition:
        raise AssertionError(message)


def addon(submodule):
    """The add-on's submodule (core, ops, nodes) under whatever package name this Blender gave it."""
    return importlib.import_module(f"{ADDON}.{submodule}")


def enable():
    for obj in list(bpy.data.objects):  # the factory scene's cube, camera and light
        bpy.data.objects.remove(obj)
    # Keys the checks insert interpolate linearly (Blender 5.0 has no Action.fcurves to set it afterwards).
    bpy.context.preferences.edit.keyframe_new_interpolation_type = "LINEAR"
    addon_utils.enable(ADDON, default_set=True, handle_error=None)
    check(ADDON in bpy.context.preferences.addons, f"{ADDON} did not enable (is it installed? the check install "
                                                   f"puts it in the session's user folders)")
    return addon("core").load()


def node_material(name):
    """A new material with a node tree (Blender 5.0 always makes one; before, use_nodes does)."""
    material = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        material.use_nodes = True
    return material


def run_op(op, **kwargs):
    """Runs an operator; returns (result, error text) — ERROR reports raise RuntimeError in background."""
    try:
        return op(**kwargs), ""
    except RuntimeError as error:
        return {"CANCELLED"}, str(error)


def counts():
    return (len(bpy.data.node_groups), len(bpy.data.images), len(bpy.data.materials))


def plane(name="face", size=2.0, subdivisions=0):
    bpy.ops.mesh.primitive_plane_add(size=size)
    obj = bpy.context.active_object
    obj.name = name
    if subdivisions:
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.subdivide(number_cuts=subdivisions)
        bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def render_setup(scene, resolution, samples=1, engine="CYCLES"):
    for obj in list(scene.objects):
        if obj.type in ("CAMERA", "LIGHT"):
            bpy.data.objects.remove(obj)
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    camera.data.type, camera.data.ortho_scale = "ORTHO", 2.0
    camera.location = (0, 0, 5)
    scene.camera = camera
    scene.render.engine = EEVEE if engine == "EEVEE" else engine
    scene.render.resolution_x = scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.image_settings.color_mode = "RGB"
    scene.view_settings.view_transform, scene.view_settings.look = "Standard", "None"
    scene.view_settings.exposure, scene.view_settings.gamma = 0.0, 1.0
    scene.world = None
    if scene.render.engine == "CYCLES":
        scene.cycles.samples = samples
        scene.cycles.use_denoising = False
        scene.cycles.use_adaptive_sampling = False
        # One sample with a 0.01-pixel Gaussian lands at the pixel centre (measured: 1e-7 from the texel
        # value; a box filter or more samples average the bilinear texture over the pixel instead).
        scene.cycles.pixel_filter_type = "GAUSSIAN"
        scene.cycles.filter_width = 0.01
        scene.cycles.device = "CPU"
    else:
        scene.eevee.taa_render_samples = 1
        scene.render.filter_size = 0.0


def emission_material(obj, output):
    """The object's Perfuse Skin group → Emission (strength 1) → output: the render shows `output`."""
    material, node = addon("ops").perfuse_group_node(obj)
    tree = material.node_tree
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    tree.links.new(node.outputs[output], emission.inputs["Color"])
    out = next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL")
    tree.links.new(emission.outputs[0], out.inputs["Surface"])
    return material, node


def render(scene, path, frame=None):
    import perfuse

    if frame is not None:
        scene.frame_set(frame)
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    # (3, H, W), row 0 at the top. The channels by name: loaded without names, the host runtime keeps a
    # file's stored order (B, G, R in Blender's EXRs), libperfuse.so gives R, G, B.
    return perfuse.load(path, ["R", "G", "B"]).array


# ---------------------------------------------------------------------------------------------------------

def check_install(args):
    """Install the add-on as a user would into this session's (empty, temporary) user folders, enable it,
    and load the bundled core (PERFUSE_LIBRARY is unset by the harness). Blender 4.2+: the extension zip
    into the user repository (Preferences > Get Extensions > Install from Disk); 3.x: the legacy zip
    (Preferences > Add-ons > Install)."""
    import os

    check("PERFUSE_LIBRARY" not in os.environ, "the harness should have unset PERFUSE_LIBRARY")
    if EXTENSIONS:
        repos = {repo.module: repo for repo in bpy.context.preferences.extensions.repos}
        check(REPOSITORY in repos, f"no extension repository {REPOSITORY}: {sorted(repos)}")
        installed = Path(repos[REPOSITORY].directory) / "perfuse"
        result = bpy.ops.extensions.package_install_files(filepath=args["extension_zip"], repo=REPOSITORY,
                                                          enable_on_install=False)
        check(result == {"FINISHED"}, f"installing {args['extension_zip']}: {result}")
        check((installed / "blender_manifest.toml").is_file(), f"the extension is not in {installed}")
        zip_path = args["extension_zip"]
    else:
        bpy.ops.preferences.addon_install(filepath=args["zip"], overwrite=True)
        installed = Path(bpy.utils.user_resource("SCRIPTS")) / "addons" / ADDON
        zip_path = args["zip"]
    perfuse = enable()
    core = addon("core")
    check(Path(perfuse.__file__).resolve().is_relative_to(installed.resolve()),
          f"perfuse was loaded from {perfuse.__file__}, not the installed add-on {installed}")
    check("perfuse_rig" in dir(bpy.ops.import_scene), "no import_scene.perfuse_rig operator")
    # Inside Blender the binding loads the host runtime the zip bundles (docs/host_runtime.md), natively.
    backend = perfuse.backend()
    runtime = installed / "vendor" / "perfuse" / "lib" / "libperfuse_runtime.so"
    check(backend == f"native ({runtime})" or backend == f"native ({runtime.resolve()})",
          f"the add-on's core runs on {backend}, not the bundled host runtime {runtime}")
    ok, text = core.status()
    check(ok and perfuse.version() in text, f"core status: {text}")
    check(text.splitlines()[-1] == "Core: native, libperfuse_runtime.so", f"the panel's path line: {text}")
    # The preferences live under the add-on's own package name (AddonPreferences.bl_idname = __package__),
    # and the core finds them there: a Library preference that does not exist is what it reports.
    prefs = bpy.context.preferences.addons[ADDON].preferences
    check(prefs is not None and hasattr(prefs, "library_path"), f"no Perfuse preferences under {ADDON}")
    prefs.library_path = "/nonexistent/by-preference/libperfuse.so"
    ok, text = core.status()
    check(not ok and "/nonexistent/by-preference/libperfuse.so" in text, f"the Library preference was not read: {text}")
    prefs.library_path = ""
    os.environ.pop("PERFUSE_LIBRARY", None)  # load() exported the preference's path
    core.reset()
    # Every icon the add-on's panels and operators name exists in this Blender (a missing one is an
    # error when the panel draws, which only the windowed check can do).
    import re
    known = set(bpy.types.UILayout.bl_rna.functions["label"].parameters["icon"].enum_items.keys())
    named = {icon for source in installed.glob("*.py") for line in source.read_text().splitlines() if "icon=" in line
             for icon in re.findall(r'"([A-Z][A-Z0-9_]+)"', line.split("icon=", 1)[1])}
    check(len(named) >= 5 and named <= known, f"icons the add-on names that Blender {bpy.app.version_string} lacks: "
                                               f"{sorted(named - known)} (of {sorted(named)})")
    # And every UILayout call its panel and preferences make (layout./row./box.NAME( in the sources).
    calls = {name for source in installed.glob("*.py")
             for name in re.findall(r"\b(?:layout|row|box)\.([a-z_]+)\(", source.read_text())}
    missing = sorted(name for name in calls if name not in bpy.types.UILayout.bl_rna.functions)
    check(len(calls) >= 5 and not missing, f"UILayout has no {missing} in Blender {bpy.app.version_string} (of {sorted(calls)})")
    # A library that is not there: a clear message naming it, and the import operator refuses.
    core.reset()
    os.environ["PERFUSE_LIBRARY"] = "/nonexistent/libperfuse.so"
    ok, text = core.status()
    check(not ok and "/nonexistent/libperfuse.so" in text and "PERFUSE_LIBRARY" in text, f"status: {text}")
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig"])
    check(result == {"CANCELLED"} and "libperfuse.so" in error, f"import without a core: {result} {error}")
    del os.environ["PERFUSE_LIBRARY"]
    core.reset()
    check(core.status()[0], "core did not come back")
    print(f"PASS install: {ADDON} from {zip_path}, core {perfuse.version()} from {installed}, backend {backend}")


def check_render(args):
    """Import the rig onto a plane with shape keys; shape-key values → Cycles render of the group's
    Haemoglobin equals the core's rig.evaluate at the texels; keyed values across frames follow."""
    perfuse = enable()
    scene = bpy.context.scene
    obj = plane()
    obj.shape_key_add(name="Basis")
    for name in ("BS_Joy", "anger_shape", "jawOpen"):
        obj.shape_key_add(name=name, from_mix=False)
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig"])
    check(result == {"FINISHED"}, f"import failed: {error}")
    ops = addon("ops")
    material, node = emission_material(obj, "Haemoglobin")
    group = node.node_tree
    rig = perfuse.Rig.load(args["rig"])
    names = [s.name for s in node.inputs]
    check(names == rig.expressions, f"group inputs {names}, rig expressions {rig.expressions}")
    check([s.name for s in node.outputs][:3] == ["Haemoglobin", "Melanin", "Albedo"], f"outputs {list(node.outputs)}")
    check(group.name == "Perfuse Skin", group.name)
    links = {link.expression: link.source for link in obj.perfuse.links}
    check(links["joy"] == "BS_Joy" and links["anger"] == "anger_shape" and links["fear"] == "", f"links {links}")
    check(ops.unmatched_shape_keys(obj) == ["jawOpen"], ops.unmatched_shape_keys(obj))
    render_setup(scene, args["size"])
    folder = Path(args["scratch"])
    keys = obj.data.shape_keys.key_blocks
    worst = 0.0
    # Shape-key values (drivers carry them to the group), including a sum above 1.
    for joy, anger in [(0.0, 0.0), (0.6, 0.3), (1.0, 0.8)]:
        keys["BS_Joy"].value, keys["anger_shape"].value = joy, anger
        got = render(scene, folder / f"sk_{joy}_{anger}.exr", frame=1)
        expected = rig.evaluate({"joy": joy, "anger": anger}).array[0]
        for c in range(3):
            difference = float(np.abs(got[c] - expected).max())
            worst = max(worst, difference)
            check(difference < 2e-5, f"shape keys joy={joy} anger={anger}: channel {c} differs by {difference} "
                                     f"(range {expected.min()}..{expected.max()})")
    # Keyed weights across frames (linear keys): frame 2 is halfway.
    for frame, (joy, anger) in [(1, (1.0, 0.0)), (3, (0.0, 1.0))]:
        keys["BS_Joy"].value, keys["anger_shape"].value = joy, anger
        keys["BS_Joy"].keyframe_insert("value", frame=frame)
        keys["anger_shape"].keyframe_insert("value", frame=frame)
    for frame, weights in [(1, {"joy": 1.0, "anger": 0.0}), (2, {"joy": 0.5, "anger": 0.5}),
                           (3, {"joy": 0.0, "anger": 1.0})]:
        got = render(scene, folder / f"frame_{frame}.exr", frame=frame)[0]
        expected = rig.evaluate(weights).array[0]
        difference = float(np.abs(got - expected).max())
        worst = max(worst, difference)
        check(difference < 2e-5, f"frame {frame} {weights}: differs by {difference}")
    # The bake reads what the drivers put on the group's inputs at each frame.
    scene.frame_start, scene.frame_end = 1, 3
    result, error = run_op(bpy.ops.perfuse.bake, directory=str(folder / "bake"))
    check(result == {"FINISHED"}, error)
    for frame, weights in [(1, {"joy": 1.0, "anger": 0.0}), (2, {"joy": 0.5, "anger": 0.5}),
                           (3, {"joy": 0.0, "anger": 1.0})]:
        baked = perfuse.load(folder / "bake" / f"haemoglobin.{frame:04d}.exr").array[0]
        difference = float(np.abs(baked - rig.evaluate(weights).array[0]).max())
        check(difference < 1e-6, f"bake of driven weights, frame {frame}: differs by {difference}")
    bpy.ops.wm.save_as_mainfile(filepath=str(folder / "render.blend"))
    print(f"PASS render: {args['size']}x{args['size']} Cycles renders equal rig.evaluate (max |diff| {worst:.2e}); "
          f"bake of the driven weights too")


def check_states(args):
    """A rig with states (exercise, alcohol): the group has one input per state after the expressions,
    each driven by the object's custom property perfuse_state_NAME; renders of the Haemoglobin at set and
    keyed intensities equal the core's rig.evaluate(weights, states=...) at the texels; the bake too."""
    perfuse = enable()
    scene = bpy.context.scene
    obj = plane()
    obj.shape_key_add(name="Basis")
    obj.shape_key_add(name="joy", from_mix=False)
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["state_rig"])
    check(result == {"FINISHED"}, f"import failed: {error}")
    rig = perfuse.Rig.load(args["state_rig"])
    check(rig.states == ["exercise", "alcohol"], f"rig states {rig.states}")
    material, node = emission_material(obj, "Haemoglobin")
    names = [s.name for s in node.inputs]
    check(names == rig.expressions + rig.states, f"group inputs {names}, rig {rig.expressions} + {rig.states}")
    for name in rig.states:
        prop = f"perfuse_state_{name}"
        check(prop in obj.keys() and obj[prop] == 0.0, f"no custom property {prop} at 0 on {obj.name}")
    render_setup(scene, args["size"])
    folder = Path(args["scratch"])
    keys = obj.data.shape_keys.key_blocks
    worst = 0.0
    for joy, exercise, alcohol in [(0.0, 0.8, 0.0), (0.7, 1.0, 0.5), (0.3, 0.0, 1.0)]:
        keys["joy"].value = joy
        obj["perfuse_state_exercise"], obj["perfuse_state_alcohol"] = exercise, alcohol
        obj.update_tag()  # a Python ID-property write does not tag the object (the UI's does)
        bpy.context.view_layer.update()
        got = render(scene, folder / f"state_{joy}_{exercise}_{alcohol}.exr", frame=1)[0]
        expected = rig.evaluate({"joy": joy}, states={"exercise": exercise, "alcohol": alcohol}).array[0]
        plain = rig.evaluate({"joy": joy}).array[0]
        difference = float(np.abs(got - expected).max())
        worst = max(worst, difference)
        check(difference < 2e-5, f"joy={joy} exercise={exercise} alcohol={alcohol}: differs by {difference}")
        check(float(np.abs(expected - plain).max()) > 20 * 2e-5, "the state changes too little to be seen")
    # Keyed intensity (an animatable property): frame 2 is halfway between 0 and 1.
    keys["joy"].value = 0.0
    obj["perfuse_state_alcohol"] = 0.0
    obj.update_tag()
    for frame, value in [(1, 0.0), (3, 1.0)]:
        obj["perfuse_state_exercise"] = value
        obj.keyframe_insert('["perfuse_state_exercise"]', frame=frame)
    for frame, value in [(1, 0.0), (2, 0.5), (3, 1.0)]:
        got = render(scene, folder / f"state_frame_{frame}.exr", frame=frame)[0]
        expected = rig.evaluate({}, states={"exercise": value}).array[0]
        difference = float(np.abs(got - expected).max())
        worst = max(worst, difference)
        check(difference < 2e-5, f"keyed exercise, frame {frame} ({value}): differs by {difference}")
    scene.frame_start, scene.frame_end = 1, 3
    result, error = run_op(bpy.ops.perfuse.bake, directory=str(folder / "bake"))
    check(result == {"FINISHED"}, error)
    for frame, value in [(1, 0.0), (2, 0.5), (3, 1.0)]:
        baked = perfuse.load(folder / "bake" / f"haemoglobin.{frame:04d}.exr").array[0]
        difference = float(np.abs(baked - rig.evaluate({}, states={"exercise": value}).array[0]).max())
        check(difference < 1e-6, f"bake with keyed exercise, frame {frame}: differs by {difference}")
    print(f"PASS states: renders with states set and keyed equal rig.evaluate(states=...) (max |diff| "
          f"{worst:.2e}); the bake too")


def check_wheel(args):
    """Wheel drivers (simple expressions) give the core's wheel weights."""
    perfuse = enable()
    obj = plane()
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig"])
    check(result == {"FINISHED"}, error)
    result, error = run_op(bpy.ops.perfuse.drive_weights, use_wheel=True)
    check(result == {"FINISHED"}, error)
    ops = addon("ops")
    material, node = ops.perfuse_group_node(obj)
    rig = perfuse.Rig.load(args["rig"])
    drivers = list(material.node_tree.animation_data.drivers) + list(obj.animation_data.drivers)
    check(all(fc.driver.is_simple_expression for fc in drivers), "a wheel driver is not a simple expression")
    spokes = [e["name"] for e in rig.manifest["expressions"] if e.get("wheel_angle_degrees") is not None]
    check(len(material.node_tree.animation_data.drivers) == len(spokes), f"{len(drivers)} drivers for {len(spokes)} spokes")
    worst = 0.0
    for x, y in [(0, 0), (1, 0), (0.3, 0.2), (-0.5, 0.4), (0.1, -0.9), (-0.6, -0.6), (-1, 0)]:
        obj[ops.WHEEL_X], obj[ops.WHEEL_Y] = float(x), float(y)
        obj.update_tag()  # a Python ID-property write does not tag the object (the UI's does)
        bpy.context.view_layer.update()
        expected = rig.wheel_weights(x, y)
        for name in spokes:
            got = node.inputs[name].default_value
            worst = max(worst, abs(got - expected[name]))
            check(abs(got - expected[name]) < 1e-6, f"wheel ({x}, {y}): {name} = {got}, core {expected[name]}")
    # Any property can drive an expression: a custom property of the object, typed as a data path.
    obj["my_fear"] = 0.25
    next(link for link in obj.perfuse.links if link.expression == "fear").source = '["my_fear"]'
    result, error = run_op(bpy.ops.perfuse.drive_weights, use_wheel=True)
    check(result == {"FINISHED"}, error)
    obj[ops.WHEEL_X], obj[ops.WHEEL_Y] = 0.0, 0.0
    obj.update_tag()
    bpy.context.view_layer.update()
    check(abs(node.inputs["fear"].default_value - 0.25) < 1e-7, f"fear = {node.inputs['fear'].default_value}")
    next(link for link in obj.perfuse.links if link.expression == "fear").source = '["missing"]'
    result, error = run_op(bpy.ops.perfuse.drive_weights)
    check(result == {"CANCELLED"} and "missing" in error, error)
    # A second mesh importing the same rig shares its node group and images.
    groups, images = len(bpy.data.node_groups), len(bpy.data.images)
    other = plane("other")
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig"])
    check(result == {"FINISHED"}, error)
    check((len(bpy.data.node_groups), len(bpy.data.images)) == (groups, images), "a second import rebuilt the group")
    check(ops.perfuse_group_node(other)[1].node_tree == node.node_tree, "the second mesh has another group")
    print(f"PASS wheel: {len(spokes)} spoke drivers equal rig.wheel_weights (max |diff| {worst:.1e})")


def check_geometric_plane(args):
    """Geometric mode in final renders: a grid whose shape key scales it by 1.5 about its centre, keyed
    0 → 1 over frames 1..3: the divergence is 2(s − 1) (analytic), 0, 0.5, 1 at frames 1, 2, 3; an
    Attribute node → Emission render shows it. Saves the .blend for the harness's `blender -f` run."""
    enable()
    scene = bpy.context.scene
    obj = plane("grid", size=2.0, subdivisions=6)
    obj.shape_key_add(name="Basis")
    key = obj.shape_key_add(name="grow", from_mix=False)
    for point in key.data:
        point.co = point.co * 1.5
    for frame, value in [(1, 0.0), (3, 1.0)]:
        key.value = value
        key.keyframe_insert("value", frame=frame)
    material = node_material("divergence")
    tree = material.node_tree
    attribute = tree.nodes.new("ShaderNodeAttribute")
    attribute.attribute_type, attribute.attribute_name = "GEOMETRY", "perfuse_divergence"
    emission = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(attribute.outputs["Fac"], emission.inputs["Color"])
    tree.links.new(emission.outputs[0], next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL").inputs[0])
    obj.data.materials.append(material)
    result, error = run_op(bpy.ops.perfuse.geometric, enable=True)
    check(result == {"FINISHED"}, error)
    render_setup(scene, 16, samples=1)
    folder = Path(args["scratch"])
    for frame, expected in [(1, 0.0), (2, 0.5), (3, 1.0)]:
        got = render(scene, folder / f"div_{frame}.exr", frame=frame)[0]
        check(np.allclose(got, expected, atol=1e-5), f"frame {frame}: divergence renders {got.min()}..{got.max()}, "
                                                     f"expected {expected}")
    scene.frame_set(1)  # the saved file is at frame 1: a render of frame 3 must update it itself
    scene.render.filepath = str(folder / "farm_")
    bpy.ops.wm.save_as_mainfile(filepath=str(folder / "geometric.blend"))
    print("PASS geometric_plane: rendered divergence 0, 0.5, 1 at frames 1, 2, 3 (analytic 2(s-1))")


def check_farm(args):
    """A farm's render in the bpy module, as near as it gets to the program's
    `blender -b --factory-startup --addons ADDON FILE.blend -F OPEN_EXR -f FRAME`, which the module has no
    command line for: the launcher made the factory settings and opened the saved file; this enables the
    add-on and renders frames FRAME..FRAME as an animation (the render pipeline's animation path, which
    `-f` takes too) to the file's output path. What differs from the program: the add-on is enabled after
    the file is loaded rather than before (its handlers are persistent and it has no load_post handler, so
    nothing here depends on the order); the frame range is set on the scene in memory (`-f` leaves the
    scene's range alone); and the output format is set in the script rather than by -F."""
    addon_utils.enable(args["addon"], default_set=True, handle_error=None)
    check(args["addon"] in bpy.context.preferences.addons, f"{args['addon']} did not enable")
    scene, frame = bpy.context.scene, args["frame"]
    check(scene.frame_current == 1, f"{bpy.data.filepath} was saved at frame {scene.frame_current}, expected 1")
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.frame_start = scene.frame_end = frame
    bpy.ops.render.render(animation=True)
    print(f"PASS farm: frame {frame} of {bpy.data.filepath} rendered to {scene.render.frame_path(frame=frame)}")


def grid_mesh(name, x_range, y_range, count):
    """A flat grid (z = 0) of count x count vertices over x_range x y_range, two triangles per cell, as a
    new object at the origin (world = object coordinates). Vertex i + count * j is at (x_i, y_j)."""
    xs, ys = np.linspace(*x_range, count), np.linspace(*y_range, count)
    positions = np.zeros((count * count, 3), np.float32)
    positions[:, 0] = np.tile(xs, count)
    positions[:, 1] = np.repeat(ys, count)
    i, j = np.meshgrid(np.arange(count - 1), np.arange(count - 1))
    a = (i + count * j).ravel()
    triangles = np.concatenate([np.stack([a, a + 1, a + count + 1], 1), np.stack([a, a + count + 1, a + count], 1)])
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(positions))
    mesh.vertices.foreach_set("co", positions.ravel())
    mesh.loops.add(triangles.size)
    mesh.loops.foreach_set("vertex_index", triangles.ravel().astype(np.int32))
    mesh.polygons.add(len(triangles))
    mesh.polygons.foreach_set("loop_start", np.arange(0, triangles.size, 3, dtype=np.int32))
    if bpy.app.version < (4, 0, 0):  # 4.0+ derives the corner counts from loop_start
        mesh.polygons.foreach_set("loop_total", np.full(len(triangles), 3, np.int32))
    mesh.update()
    mesh.validate()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj, positions


def armature_with_bones(name, bones):
    """An armature object at the origin with bones {name: (head, tail)} (in the x-y plane, pointing +y, so a
    bone's local x and z are the world's: pose scale (sx, sy, 1) and rotation about z stay in the plane)."""
    armature = bpy.data.objects.new(name, bpy.data.armatures.new(name))
    bpy.context.scene.collection.objects.link(armature)
    bpy.context.view_layer.objects.active = armature
    bpy.ops.object.mode_set(mode="EDIT")
    for bone_name, (head, tail) in bones.items():
        bone = armature.data.edit_bones.new(bone_name)
        bone.head, bone.tail, bone.roll = head, tail, 0.0
    bpy.ops.object.mode_set(mode="OBJECT")
    return armature


def divergence_material():
    """Attribute perfuse_divergence (Geometry) → Emission (strength 1) → Surface: the render shows the attribute."""
    material = node_material("divergence")
    tree = material.node_tree
    attribute = tree.nodes.new("ShaderNodeAttribute")
    attribute.attribute_type, attribute.attribute_name = "GEOMETRY", "perfuse_divergence"
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    tree.links.new(attribute.outputs["Fac"], emission.inputs["Color"])
    tree.links.new(emission.outputs[0], next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL").inputs["Surface"])
    return material


def write_obj(path, positions, triangles):
    with open(path, "w") as out:
        out.writelines(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in positions)
        out.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in triangles)


def export_evaluated_obj(obj, path):
    """The object's evaluated mesh (modifiers, shape keys; render settings) in world coordinates, by
    Blender's own OBJ exporter, axes as Blender's (forward y, up z)."""
    for other in bpy.context.view_layer.objects:
        other.select_set(other == obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.wm.obj_export(filepath=str(path), export_selected_objects=True, apply_modifiers=True,
                          export_eval_mode="DAG_EVAL_RENDER", export_uv=False, export_normals=False,
                          export_materials=False, forward_axis="Y", up_axis="Z")


def check_geometric_armature(args):
    """Geometric mode in an animation render (bpy.ops.render.render(animation=True), frames 1..3, interface
    locked as a farm or a careful artist renders): a triangulated grid deformed by an ARMATURE modifier
    (two bones: one scales, one rotates, blended by smooth vertex weights) and one deformed by two shape
    keys, side by side under an orthographic camera, each with an Emission of perfuse_divergence. Writes
    each frame's EXR, each object's rest mesh and each frame's evaluated mesh (OBJ, Blender's exporter),
    and layout.json; the harness computes the divergence from the OBJs with the CLI and compares."""
    enable()
    scene = bpy.context.scene
    folder = Path(args["scratch"])
    count = 13
    material = divergence_material()
    # The armature-driven grid, left: bone a scales about (-1.2, 0), bone b rotates about it.
    skinned, rest_skinned = grid_mesh("skinned", (-1.9, -0.5), (-0.7, 0.7), count)
    rig = armature_with_bones("rig", {"a": ((-1.2, 0, 0), (-1.2, 0.5, 0)), "b": ((-1.2, 0, 0), (-1.2, 0.5, 0))})
    weight_a = 0.5 + 0.5 * np.tanh(3 * (rest_skinned[:, 0] + 1.2) + 2 * rest_skinned[:, 1])
    group_a, group_b = skinned.vertex_groups.new(name="a"), skinned.vertex_groups.new(name="b")
    for index, w in enumerate(weight_a):
        group_a.add([index], float(w), "REPLACE")
        group_b.add([index], float(1 - w), "REPLACE")
    modifier = skinned.modifiers.new("Armature", "ARMATURE")
    modifier.object = rig
    bone_a, bone_b = rig.pose.bones["a"], rig.pose.bones["b"]
    bone_b.rotation_mode = "XYZ"
    for frame, scale, angle in [(1, (1.0, 1.0), 0.0), (2, (1.25, 1.2), 0.0), (3, (0.85, 1.15), math.radians(25))]:
        bone_a.scale = (scale[0], scale[1], 1.0)
        bone_b.rotation_euler = (0.0, 0.0, angle)
        bone_a.keyframe_insert("scale", frame=frame)
        bone_b.keyframe_insert("rotation_euler", frame=frame)
    # The shape-key grid, right: "grow" scales it by 1.3 about its centre, "wave" stretches x unevenly.
    keyed, rest_keyed = grid_mesh("keyed", (0.5, 1.9), (-0.7, 0.7), count)
    keyed.shape_key_add(name="Basis")
    grow, wave = keyed.shape_key_add(name="grow", from_mix=False), keyed.shape_key_add(name="wave", from_mix=False)
    centre = np.array([1.2, 0.0, 0.0])
    grown = centre + (rest_keyed - centre) * 1.3
    waved = rest_keyed.copy()
    waved[:, 0] += 0.12 * np.sin(4 * (rest_keyed[:, 0] - 0.5)) * (1 + rest_keyed[:, 1])
    grow.data.foreach_set("co", grown.ravel())
    wave.data.foreach_set("co", waved.ravel())
    for frame, (g, w) in [(1, (0.0, 0.0)), (2, (1.0, 0.0)), (3, (0.4, 1.0))]:
        grow.value, wave.value = g, w
        grow.keyframe_insert("value", frame=frame)
        wave.keyframe_insert("value", frame=frame)
    triangles = {}
    for obj, rest in ((skinned, rest_skinned), (keyed, rest_keyed)):
        obj.data.materials.append(material)
        bpy.context.view_layer.objects.active = obj
        result, error = run_op(bpy.ops.perfuse.geometric, enable=True)
        check(result == {"FINISHED"}, f"geometric mode on {obj.name}: {error}")
        corners = np.empty(len(obj.data.loops), np.int32)
        obj.data.loops.foreach_get("vertex_index", corners)
        triangles[obj.name] = corners.reshape(-1, 3)
        write_obj(folder / f"{obj.name}_rest.obj", rest, triangles[obj.name])
    resolution, ortho_scale = args["resolution"], 4.6  # [x, y] pixels; the width 4.6 spans both grids
    render_setup(scene, resolution[0])
    scene.render.resolution_y = resolution[1]
    scene.camera.data.ortho_scale = ortho_scale
    frames = [1, 2, 3]
    for frame in frames:  # the evaluated meshes, exported before the render (which must not need them)
        scene.frame_set(frame)
        for obj in (skinned, keyed):
            export_evaluated_obj(obj, folder / f"{obj.name}_{frame:04d}.obj")
    # Start the render from another frame than its first, so a stale attribute would show.
    scene.frame_set(3)
    scene.frame_start, scene.frame_end = frames[0], frames[-1]
    scene.render.use_lock_interface = True
    scene.render.filepath = str(folder / "render_")
    bpy.ops.render.render(animation=True)
    missing = [f for f in frames if not (folder / f"render_{f:04d}.exr").is_file()]
    check(not missing, f"the animation render wrote no render_####.exr for frames {missing} in {folder}")
    (folder / "layout.json").write_text(json.dumps({
        "resolution": resolution, "ortho_scale": ortho_scale, "camera_xy": list(scene.camera.location[:2]),
        "frames": frames, "objects": [skinned.name, keyed.name]}))
    print(f"PASS geometric_armature: frames {frames} rendered as an animation (armature and shape keys, "
          f"{count * count} vertices each); the harness compares them with the CLI")


def check_geometric_speed(args):
    """Geometric mode's per-frame cost on a grid of ~100k vertices driven by an armature (one bone, keyed
    scale over 21 frames): medians of the add-on's update (as its handler times it) and of scene.frame_set
    with geometric mode off and on. The attribute at the last frame equals the core's divergence of the
    evaluated positions (perfuse.Divergence on the arrays read here)."""
    perfuse = enable()
    ops = addon("ops")
    scene = bpy.context.scene
    count = args["grid"]
    obj, rest = grid_mesh("dense", (-1, 1), (-1, 1), count)
    rig = armature_with_bones("rig", {"bone": ((0, -1, 0), (0, 0, 0))})
    group = obj.vertex_groups.new(name="bone")
    weights = 0.5 + 0.5 * np.tanh(2 * rest[:, 0])
    for value in np.unique(np.round(weights, 3)):  # vertex_groups.add takes one weight per call
        group.add(np.flatnonzero(np.round(weights, 3) == value).tolist(), float(value), "REPLACE")
    obj.modifiers.new("Armature", "ARMATURE").object = rig
    bone = rig.pose.bones["bone"]
    frames = list(range(1, 22))
    for frame in frames:
        bone.scale = (1 + 0.02 * frame, 1 + 0.01 * frame, 1.0)
        bone.keyframe_insert("scale", frame=frame)
    bpy.context.view_layer.objects.active = obj
    start = time.perf_counter()
    result, error = run_op(bpy.ops.perfuse.geometric, enable=True)
    enable_ms = (time.perf_counter() - start) * 1000
    check(result == {"FINISHED"}, error)
    timings = {}
    for mode in (False, True):
        obj.perfuse.geometric = mode
        scene.frame_set(frames[0])
        frame_ms, update_ms = [], []
        for frame in frames[1:]:
            ops._Geometric.last_ms.pop(obj.name_full, None)
            start = time.perf_counter()
            scene.frame_set(frame)
            frame_ms.append((time.perf_counter() - start) * 1000)
            if mode:
                check(obj.name_full in ops._Geometric.last_ms, f"frame {frame}: geometric mode did not update")
                update_ms.append(ops._Geometric.last_ms[obj.name_full])
        timings[mode] = (statistics.median(frame_ms), statistics.median(update_ms) if update_ms else None)
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    positions = np.empty(len(evaluated.vertices) * 3, np.float32)
    evaluated.vertices.foreach_get("co", positions)
    got = np.empty(len(evaluated.vertices), np.float32)
    evaluated.attributes["perfuse_divergence"].data.foreach_get("value", got)
    corners = np.empty(len(obj.data.loops), np.int32)
    obj.data.loops.foreach_get("vertex_index", corners)
    expected = perfuse.Divergence(rest, np.full(len(corners) // 3, 3, np.int32), corners).per_vertex(
        positions.reshape(-1, 3))
    check(np.allclose(got, expected, atol=1e-5), f"attribute differs from the core by {np.abs(got - expected).max()}")
    check(float(np.abs(expected).max()) > 0.1, "the armature should deform the grid")
    print(f"PASS geometric_speed: Blender {bpy.app.version_string}, {len(rest)} vertices, {len(corners) // 3} "
          f"triangles: update {timings[True][1]:.1f} ms (median of {len(frames) - 1} frames); frame_set "
          f"{timings[False][0]:.1f} ms off, {timings[True][0]:.1f} ms on; enabling (builds the operator) "
          f"{enable_ms:.0f} ms")


def read_obj(path):
    """Vertex positions and polygons of an OBJ (v and f lines only; the ICT files have one UV set)."""
    positions, sizes, corners = [], [], []
    with open(path) as text:
        for line in text:
            if line.startswith("v "):
                positions.append([float(v) for v in line.split()[1:4]])
            elif line.startswith("f "):
                face = [int(item.split("/")[0]) - 1 for item in line.split()[1:]]
                sizes.append(len(face))
                corners.extend(face)
    return np.array(positions, np.float32), np.array(sizes, np.int32), np.array(corners, np.int32)


def check_geometric_face(args):
    """The ICT face with one shape key applied: the attribute equals the core's per-vertex divergence;
    the per-frame update time on ~11k vertices (reported)."""
    perfuse = enable()
    folder = Path(args["face"])
    rest, sizes, corners = read_obj(folder / "neutral.obj")
    target, _, _ = read_obj(folder / f"{args['shape']}.obj")
    mesh = bpy.data.meshes.new("ict")
    faces, start = [], 0
    for size in sizes:
        faces.append(corners[start:start + size].tolist())
        start += size
    mesh.from_pydata(rest.tolist(), [], faces)
    mesh.update()
    obj = bpy.data.objects.new("ict", mesh)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.shape_key_add(name="Basis")
    key = obj.shape_key_add(name=args["shape"], from_mix=False)
    key.data.foreach_set("co", target.ravel())
    key.value = 1.0
    result, error = run_op(bpy.ops.perfuse.geometric, enable=True)
    check(result == {"FINISHED"}, error)
    bpy.context.scene.frame_set(2)
    expected = perfuse.Divergence(rest, sizes, corners).per_vertex(target)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph).data
    got = np.empty(len(evaluated.vertices), np.float32)
    evaluated.attributes["perfuse_divergence"].data.foreach_get("value", got)
    check(np.allclose(got, expected, atol=1e-6), f"attribute differs from the core by {np.abs(got - expected).max()}")
    check(float(np.abs(expected).max()) > 1e-3, "the shape key should deform the face")
    ops = addon("ops")
    times = []
    for frame in range(3, 23):
        key.value = (frame % 10) / 10 + 0.05
        depsgraph = bpy.context.evaluated_depsgraph_get()
        start = time.perf_counter()
        ops.update_divergence(obj, depsgraph)
        times.append((time.perf_counter() - start) * 1000)
    # Whole frame changes (Blender's evaluation + the handler), keyed shape key, geometric mode off / on.
    scene = bpy.context.scene
    for frame, value in [(1, 0.0), (40, 1.0)]:
        key.value = value
        key.keyframe_insert("value", frame=frame)
    frame_ms = {}
    for mode in (False, True):
        obj.perfuse.geometric = mode
        samples = []
        for frame in range(2, 40, 2) if mode else range(3, 41, 2):
            start = time.perf_counter()
            scene.frame_set(frame)
            samples.append((time.perf_counter() - start) * 1000)
        frame_ms[mode] = statistics.median(samples)
    got = np.empty(len(rest), np.float32)
    obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data.attributes["perfuse_divergence"].data.foreach_get(
        "value", got)
    check(np.allclose(got, perfuse.Divergence(rest, sizes, corners).per_vertex(rest + (target - rest) * key.value),
                      atol=1e-5), "after frame_set the attribute is not the keyed frame's divergence")
    print(f"PASS geometric_face: {len(rest)} vertices, {args['shape']}: attribute equals the core "
          f"(|div| up to {np.abs(expected).max():.3f}); update {statistics.median(times):.2f} ms median of "
          f"{len(times)} (min {min(times):.2f}, max {max(times):.2f}); frame_set {frame_ms[False]:.2f} ms without, "
          f"{frame_ms[True]:.2f} ms with geometric mode (medians of 19)")


def check_bake(args):
    """Bake frames 1..3 of keyed weights: the files equal rig.evaluate; a second run skips them all."""
    perfuse = enable()
    scene = bpy.context.scene
    obj = plane()
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig"])
    check(result == {"FINISHED"}, error)
    ops = addon("ops")
    material, node = ops.perfuse_group_node(obj)
    for frame, joy in [(1, 0.0), (3, 1.0)]:
        node.inputs["joy"].default_value = joy
        node.inputs["joy"].keyframe_insert("default_value", frame=frame)
    out = Path(args["scratch"]) / "bake"
    scene.frame_start, scene.frame_end = 1, 3
    result, error = run_op(bpy.ops.perfuse.bake, directory=str(out))
    check(result == {"FINISHED"}, error)
    rig = perfuse.Rig.load(args["rig"])
    files = sorted(p.name for p in out.iterdir())
    check(files == [f"haemoglobin.{f:04d}.exr" for f in (1, 2, 3)], files)
    for frame, joy in [(1, 0.0), (2, 0.5), (3, 1.0)]:
        got = perfuse.load(out / f"haemoglobin.{frame:04d}.exr").array
        check(np.array_equal(got, rig.evaluate({"joy": joy}).array), f"baked frame {frame} differs")
    stamps = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    result, error = run_op(bpy.ops.perfuse.bake, directory=str(out))
    check(result == {"FINISHED"}, error)
    check({p.name: p.stat().st_mtime_ns for p in out.iterdir()} == stamps, "the skip-existing run rewrote files")
    result, error = run_op(bpy.ops.perfuse.bake, directory=str(out), albedo=True)
    if "albedo" not in node.node_tree.get("perfuse_outputs", []):
        check(result == {"CANCELLED"} and "albedo" in error, f"albedo bake without a LUT: {result} {error}")
    print("PASS bake: 3 frames equal rig.evaluate; second run wrote nothing")


def check_bad_input(args):
    enable()
    scene = bpy.context.scene
    before = counts()
    for rig, expected in [(args["rig_missing"], args["missing_file"]), (args["rig_schema"], "rig.json"),
                          (str(Path(args["scratch"]) / "nowhere.perfuse"), "nowhere.perfuse")]:
        plane()
        result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=rig)
        check(result == {"CANCELLED"} and expected in error, f"{rig}: {result} {error!r}, expected {expected!r}")
        check(counts() == before, f"{rig}: left datablocks behind: {counts()} vs {before}")
    camera = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    scene.collection.objects.link(camera)
    bpy.context.view_layer.objects.active = camera
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig"])
    check(result == {"CANCELLED"} and "cam" in error and "not a mesh" in error, error)
    obj = plane("no_uv")
    obj.data.uv_layers.remove(obj.data.uv_layers[0])
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig"])
    check(result == {"CANCELLED"} and "no UV map" in error, error)
    check(counts() == before, f"left datablocks behind: {counts()} vs {before}")
    result, error = run_op(bpy.ops.perfuse.drive_weights)
    check(result == {"CANCELLED"} and "no Perfuse Skin material" in error, error)
    result, error = run_op(bpy.ops.perfuse.bake, directory=args["scratch"])
    check(result == {"CANCELLED"} and "Perfuse Skin" in error, error)
    # An artist's material is replaced in the active slot only, and kept (fake user) rather than lost.
    obj = plane("dressed")
    artist = bpy.data.materials.new("artist")
    obj.data.materials.append(artist)
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig"])
    check(result == {"FINISHED"}, error)
    check(obj.active_material.name.startswith("Perfuse Skin") and len(obj.material_slots) == 1,
          [s.material.name for s in obj.material_slots])
    check(bpy.data.materials.get("artist") is not None and artist.use_fake_user, "the artist's material was not kept")
    print("PASS bad_input: missing file, schema version, missing folder, non-mesh, no UVs: reported, nothing left")


def check_capture(args):
    perfuse = enable()
    obj = plane()
    result, error = run_op(bpy.ops.perfuse.import_capture, melanin=args["melanin"], haemoglobin=args["haemoglobin"])
    check(result == {"FINISHED"}, error)
    material = obj.active_material
    for quantity in ("melanin", "haemoglobin"):
        image = material.node_tree.nodes[quantity.capitalize()].image
        pixels = np.empty(image.size[0] * image.size[1] * 4, np.float32)
        image.pixels.foreach_get(pixels)
        top_down = pixels.reshape(image.size[1], image.size[0], 4)[::-1, :, 0]
        expected = perfuse.load_quantity(args[quantity], quantity).array[0]
        check(np.array_equal(top_down, expected), f"{quantity} image differs from the file")
        check(image.colorspace_settings.name == "Non-Color", image.colorspace_settings.name)
    check("calibration" in json.loads(material["perfuse_capture"]), material["perfuse_capture"])
    before = counts()
    result, error = run_op(bpy.ops.perfuse.import_capture, melanin=args["rgb"], haemoglobin=args["haemoglobin"])
    check(result == {"CANCELLED"} and "melanin" in error, error)
    check(counts() == before, "a failed capture import left datablocks")
    print("PASS capture: melanin and haemoglobin on a material, calibration read; a wrong channel is reported")


def check_graph_kinds(args):
    """The node kinds today's rigs do not use yet (texture_fetch_2d for the albedo LUT, attribute_input,
    log, minimum), in a graph extended by the harness: Cycles renders of Albedo and Geometric Haemoglobin
    equal perfuse.host.interpret_graph (numpy) at the texels."""
    perfuse = enable()
    from perfuse import host
    nodes, ops = addon("nodes"), addon("ops")
    scene = bpy.context.scene
    graph = json.loads(Path(args["graph"]).read_text())
    obj = plane()
    divergence = obj.data.attributes.new("perfuse_divergence", "FLOAT", "POINT")
    divergence.data.foreach_set("value", [0.5 * v.co.x + 0.25 * v.co.y for v in obj.data.vertices])
    rig = perfuse.Rig.load(args["rig_lut"])
    created = []
    group, _ = nodes.build_group(perfuse, rig, Path(args["rig_lut"]), created, graph=graph)
    material, node = ops.make_material(obj, group, created)
    render_setup(scene, args["size"])
    weights = {"joy": 0.7, "anger": 0.5}
    for name, value in weights.items():
        node.inputs[name].default_value = value
    size = args["size"]
    u, v = host.texel_uv(size, size)
    x, y = 2 * u - 1, 2 * v - 1  # the plane's coordinates at those texels
    expected = host.interpret_graph(graph, args["rig_lut"], weights, u, v,
                                    attributes={"perfuse_divergence": 0.5 * x + 0.25 * y})
    emission_material(obj, "Albedo")
    got = render(scene, Path(args["scratch"]) / "albedo.exr")
    worst = float(np.abs(got - expected["albedo"]).max())
    check(worst < 1e-4, f"Albedo render differs from interpret_graph by {worst}")
    emission_material(obj, "Geometric Haemoglobin")
    got = render(scene, Path(args["scratch"]) / "geometric.exr")[0]
    worst_g = float(np.abs(got - expected["geometric_haemoglobin"]).max())
    check(worst_g < 1e-5, f"Geometric Haemoglobin render differs from interpret_graph by {worst_g}")
    print(f"PASS graph_kinds: Albedo (LUT fetch) within {worst:.1e}, Geometric Haemoglobin within {worst_g:.1e}")


def check_eevee(args):
    """EEVEE (under xvfb-run): shape keys → Haemoglobin emission renders agree with rig.evaluate (EEVEE
    samples the pixel area, so the bound is the pixel's 3 x 3 texel neighbourhood, not equality)."""
    perfuse = enable()
    scene = bpy.context.scene
    obj = plane()
    obj.shape_key_add(name="Basis")
    obj.shape_key_add(name="joy", from_mix=False)
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig"])
    check(result == {"FINISHED"}, error)
    emission_material(obj, "Haemoglobin")
    render_setup(scene, args["size"], engine="EEVEE")
    rig = perfuse.Rig.load(args["rig"])
    renders, expected = [], []
    for joy in (0.0, 0.8):
        obj.data.shape_keys.key_blocks["joy"].value = joy
        got = render(scene, Path(args["scratch"]) / f"eevee_{joy}.exr", frame=1)[0]
        want = rig.evaluate({"joy": joy}).array[0]
        # EEVEE averages the bilinear texture over each pixel (its sample is not the pixel centre), so a
        # pixel is a convex combination of the 3 x 3 texels around it: it must lie within their range.
        padded = np.pad(want, 1, mode="edge")
        windows = np.stack([padded[dy:dy + want.shape[0], dx:dx + want.shape[1]] for dy in range(3) for dx in range(3)])
        low, high = windows.min(axis=0) - 1e-4, windows.max(axis=0) + 1e-4
        outside = int(np.count_nonzero((got < low) | (got > high)))
        check(outside == 0, f"EEVEE joy={joy}: {outside} pixels outside their 3x3 texel range")
        renders.append(got)
        expected.append(want)
    correlation = float(np.corrcoef((renders[1] - renders[0]).ravel(), (expected[1] - expected[0]).ravel())[0, 1])
    check(correlation > 0.95, f"EEVEE: the change joy 0 -> 0.8 correlates {correlation} with the core's")
    print(f"PASS eevee: {args['size']}x{args['size']} EEVEE renders within the 3x3 texel range of rig.evaluate; "
          f"change correlates {correlation:.4f}")


def check_albedo_rig(args):
    """A rig built with --albedo-lut and --beta: Cycles renders of the group's Albedo, Geometric
    Haemoglobin and Geometric Albedo equal the core's rig.evaluate_output at the texels (the divergence
    attribute is linear on the plane, so its texel map is exact); the albedo bake equals it too."""
    perfuse = enable()
    from perfuse import host
    scene = bpy.context.scene
    obj = plane()
    divergence = obj.data.attributes.new("perfuse_divergence", "FLOAT", "POINT")
    divergence.data.foreach_set("value", [0.5 * v.co.x + 0.25 * v.co.y for v in obj.data.vertices])
    result, error = run_op(bpy.ops.import_scene.perfuse_rig, filepath=args["rig_albedo"])
    check(result == {"FINISHED"}, error)
    rig = perfuse.Rig.load(args["rig_albedo"])
    ops = addon("ops")
    material, node = ops.perfuse_group_node(obj)
    labels = [s.name for s in node.outputs]
    check(labels == ["Haemoglobin", "Melanin", "Albedo", "Geometric Haemoglobin", "Geometric Albedo"], labels)
    render_setup(scene, args["size"])
    u, v = host.texel_uv(rig.width, rig.height)
    texel_divergence = perfuse.Map.from_array((0.5 * (2 * u - 1) + 0.25 * (2 * v - 1)).astype(np.float32)[None],
                                              ["divergence"])
    worst = {}
    for weights in ({}, {"joy": 0.7, "anger": 0.5}):
        for name in ("joy", "anger"):
            node.inputs[name].default_value = weights.get(name, 0.0)
        for output, label in [("albedo", "Albedo"), ("geometric_haemoglobin", "Geometric Haemoglobin"),
                              ("geometric_albedo", "Geometric Albedo")]:
            emission_material(obj, label)
            got = render(scene, Path(args["scratch"]) / f"{output}_{len(weights)}.exr", frame=1)
            expected = rig.evaluate_output(output, weights, divergence=texel_divergence).array
            if expected.shape[0] == 1:
                got = got[:1]
            difference = float(np.abs(got - expected).max())
            worst[output] = max(worst.get(output, 0.0), difference)
            check(difference < 1e-4, f"{label} {weights}: differs from evaluate_output by {difference}")
    # Bake with albedo: frames 1, 2 of a keyed joy.
    for frame, joy in [(1, 0.0), (2, 1.0)]:
        node.inputs["joy"].default_value = joy
        node.inputs["joy"].keyframe_insert("default_value", frame=frame)
    node.inputs["anger"].default_value = 0.0
    out = Path(args["scratch"]) / "bake"
    result, error = run_op(bpy.ops.perfuse.bake, directory=str(out), use_scene_range=False, frame_start=1,
                           frame_end=2, albedo=True)
    check(result == {"FINISHED"}, error)
    for frame, joy in [(1, 0.0), (2, 1.0)]:
        got = perfuse.load(out / f"albedo.{frame:04d}.exr", ["R", "G", "B"]).array
        check(np.array_equal(got, rig.evaluate_output("albedo", {"joy": joy, "anger": 0.0}).array),
              f"baked albedo frame {frame} differs from evaluate_output")
    print("PASS albedo_rig: Cycles renders equal rig.evaluate_output (max |diff| " +
          ", ".join(f"{k} {v:.1e}" for k, v in worst.items()) + "); albedo bake equals it")


def undo_and_redo(args):
    """The import as an artist runs it (operators with an undo push), undone, then redone: the datablock
    counts, material, links and driver before and after. Returns (before, after) counts."""
    enable()
    bpy.ops.mesh.primitive_plane_add("EXEC_DEFAULT", True, size=2)
    obj = bpy.context.active_object
    obj.shape_key_add(name="Basis")
    obj.shape_key_add(name="joy", from_mix=False)
    bpy.ops.ed.undo_push(message="shape keys")
    before = counts()
    result = bpy.ops.import_scene.perfuse_rig("EXEC_DEFAULT", True, filepath=args["rig"])
    check(result == {"FINISHED"}, result)
    after = counts()
    check(after[0] == before[0] + 1 and after[2] == before[2] + 1, f"{before} -> {after}")
    bpy.ops.ed.undo()
    obj = bpy.data.objects["Plane"]
    check(counts() == before, f"undo left {counts()}, expected {before}")
    check(obj.active_material is None and not obj.perfuse.links, "undo left the material or links")
    bpy.ops.ed.redo()
    obj = bpy.data.objects["Plane"]
    check(counts() == after and obj.active_material is not None, f"redo gave {counts()}, expected {after}")
    check(obj.active_material.node_tree.animation_data.drivers[0].driver.expression == "key", "redo lost the driver")
    return before, after


def check_undo(args):
    """Undo restores everything the import built, redo brings it back. Blender's undo needs a window. The
    program runs windowed under xvfb-run, from a timer (once the window is up), and also draws the Perfuse
    panel once (a draw error prints a traceback, which the harness looks for). The bpy module has one
    window but no event loop and nothing to draw on: the steps run with that window in the context
    (temp_override), and the panel is not drawn."""
    import os
    import traceback

    if not bpy.app.binary_path:  # the bpy module
        window = bpy.context.window_manager.windows[0]
        with bpy.context.temp_override(window=window, screen=window.screen):
            before, after = undo_and_redo(args)
            drawable = bpy.ops.wm.redraw_timer.poll()
        check(not drawable, "the bpy module's window can draw now: draw the Perfuse panel here too")
        print(f"PASS undo: import undone ({after} -> {before}) and redone in the bpy module's window; the panel "
              f"was not drawn (the module's window cannot draw: wm.redraw_timer.poll() is False)")
        return

    def run():
        try:
            before, after = undo_and_redo(args)
            # Draw the Perfuse panel once (Properties editor, Object tab): a draw error prints a
            # traceback, which the harness looks for.
            drawn = 0
            for area in bpy.context.window.screen.areas:
                if area.type == "PROPERTIES":
                    area.spaces[0].context = "OBJECT"
                    area.tag_redraw()
                    drawn += 1
            check(drawn, "no Properties editor in the factory layout")
            bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
            print(f"PASS undo: import undone ({after} -> {before}) and redone; the Perfuse panel drawn", flush=True)
            os._exit(0)
        except Exception:
            traceback.print_exc()
            sys.stdout.flush()
            os._exit(1)

    bpy.app.timers.register(run, first_interval=0.2)


def registered():
    """What the add-on has registered, by kind (each a list of names; empty when nothing remains)."""
    perfuse_types = [name for name in dir(bpy.types) if name.startswith(("PERFUSE_", "Perfuse"))]
    operators = [f"perfuse.{name}" for name in dir(bpy.ops.perfuse)]
    operators += ["import_scene.perfuse_rig"] if "perfuse_rig" in dir(bpy.ops.import_scene) else []
    handlers = [f"{kind}: {handler.__name__}" for kind in dir(bpy.app.handlers) if not kind.startswith("_")
                for handler in (getattr(bpy.app.handlers, kind) if isinstance(getattr(bpy.app.handlers, kind), list)
                                else []) if getattr(handler, "__module__", "").startswith(ADDON)]
    properties = ["Object.perfuse"] if "perfuse" in bpy.types.Object.bl_rna.properties else []
    menu = bpy.types.TOPBAR_MT_file_import
    menus = [f"TOPBAR_MT_file_import: {f.__name__}" for f in getattr(menu.draw, "_draw_funcs", [])
             if getattr(f, "__module__", "").startswith(ADDON)]
    return {"types (operators, panels, property groups, preferences)": perfuse_types, "operators": operators,
            "handlers": handlers, "properties": properties, "menu entries": menus,
            "preferences": [ADDON] if ADDON in bpy.context.preferences.addons else []}


def check_uninstall(args):
    """Disable and remove the add-on as a user would (4.2+: extensions.package_uninstall; 3.x:
    preferences.addon_remove): no Perfuse operator, panel, property group, handler, menu entry or
    property remains registered, and its files are gone."""
    enable()
    bpy.context.view_layer.objects.active = plane()
    check(run_op(bpy.ops.perfuse.geometric, enable=True)[0] == {"FINISHED"}, "geometric mode did not start")
    before = registered()
    for kind in ("types (operators, panels, property groups, preferences)", "operators", "handlers", "menu entries",
                 "properties", "preferences"):
        check(before[kind], f"nothing registered of {kind} while enabled: the check would prove nothing ({before})")
    if EXTENSIONS:
        repo = next(r for r in bpy.context.preferences.extensions.repos if r.module == REPOSITORY)
        folder = Path(repo.directory) / "perfuse"
        result = bpy.ops.extensions.package_uninstall(repo_directory=repo.directory, pkg_id="perfuse")
    else:
        # What Preferences > Add-ons > Remove (preferences.addon_remove) does; the operator itself cannot
        # run headless in 3.x: after removing the files it redraws its area, and there is none (None.tag_redraw).
        import shutil

        folder = Path(bpy.utils.user_resource("SCRIPTS")) / "addons" / ADDON
        addon_utils.disable(ADDON, default_set=True)
        shutil.rmtree(folder)
        addon_utils.modules_refresh()
        result = {"FINISHED"}
    check(result == {"FINISHED"}, f"uninstall: {result}")
    after = registered()
    left = {kind: names for kind, names in after.items() if names}
    check(not left, f"still registered after uninstalling {ADDON}: {left}")
    check(not folder.exists(), f"{folder} is still there after uninstalling")
    # The data the add-on wrote stays in the file (a divergence attribute), as Blender keeps any add-on's data.
    print(f"PASS uninstall: {ADDON} disabled and removed; before: " +
          ", ".join(f"{len(names)} {kind}" for kind, names in before.items()) + "; after: nothing")


def main():
    argv = sys.argv[sys.argv.index("--") + 1:]
    name, args = argv[0], json.loads(Path(argv[1]).read_text())
    print(f"Blender {bpy.app.version_string}: check {name}", flush=True)
    globals()[f"check_{name}"](args)


main()
