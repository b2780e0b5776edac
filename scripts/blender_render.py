"""Cycles renders of the bundled sample face through the Blender add-on, headless (run inside Blender):

    blender -b --factory-startup --python-exit-code 1 -P scripts/blender_render.py -- face ARGS.json
    blender -b --factory-startup --python-exit-code 1 -P scripts/blender_render.py -- poses ARGS.json

face   {"rig", "face", "emotions", "out", "size", "samples", "poses", "states", "performance"} (the main job): the ICT
       face (samples/face/, metres, z up) with its 41 ARKit shape keys and the six wheel emotions as shape
       keys (their ARKit combinations), simple eyes and a mouth cavity, skin with subsurface scattering, a
       three-point light. The rig is imported by the add-on, which drives its 47 expression inputs from
       the shape keys of the same names; the script checks that every shape key drives its expression and
       that the add-on's wheel drivers give the core's wheel weights. Renders OUT/pose_NAME.png for each
       pose ({name: {shape key: value}}), then the performance (a list of {shape key: value} per frame)
       keyed on frames 1…N: OUT/dynamic_####.png with the colour following the keys, OUT/static_####.png
       the same frames with the static neutral texture (the group's inputs undriven). OUT/made.json says
       what was checked and how long each view took.
poses  {"rig", "sample", "png", "size"} (blender_addon/make_screenshot.sh): the sample's face neutral, joy = 1
       and anger = 1 side by side in one PNG, the rig imported by the add-on.

The add-on must be installed (BLENDER_USER_SCRIPTS pointing at a folder with addons/perfuse_blender).
"""
import json
import sys
import time
from pathlib import Path

import addon_utils
import bmesh
import bpy
import mathutils
import numpy as np

CM = 0.01  # the FaceKit is in centimetres
EYE_CENTRES_CM = [(3.17, 3.48, 9.07), (-3.17, 3.48, 9.07)]  # the eye openings (samples/subject.py EYES)
EYEBALL_RADIUS_CM, EYEBALL_DEPTH_CM = 1.18, 0.95  # 24 mm eyeball, centre behind the lid opening
MOUTH_CAVITY_CM, MOUTH_CAVITY_RADIUS_CM = (0.0, -3.4, 7.6), 2.3
# Skin's diffuse mean free paths (Jensen et al. 2001, Blender's skin preset: 3.67, 1.37, 0.68 mm),
# halved: the captured albedo already holds the lateral bleeding the photos saw (docs/science.md §4, Rendering).
SKIN_RADIUS_M = (0.5 * 3.67e-3, 0.5 * 1.37e-3, 0.5 * 0.68e-3)
DENOISE_ITERATIONS, DENOISE_SPACE = 3, 4.0
EXTENSION = {"PNG": ".png", "OPEN_EXR_MULTILAYER": ".exr"}
CPU_SECONDS = []  # process CPU time of each render (all threads): the machine's load does not count


def blender_coordinates(positions_cm):
    """FaceKit (x, y up, z towards the viewer; cm) → Blender (x, −z, y; m): the face looks down −y."""
    p = np.asarray(positions_cm, float) * CM
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def face_object(face, emotions):
    """The face mesh with UVs, Basis, the 41 ARKit targets and the emotions as shape keys."""
    corners = [list(dict.fromkeys(p.tolist())) for p in face.polygon_vertices]
    uv_corners = [list(t[:len(c)]) for t, c in zip(face.polygon_uvs.tolist(), corners)]
    sizes = np.array([len(c) for c in corners], np.int32)
    mesh = bpy.data.meshes.new("ict_face")
    mesh.vertices.add(len(face.neutral))
    mesh.vertices.foreach_set("co", blender_coordinates(face.neutral).astype(np.float32).ravel())
    loops = np.concatenate([np.array(c, np.int32) for c in corners])
    mesh.loops.add(len(loops))
    mesh.loops.foreach_set("vertex_index", loops)
    mesh.polygons.add(len(sizes))
    mesh.polygons.foreach_set("loop_start", np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int32))
    mesh.polygons.foreach_set("loop_total", sizes)
    uv = mesh.uv_layers.new(name="UVMap")
    loop_uvs = face.sample_uvs[np.concatenate([np.array(t, np.int64) for t in uv_corners])]
    uv.data.foreach_set("uv", loop_uvs.astype(np.float32).ravel())
    mesh.update()
    mesh.validate()
    mesh.polygons.foreach_set("use_smooth", np.ones(len(sizes), bool))
    obj = bpy.data.objects.new("face", mesh)
    obj.pass_index = 1
    bpy.context.scene.collection.objects.link(obj)
    obj.shape_key_add(name="Basis")
    targets = {name: face.target(name) for name in face.target_names}
    targets.update({name: face.pose(recipe) for name, recipe in emotions.items()})
    for name, positions in targets.items():
        key = obj.shape_key_add(name=name, from_mix=False)
        key.data.foreach_set("co", blender_coordinates(positions).astype(np.float32).ravel())
    return obj


def eye_material():
    """Sclera, iris and pupil by the angle from the eye's forward axis (object space, −y), wet coat."""
    material = bpy.data.materials.new("eye")
    material.use_nodes = True
    tree = material.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    coordinates = tree.nodes.new("ShaderNodeTexCoord")
    normalise = tree.nodes.new("ShaderNodeVectorMath")
    normalise.operation = "NORMALIZE"
    forward = tree.nodes.new("ShaderNodeVectorMath")
    forward.operation = "DOT_PRODUCT"
    forward.inputs[1].default_value = (0, -1, 0)
    ramp = tree.nodes.new("ShaderNodeValToRGB")
    elements = ramp.color_ramp.elements
    stops = [(0.0, (0.72, 0.68, 0.64)), (0.84, (0.78, 0.74, 0.70)), (0.865, (0.05, 0.03, 0.02)),
             (0.90, (0.16, 0.09, 0.04)), (0.965, (0.24, 0.14, 0.06)), (0.975, (0.01, 0.01, 0.01)),
             (1.0, (0.0, 0.0, 0.0))]
    elements[0].position, elements[0].color = stops[0][0], (*stops[0][1], 1)
    elements[1].position, elements[1].color = stops[-1][0], (*stops[-1][1], 1)
    for position, colour in stops[1:-1]:
        element = elements.new(position)
        element.color = (*colour, 1)
    tree.links.new(coordinates.outputs["Object"], normalise.inputs[0])
    tree.links.new(normalise.outputs["Vector"], forward.inputs[0])
    tree.links.new(forward.outputs["Value"], ramp.inputs["Fac"])
    tree.links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.35
    bsdf.inputs["Clearcoat"].default_value = 1.0
    bsdf.inputs["Clearcoat Roughness"].default_value = 0.03
    return material


def sphere(name, centre_m, radius_m, material, pass_index):
    mesh = bpy.data.meshes.new(name)
    b = bmesh.new()
    bmesh.ops.create_uvsphere(b, u_segments=48, v_segments=24, radius=radius_m)
    b.to_mesh(mesh)
    b.free()
    mesh.polygons.foreach_set("use_smooth", np.ones(len(mesh.polygons), bool))
    obj = bpy.data.objects.new(name, mesh)
    obj.location, obj.pass_index = centre_m, pass_index
    obj.data.materials.append(material)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def eyes_and_mouth():
    eye = eye_material()
    for k, centre in enumerate(EYE_CENTRES_CM):
        behind = np.array(centre) - np.array([0, 0, EYEBALL_DEPTH_CM])
        sphere(f"eye_{'LR'[k]}", tuple(blender_coordinates(behind)), EYEBALL_RADIUS_CM * CM, eye, 2)
    cavity = bpy.data.materials.new("mouth cavity")
    cavity.use_nodes = True
    bsdf = cavity.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.05, 0.012, 0.01, 1)
    bsdf.inputs["Roughness"].default_value = 0.6
    sphere("mouth_cavity", tuple(blender_coordinates(MOUTH_CAVITY_CM)), MOUTH_CAVITY_RADIUS_CM * CM, cavity, 3)


def import_rig(obj, rig, subsurface_method="RANDOM_WALK"):
    """The add-on's Import Perfuse Rig on `obj` (it makes the material and the shape-key drivers); the
    material then gets skin's subsurface scattering, coloured by the same albedo."""
    for other in bpy.context.selected_objects:
        other.select_set(False)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    result = bpy.ops.import_scene.perfuse_rig(filepath=str(rig))
    if result != {"FINISHED"}:
        raise SystemExit(f"Import Perfuse Rig: {result}")
    material = obj.active_material
    tree = material.node_tree
    bsdf = next(n for n in tree.nodes if n.type == "BSDF_PRINCIPLED")
    group = next(n for n in tree.nodes if n.type == "GROUP")
    tree.links.new(group.outputs["Albedo"], bsdf.inputs["Subsurface Color"])
    bsdf.subsurface_method = subsurface_method
    bsdf.inputs["Subsurface"].default_value = 1.0
    bsdf.inputs["Subsurface Radius"].default_value = SKIN_RADIUS_M
    bsdf.inputs["Specular"].default_value = 0.35  # F0 = 0.028, skin's index of refraction 1.4
    bsdf.inputs["Roughness"].default_value = 0.42
    return material, group


def check_links(obj, group, expected):
    """Every shape key in `expected` drives the expression input of the same name (the add-on's match)."""
    links = {link.expression: link.source for link in obj.perfuse.links}
    wrong = [name for name in expected if links.get(name) != name]
    if wrong:
        raise SystemExit(f"the add-on did not link these shape keys to their expressions by name: {wrong} "
                         f"(links: {links})")
    drivers = {d.data_path for d in obj.active_material.node_tree.animation_data.drivers}
    undriven = [n for n in expected if f'nodes["{group.name}"].inputs["{n}"].default_value' not in drivers]
    if undriven:
        raise SystemExit(f"no driver on the Perfuse Skin inputs {undriven}")
    return {"by_name": len(expected), "inputs": len(group.inputs)}


def check_wheel(obj, group, rig_folder):
    """Adds the add-on's wheel (Drive Weights + Wheel) and compares its drivers with the core's
    wheel_weights at a few positions; leaves the wheel at the centre (weights 0)."""
    result = bpy.ops.perfuse.drive_weights(use_wheel=True)
    if result != {"FINISHED"}:
        raise SystemExit(f"Drive Weights + Wheel: {result}")
    perfuse = sys.modules["perfuse"]
    rig = perfuse.Rig.load(rig_folder)
    scene = bpy.context.scene
    worst = 0.0
    for x, y in ((0.9, 0.0), (0.3, 0.5), (-0.6, 0.2), (-0.2, -0.7), (0.5, -0.5)):
        obj["perfuse_wheel_x"], obj["perfuse_wheel_y"] = x, y
        obj.update_tag()  # a Python ID-property write does not tag the object (the UI's does)
        bpy.context.view_layer.update()
        core = rig.wheel_weights(x, y)
        for name, weight in core.items():  # every expression: the spokes' weights, 0 for the others
            if name != "neutral":
                worst = max(worst, abs(group.inputs[name].default_value - weight))
    obj["perfuse_wheel_x"], obj["perfuse_wheel_y"] = 0.0, 0.0
    obj.update_tag()
    bpy.context.view_layer.update()
    return worst


def aim(obj, location, target):
    obj.location = location
    direction = mathutils.Vector(target) - mathutils.Vector(location)
    obj.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()


def studio(size, samples, look=None):
    """Camera at a three-quarter view, key / fill / rim area lights, a dark grey world, Cycles on the CPU."""
    scene = bpy.context.scene
    target = (0.0, -0.08, 0.03)
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    camera.data.lens, camera.data.sensor_width = 100, 36
    aim(camera, (0.30, -0.90, 0.09), target)
    scene.camera = camera
    for name, location, energy, size_m, colour in (
            ("key", (0.55, -0.55, 0.40), 26.0, 0.35, (1.0, 0.96, 0.90)),
            ("fill", (-0.75, -0.45, 0.05), 9.0, 0.70, (0.92, 0.95, 1.0)),
            ("rim", (-0.35, 0.55, 0.45), 22.0, 0.30, (1.0, 1.0, 1.0))):
        light = bpy.data.objects.new(name, bpy.data.lights.new(name, "AREA"))
        scene.collection.objects.link(light)
        light.data.energy, light.data.size, light.data.color = energy, size_m, colour
        aim(light, location, target)
    world = bpy.data.worlds.new("studio")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.035, 0.035, 0.04, 1)
    scene.world = world
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device, cycles.samples, cycles.use_denoising = "CPU", samples, False
    cycles.use_adaptive_sampling = False
    cycles.max_bounces, cycles.diffuse_bounces, cycles.glossy_bounces = 3, 1, 1
    cycles.transmission_bounces = cycles.transparent_max_bounces = cycles.volume_bounces = 0
    cycles.caustics_reflective = cycles.caustics_refractive = False
    cycles.filter_width = 1.5
    cycles.sample_clamp_direct, cycles.sample_clamp_indirect = 4.0, 1.0  # no fireflies at a few samples
    cycles.seed = 21
    scene.render.resolution_x = scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.use_persistent_data = True  # keep the BVH, images and shaders between the renders
    look = {"view_transform": "Standard", "look": "None", "exposure": -0.5, **(look or {})}
    scene.view_settings.view_transform, scene.view_settings.look = look["view_transform"], look["look"]
    scene.view_settings.exposure = look["exposure"]
    scene.render.image_settings.file_format, scene.render.image_settings.color_depth = "PNG", "8"
    scene.render.image_settings.color_mode = "RGB"
    if look.get("denoise", "compositor") == "compositor":
        denoise_diffuse_light(scene)
    elif look["denoise"] == "passes":  # the caller filters them (scripts/render_denoise.py)
        store_light_passes(scene)


def store_light_passes(scene):
    """Multilayer EXR (half) with what scripts/render_denoise.py needs: Combined, the diffuse and glossy
    direct / indirect / colour passes, normal, depth and object index."""
    layer = scene.view_layers[0]
    layer.use_pass_diffuse_direct = layer.use_pass_diffuse_indirect = layer.use_pass_diffuse_color = True
    layer.use_pass_glossy_direct = layer.use_pass_glossy_indirect = layer.use_pass_glossy_color = True
    layer.use_pass_normal = layer.use_pass_z = layer.use_pass_object_index = True
    scene.use_nodes = False
    settings = scene.render.image_settings
    settings.file_format, settings.color_depth, settings.exr_codec = "OPEN_EXR_MULTILAYER", "16", "ZIP"


def denoise_diffuse_light(scene):
    """Debian's Blender has no OpenImageDenoise, so the compositor smooths what is noisy at a few samples
    per pixel: the diffuse light (direct + indirect, where Cycles puts subsurface scattering), by a
    bilateral filter guided by the surface normals, before it is multiplied by the diffuse colour again.
    Image = Combined + (smoothed − noisy diffuse light) × diffuse colour: the albedo's detail, the
    specular and the background stay as rendered."""
    layer = scene.view_layers[0]
    layer.use_pass_diffuse_direct = layer.use_pass_diffuse_indirect = layer.use_pass_diffuse_color = True
    layer.use_pass_glossy_direct = layer.use_pass_glossy_indirect = layer.use_pass_glossy_color = True
    layer.use_pass_normal = layer.use_pass_z = layer.use_pass_object_index = True
    scene.use_nodes = True
    scene.render.use_compositing = True
    tree = scene.node_tree
    for node in list(tree.nodes):
        tree.nodes.remove(node)
    passes = tree.nodes.new("CompositorNodeRLayers")
    composite = tree.nodes.new("CompositorNodeComposite")

    def mix(kind, a, b):
        node = tree.nodes.new("CompositorNodeMixRGB")
        node.blend_type, node.use_clamp = kind, False
        node.inputs["Fac"].default_value = 1.0
        tree.links.new(a, node.inputs[1])
        tree.links.new(b, node.inputs[2])
        return node.outputs["Image"]

    # What tells similar pixels apart: the normal's x and y, and the depth with the object index (so
    # that nothing is smoothed across a silhouette or from the eyes onto the skin).
    separate = tree.nodes.new("CompositorNodeSepRGBA")
    tree.links.new(passes.outputs["Normal"], separate.inputs["Image"])
    depth = tree.nodes.new("CompositorNodeMath")
    depth.operation = "MULTIPLY_ADD"  # 20 × depth (m) + 10 × object index
    tree.links.new(passes.outputs["Depth"], depth.inputs[0])
    depth.inputs[1].default_value = 20.0
    index = tree.nodes.new("CompositorNodeMath")
    index.operation = "MULTIPLY"
    tree.links.new(passes.outputs["IndexOB"], index.inputs[0])
    index.inputs[1].default_value = 10.0
    tree.links.new(index.outputs[0], depth.inputs[2])
    determinator = tree.nodes.new("CompositorNodeCombRGBA")
    tree.links.new(separate.outputs["R"], determinator.inputs["R"])
    tree.links.new(separate.outputs["G"], determinator.inputs["G"])
    tree.links.new(depth.outputs[0], determinator.inputs["B"])
    image = passes.outputs["Image"]
    for kind, iterations in (("Diff", DENOISE_ITERATIONS), ("Gloss", 1)):
        light = mix("ADD", passes.outputs[kind + "Dir"], passes.outputs[kind + "Ind"])
        smooth = tree.nodes.new("CompositorNodeBilateralblur")
        smooth.iterations, smooth.sigma_color, smooth.sigma_space = iterations, 0.12, DENOISE_SPACE
        tree.links.new(light, smooth.inputs["Image"])
        tree.links.new(determinator.outputs["Image"], smooth.inputs["Determinator"])
        change = mix("MULTIPLY", mix("SUBTRACT", smooth.outputs["Image"], light), passes.outputs[kind + "Col"])
        image = mix("ADD", image, change)
    tree.links.new(image, composite.inputs["Image"])


def set_keys(obj, values):
    for block in obj.data.shape_keys.key_blocks[1:]:
        block.value = float(values.get(block.name, 0.0))


def render_still(path, timings):
    scene = bpy.context.scene
    scene.render.filepath = str(path)
    start, cpu = time.monotonic(), time.process_time()
    bpy.ops.render.render(write_still=True)
    timings.append(time.monotonic() - start)
    CPU_SECONDS.append(time.process_time() - cpu)


def build_scene(face, emotions, rig, size, samples, options=None):
    options = options or {}
    for obj in list(bpy.data.objects):  # the factory scene's cube, camera and light
        bpy.data.objects.remove(obj)
    addon_utils.enable("perfuse_blender", default_set=True, handle_error=None)
    obj = face_object(face, emotions)
    eyes_and_mouth()
    material, group = import_rig(obj, rig, options.get("subsurface_method", "RANDOM_WALK"))
    studio(size, samples, options.get("look"))
    return obj, material, group


def load_face_module(folder):
    """The face through samples/ict_face.py (numpy only, so Blender's Python runs it)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "samples"))
    import ict_face
    return ict_face.load_face(folder)


def face_mode(args):
    face = load_face_module(args["face"])
    emotions = args["emotions"]
    obj, material, group = build_scene(face, emotions, args["rig"], args["size"], args["samples"], args)
    made = {"links": check_links(obj, group, face.target_names + list(emotions)),
            "wheel_max_difference": check_wheel(obj, group, args["rig"])}
    out = Path(args["out"])
    out.mkdir(parents=True, exist_ok=True)
    timings = []
    scene = bpy.context.scene
    for name, values in args["poses"].items():
        set_keys(obj, values)
        scene.frame_set(1)
        render_still(out / f"pose_{name}{EXTENSION[scene.render.image_settings.file_format]}", timings)
    # The rig's physiological states at the neutral pose, through the object's custom properties that
    # the add-on drives the group's state inputs from (perfuse_state_NAME).
    set_keys(obj, {})
    for name, intensities in args.get("states", {}).items():
        for state, value in intensities.items():
            obj[f"perfuse_state_{state}"] = float(value)
        obj.update_tag()  # a Python ID-property write does not tag the object (the UI's does)
        bpy.context.view_layer.update()
        scene.frame_set(1)
        render_still(out / f"state_{name}{EXTENSION[scene.render.image_settings.file_format]}", timings)
        for state in intensities:
            obj[f"perfuse_state_{state}"] = 0.0
        obj.update_tag()
        bpy.context.view_layer.update()
    # The performance: the shape keys keyed per frame; the add-on's drivers carry them to the colour.
    set_keys(obj, {})
    for frame, values in enumerate(args["performance"], start=1):
        for block in obj.data.shape_keys.key_blocks[1:]:
            block.value = float(values.get(block.name, 0.0))
            block.keyframe_insert("value", frame=frame)
    scene.frame_start, scene.frame_end = 1, len(args["performance"])
    for frame in range(1, len(args["performance"]) + 1):
        scene.frame_set(frame)
        render_still(out / f"dynamic_{frame:04d}{EXTENSION[scene.render.image_settings.file_format]}", timings)
    # The same frames with the static neutral texture: a copy of the material whose inputs nothing drives.
    static = material.copy()
    static.name = "skin (static neutral texture)"
    if static.node_tree.animation_data is not None:
        for driver in list(static.node_tree.animation_data.drivers):
            static.node_tree.animation_data.drivers.remove(driver)
    for socket in next(n for n in static.node_tree.nodes if n.type == "GROUP").inputs:
        if hasattr(socket, "default_value") and not socket.is_linked:
            socket.default_value = 0.0
    obj.material_slots[0].material = static
    for frame in range(1, len(args["performance"]) + 1):
        scene.frame_set(frame)
        render_still(out / f"static_{frame:04d}{EXTENSION[scene.render.image_settings.file_format]}", timings)
    made["views"] = len(timings)
    made["seconds_per_view"] = float(np.median(timings))
    made["seconds_all_views"] = float(sum(timings))
    made["cpu_seconds_per_view"] = float(np.median(CPU_SECONDS))
    (out / "made.json").write_text(json.dumps(made, indent=2) + "\n")
    print(f"rendered {len(timings)} views, median {np.median(timings):.1f} s")


def poses_mode(args):
    sample = Path(args["sample"])
    manifest = json.loads((sample / "sample.json").read_text())
    face = load_face_module(manifest["face"]["folder"])
    obj, _, _ = build_scene(face, manifest["emotions"], args["rig"], args["size"], 16)
    pixels = []
    for values in ({}, {"joy": 1.0}, {"anger": 1.0}):
        set_keys(obj, values)
        bpy.context.scene.frame_set(1)
        path = Path(args["png"]).with_suffix(f".{len(pixels)}.png")
        render_still(path, [])
        image = bpy.data.images.load(str(path))
        pixels.append(np.array(image.pixels[:]).reshape(image.size[1], image.size[0], 4))
        bpy.data.images.remove(image)
        path.unlink()
    strip = np.concatenate(pixels, axis=1)
    result = bpy.data.images.new("poses", strip.shape[1], strip.shape[0])
    result.pixels[:] = strip.ravel()
    result.filepath_raw, result.file_format = args["png"], "PNG"
    result.save()
    print(f"rendered {args['png']}")


def main():
    argv = sys.argv[sys.argv.index("--") + 1:]
    mode, args = argv[0], json.loads(Path(argv[1]).read_text())
    {"face": face_mode, "poses": poses_mode}[mode](args)


main()
