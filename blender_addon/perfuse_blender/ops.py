"""The add-on's operators: import rig, drive weights (shape keys and the wheel), geometric mode, bake,
capture import. Every failure reaches the artist through self.report and leaves nothing half-built."""

import json
import time
from pathlib import Path

import bpy
import numpy
from bpy.props import BoolProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from . import core, nodes

WHEEL_X, WHEEL_Y = "perfuse_wheel_x", "perfuse_wheel_y"
DIVERGENCE = "perfuse_divergence"


class Failure(Exception):
    """A problem to report to the artist (the message says what and where)."""


def assign_material(obj, material, created):
    """Puts `material` in the object's active material slot (a new slot when it has none). The material
    it replaces gets a fake user when nothing else uses it, so saving the file does not drop the
    artist's material. Records in `created` how to put everything back if the operator fails later."""
    if not obj.material_slots:
        obj.data.materials.append(material)
        created.append(("restore", lambda: obj.data.materials.pop(index=len(obj.data.materials) - 1)))
        return
    slot = obj.material_slots[obj.active_material_index]
    previous = slot.material
    fake_user = previous.use_fake_user if previous is not None else False
    if previous is not None and previous.users == 1:
        previous.use_fake_user = True
    slot.material = material

    def restore():
        slot.material = previous
        if previous is not None:
            previous.use_fake_user = fake_user

    created.append(("restore", restore))


def _remove(created):
    """Undoes what a failed operator made, newest first: restores replaced materials, removes datablocks."""
    collections = {bpy.types.Image: bpy.data.images, bpy.types.Material: bpy.data.materials,
                   bpy.types.ShaderNodeTree: bpy.data.node_groups}
    for block in reversed(created):
        if isinstance(block, tuple) and block[0] == "restore":
            block[1]()
            continue
        for kind, collection in collections.items():
            if isinstance(block, kind):
                try:
                    collection.remove(block)
                except ReferenceError:
                    pass


def _cancelled(operator, error, undo=None):
    """An operator's end on `error`: undoes what it made (`undo`), reports the error and cancels. A Failure
    is the message a user should read; anything else (a bug, an unexpected input) is still a report naming
    the operator and the exception, never only a traceback."""
    if undo is not None:
        undo()
    if isinstance(error, Failure):
        operator.report({"ERROR"}, str(error))
    else:
        operator.report({"ERROR"}, f"Perfuse: {operator.bl_label} failed: {type(error).__name__}: {error}")
    return {"CANCELLED"}


def _load_core():
    try:
        return core.load()
    except core.CoreMissing as error:
        raise Failure(str(error)) from None


def rig_folder_of(path):
    path = Path(bpy.path.abspath(path))
    if path.name == "rig.json":
        path = path.parent
    return path


def check_mesh_target(obj, need_uv=True):
    if obj is None:
        raise Failure("no active object: select a mesh")
    if obj.type != "MESH":
        raise Failure(f"{obj.name} is a {obj.type.lower()}, not a mesh: select the face mesh")
    if need_uv and not obj.data.uv_layers:
        raise Failure(f"{obj.name} has no UV map: the rig's maps are in UV space; unwrap the mesh first")


def perfuse_group_node(obj):
    """(material, group node) of the first Perfuse Skin group node in the object's materials, or (None, None)."""
    if obj is None or not hasattr(obj, "material_slots"):
        return None, None
    for slot in obj.material_slots:
        material = slot.material
        if material is None or not nodes.uses_nodes(material):
            continue
        for node in material.node_tree.nodes:
            if node.type == "GROUP" and node.node_tree is not None and "perfuse_rig" in node.node_tree:
                return material, node
    return None, None


def make_material(obj, group, created):
    """A material: Perfuse Skin → Principled BSDF (Base Color ← Albedo when the rig has an albedo LUT)."""
    material = nodes.node_material(f"{group.name} {obj.name}")
    created.append(material)
    tree = material.node_tree
    bsdf = next(node for node in tree.nodes if node.type == "BSDF_PRINCIPLED")
    node = tree.nodes.new("ShaderNodeGroup")
    node.node_tree, node.name, node.label = group, nodes.GROUP_NAME, nodes.GROUP_NAME
    node.location = (bsdf.location.x - 300, bsdf.location.y)
    if "albedo" in group.get("perfuse_outputs", []):
        tree.links.new(node.outputs["Albedo"], bsdf.inputs["Base Color"])
    else:  # no albedo LUT in this rig: a labelled preview ramp of the haemoglobin, not a skin colour
        ramp = tree.nodes.new("ShaderNodeValToRGB")
        ramp.label = "haemoglobin preview (rig has no albedo LUT)"
        ramp.location = (bsdf.location.x - 300, bsdf.location.y - 300)
        ramp.color_ramp.elements[0].position, ramp.color_ramp.elements[0].color = 0.015, (0.8, 0.6, 0.5, 1)
        ramp.color_ramp.elements[1].position, ramp.color_ramp.elements[1].color = 0.07, (0.6, 0.05, 0.05, 1)
        tree.links.new(node.outputs["Haemoglobin"], ramp.inputs[0])
        tree.links.new(ramp.outputs[0], bsdf.inputs["Base Color"])
    assign_material(obj, material, created)
    return material, node


# ---------------------------------------------------------------------------------------------------------
# Driven weights

def shape_key_names(obj):
    keys = obj.data.shape_keys if obj and obj.type == "MESH" else None
    if keys is None:
        return []
    return [block.name for block in keys.key_blocks if block != keys.reference_key]


def auto_match(obj, expressions):
    """Fills obj.perfuse.links from the shape-key names (keeps entries the artist edited)."""
    from perfuse import host

    settings = obj.perfuse
    edited = {link.expression: link.source for link in settings.links if link.edited}
    mapping = {source: expression for expression, source in edited.items() if source}
    match = host.match_names(shape_key_names(obj), expressions, mapping=mapping)
    settings.links.clear()
    for expression in expressions:
        link = settings.links.add()
        link.expression = expression
        link.source = edited.get(expression, match.by_expression.get(expression, ""))
        link.edited = expression in edited
    return match


def is_property_path(source):
    """Whether a link's source is a data path of the object (a custom property ["name"], or e.g.
    location.x) rather than a shape-key name."""
    return source.startswith("[") or ("." in source and not source.rsplit(".", 1)[-1].isdigit())


def unmatched_shape_keys(obj):
    used = {link.source for link in obj.perfuse.links if link.source}
    return [name for name in shape_key_names(obj) if name not in used]


def _driver_variable(driver, name, id_type, target, data_path):
    variable = driver.variables.new()
    variable.name, variable.type = name, "SINGLE_PROP"
    variable.targets[0].id_type = id_type
    variable.targets[0].id = target
    variable.targets[0].data_path = data_path


def ensure_wheel_properties(obj):
    for name in (WHEEL_X, WHEEL_Y):
        value = obj.get(name, 0.0)
        obj[name] = float(value) if isinstance(value, (int, float)) else 0.0  # a float property, keyable
        try:
            obj.id_properties_ui(name).update(min=-1.0, max=1.0, soft_min=-1.0, soft_max=1.0,
                                              description="Perfuse wheel position (keyable)")
        except (AttributeError, TypeError):
            pass


def state_property(name):
    """The object's custom property that drives rig state `name` (0..1, keyable): perfuse_state_NAME."""
    return f"perfuse_state_{name}"


def drive_states(obj):
    """The Perfuse Skin's state inputs (exercise, alcohol, …) driven by the object's custom properties
    perfuse_state_NAME (made at 0 when missing; float 0..1, animatable). Returns the states driven."""
    material, node = perfuse_group_node(obj)
    if node is None:
        return []
    tree = material.node_tree
    driven = []
    for name in node.node_tree.get("perfuse_states", []):
        if node.inputs.get(name) is None:
            continue
        prop = state_property(name)
        value = obj.get(prop, 0.0)
        obj[prop] = float(value) if isinstance(value, (int, float)) else 0.0
        try:
            obj.id_properties_ui(prop).update(min=0.0, max=1.0, soft_min=0.0, soft_max=1.0,
                                              description=f"Perfuse state {name}: intensity 0..1 (keyable)")
        except (AttributeError, TypeError):
            pass
        path = f'nodes["{node.name}"].inputs["{name}"].default_value'
        tree.driver_remove(path)
        driver = tree.driver_add(path).driver
        driver.type = "SCRIPTED"
        _driver_variable(driver, "state", "OBJECT", obj, f'["{prop}"]')
        driver.expression = "state"
        _check_simple(driver, name)
        driven.append(name)
    return driven


def _check_simple(driver, what):
    if len(driver.expression) >= 255 or not driver.is_simple_expression:  # never: + - * / min max only
        raise Failure(f"the driver of {what} is not a simple expression (farms would need Python): "
                      f"{driver.expression}")


def drive_weights(obj, use_wheel):
    """Drivers (simple expressions, no Python) on the Perfuse Skin inputs of obj's material: each
    expression's input = its shape key's value (+ its wheel weight from the wheel position). Returns
    (driven expressions, wheel spokes)."""
    from perfuse import host

    material, node = perfuse_group_node(obj)
    if node is None:
        raise Failure(f"{obj.name} has no Perfuse Skin material: import a rig with the mesh selected first")
    spokes = []
    if use_wheel:
        manifest_folder = Path(node.node_tree["perfuse_rig"])
        perfuse = _load_core()
        spokes = host.wheel_spokes(perfuse.Rig.load(manifest_folder))
        if len(spokes) < 2:
            raise Failure(f"the rig {manifest_folder} has {len(spokes)} wheel spoke(s); the wheel needs two or more")
        ensure_wheel_properties(obj)
    # The wheel in two steps (a driver expression holds at most 256 characters): each sector's two
    # weights are driven custom properties perfuse_wheel_<i>_a / _b of the object (expressions in the
    # wheel position), and a spoke's input takes the larger of its two sectors' weights.
    sector_props = {}  # spoke → [custom property names]
    for i, sector in enumerate(host.wheel_sector_terms(spokes) if spokes else []):
        for role in ("a", "b"):
            prop = f"perfuse_wheel_{i}_{role}"
            obj[prop] = 0.0
            obj.driver_remove(f'["{prop}"]')
            driver = obj.driver_add(f'["{prop}"]').driver
            driver.type = "SCRIPTED"
            _driver_variable(driver, "x", "OBJECT", obj, f'["{WHEEL_X}"]')
            _driver_variable(driver, "y", "OBJECT", obj, f'["{WHEEL_Y}"]')
            driver.expression = sector["weight_" + role]
            _check_simple(driver, prop)
            sector_props.setdefault(sector[role], []).append(prop)
    keys = obj.data.shape_keys
    driven = []
    tree = material.node_tree
    for link in obj.perfuse.links:
        socket = node.inputs.get(link.expression)
        if socket is None:
            continue
        path = f'nodes["{node.name}"].inputs["{link.expression}"].default_value'
        tree.driver_remove(path)
        terms = []
        has_key = bool(link.source) and keys is not None and link.source in keys.key_blocks
        has_property = bool(link.source) and not has_key and is_property_path(link.source)
        if has_property:
            try:
                value = obj.path_resolve(link.source)
                float(value)
            except (ValueError, TypeError):
                raise Failure(f"{link.expression}: {obj.name} has no number at {link.source} (a shape key name, "
                              f"or a data path of the object such as [\"my_property\"])") from None
        if not (has_key or has_property) and link.expression not in sector_props:
            continue
        driver = tree.driver_add(path).driver
        driver.type = "SCRIPTED"
        if has_key:
            _driver_variable(driver, "key", "KEY", keys, f'key_blocks["{link.source}"].value')
            terms.append("key")
        elif has_property:
            _driver_variable(driver, "key", "OBJECT", obj, link.source)
            terms.append("key")
        if link.expression in sector_props:
            names = []
            for j, prop in enumerate(sector_props[link.expression]):
                _driver_variable(driver, f"w{j}", "OBJECT", obj, f'["{prop}"]')
                names.append(f"w{j}")
            terms.append(names[0] if len(names) == 1 else f"max({', '.join(names)})")
        driver.expression = " + ".join(terms)
        _check_simple(driver, link.expression)
        driven.append(link.expression)
    drive_states(obj)
    return driven, spokes


# ---------------------------------------------------------------------------------------------------------
# Import rig

class PERFUSE_OT_import_rig(bpy.types.Operator, ImportHelper):
    """Import a Perfuse appearance rig (NAME.perfuse folder) as the Perfuse Skin shader node group"""
    bl_idname = "import_scene.perfuse_rig"
    bl_label = "Import Perfuse Rig"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filename_ext = ".json"
    filter_glob: StringProperty(default="rig.json", options={"HIDDEN"})
    filepath: StringProperty(name="Rig", description="The rig folder (NAME.perfuse) or its rig.json",
                             subtype="FILE_PATH")
    assign_material: BoolProperty(name="Assign to the active mesh", default=True,
                                  description="Make a material with the node group on the active mesh")
    drive_shape_keys: BoolProperty(name="Drive from shape keys", default=True,
                                   description="Match shape keys to expressions and add drivers")

    def execute(self, context):
        created = []
        level = {"INFO"}
        try:
            perfuse = _load_core()
            folder = rig_folder_of(self.filepath)
            obj = context.active_object if self.assign_material else None
            if self.assign_material:
                check_mesh_target(obj)
            try:
                rig = perfuse.Rig.load(folder)
            except perfuse.PerfuseError as error:
                raise Failure(f"cannot import the rig: {error}") from None
            group, graph = nodes.find_group(rig, folder), None
            if group is None:
                group, graph = nodes.build_group(perfuse, rig, folder, created)
            else:
                from perfuse import host
                graph = host.host_graph(rig)
            message = f"Perfuse: imported {folder.name}: {len(rig.expressions)} expressions, outputs " + \
                ", ".join(sorted(graph["outputs"]))
            if "albedo" not in graph["outputs"]:
                message += " (no albedo LUT in this rig: the Albedo output is unconnected)"
            if obj is not None:
                make_material(obj, group, created)
                states = drive_states(obj)
                if states:
                    message += f"; states {', '.join(states)} on custom properties perfuse_state_*"
                if self.drive_shape_keys and shape_key_names(obj):
                    match = auto_match(obj, rig.expressions)
                    drive_weights(obj, use_wheel=False)
                    message += "; shape keys: " + match.report()
                    if match.unmatched_hosts:
                        level = {"WARNING"}
        except Exception as error:  # a Failure, or a bug or an unexpected file: a report, nothing half-built
            return _cancelled(self, error, lambda: _remove(created))
        self.report(level, message)
        return {"FINISHED"}


def menu_import(self, context):
    self.layout.operator(PERFUSE_OT_import_rig.bl_idname, text="Perfuse Rig (rig.json)")


class PERFUSE_OT_auto_match(bpy.types.Operator):
    """Match the active mesh's shape keys to the rig's expressions by name"""
    bl_idname = "perfuse.auto_match"
    bl_label = "Auto-match Shape Keys"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        obj = context.active_object
        try:
            _load_core()
            check_mesh_target(obj, need_uv=False)
            _, node = perfuse_group_node(obj)
            if node is None:
                raise Failure(f"{obj.name} has no Perfuse Skin material: import a rig first")
            match = auto_match(obj, list(node.node_tree["perfuse_expressions"]))
        except Exception as error:  # a Failure, or a bug or an unexpected input: a report
            return _cancelled(self, error)
        self.report({"WARNING"} if match.unmatched_hosts else {"INFO"}, "Perfuse: " + match.report())
        return {"FINISHED"}


class PERFUSE_OT_drive_weights(bpy.types.Operator):
    """Drive the Perfuse Skin weights from the matched shape keys and, optionally, the wheel position"""
    bl_idname = "perfuse.drive_weights"
    bl_label = "Drive Weights"
    bl_options = {"REGISTER", "UNDO"}

    use_wheel: BoolProperty(name="Wheel", default=False,
                            description="Add the wheel position (perfuse_wheel_x, perfuse_wheel_y) to the drivers")

    def execute(self, context):
        obj = context.active_object
        try:
            _load_core()
            check_mesh_target(obj, need_uv=False)
            if not obj.perfuse.links:
                _, node = perfuse_group_node(obj)
                if node is not None:
                    auto_match(obj, list(node.node_tree["perfuse_expressions"]))
            driven, spokes = drive_weights(obj, self.use_wheel)
        except Exception as error:  # a Failure, or a bug or an unexpected input: a report
            return _cancelled(self, error)
        unmatched = unmatched_shape_keys(obj)
        text = f"Perfuse: {len(driven)} weights driven ({', '.join(driven) or 'none'})"
        if spokes:
            text += f"; wheel of {len(spokes)} spokes on {WHEEL_X}, {WHEEL_Y}"
        if unmatched:
            text += "; shape keys driving nothing: " + ", ".join(unmatched)
        self.report({"WARNING"} if unmatched else {"INFO"}, text)
        return {"FINISHED"}


# ---------------------------------------------------------------------------------------------------------
# Geometric mode

class _Geometric:
    """Per-object divergence operators (built once from the rest mesh) and the last update's timing."""
    operators = {}
    last_ms = {}
    busy = False


def rest_positions(mesh):
    keys = mesh.shape_keys
    count = len(mesh.vertices)
    positions = numpy.empty(count * 3, numpy.float32)
    if keys is not None and keys.reference_key is not None:
        keys.reference_key.data.foreach_get("co", positions)
    else:
        mesh.vertices.foreach_get("co", positions)
    return positions.reshape(-1, 3)


def divergence_operator(perfuse, obj):
    """The object's divergence operator, rebuilt when its topology or its rest shape changed."""
    mesh = obj.data
    key = (obj.name_full, len(mesh.vertices), len(mesh.polygons), len(mesh.loops))
    rest = rest_positions(mesh)
    operator = _Geometric.operators.get(obj.name_full)
    if operator is None or operator[0] != key or not numpy.array_equal(operator[2], rest):
        sizes = numpy.empty(len(mesh.polygons), numpy.int32)
        mesh.polygons.foreach_get("loop_total", sizes)
        corners = numpy.empty(len(mesh.loops), numpy.int32)
        mesh.loops.foreach_get("vertex_index", corners)
        operator = (key, perfuse.Divergence(rest, sizes, corners), rest)
        _Geometric.operators[obj.name_full] = operator
    return operator[1]


def _divergence_attribute(mesh):
    """The mesh's float point attribute perfuse_divergence, made (or remade, when another type or domain
    has the name) if needed."""
    attribute = mesh.attributes.get(DIVERGENCE)
    if attribute is not None and (attribute.data_type != "FLOAT" or attribute.domain != "POINT"):
        mesh.attributes.remove(attribute)
        attribute = None
    return attribute if attribute is not None else mesh.attributes.new(DIVERGENCE, "FLOAT", "POINT")


def update_divergence(obj, depsgraph, force=False):
    """Evaluated (deformed) positions → the core's per-vertex divergence against the rest → the point
    attribute perfuse_divergence. Returns the milliseconds taken, or None when nothing changed.

    Where it writes depends on the depsgraph. The viewport's (and frame_set's): the original mesh, tagged,
    so the depsgraph's second pass after frame-change handlers copies it into the evaluated mesh, and the
    file keeps it. A render's (final renders, F12, `blender -f`, render.render(animation=True)): the
    evaluated mesh the renderer is about to read, untagged. Tagging the original there would make that
    second pass copy the mesh's shape keys afresh from the original datablock, whose values a render's
    animation never flushes back (only the viewport's does): the render would lose every animated shape
    key (measured: the mesh rendered at its rest shape). Writing the evaluated mesh also keeps a render
    running beside an unlocked interface off the artist's data."""
    perfuse = core.load()
    start = time.perf_counter()
    mesh = obj.data
    evaluated = obj.evaluated_get(depsgraph).data
    count = len(mesh.vertices)
    if len(evaluated.vertices) != count:
        raise Failure(f"{obj.name}: the evaluated mesh has {len(evaluated.vertices)} vertices, the rest {count}; "
                      f"geometric mode needs modifiers that keep the topology (put subdivision after it)")
    positions = numpy.empty(count * 3, numpy.float32)
    evaluated.vertices.foreach_get("co", positions)
    values = divergence_operator(perfuse, obj).per_vertex(positions.reshape(-1, 3))
    render = depsgraph.mode == "RENDER"
    attribute = _divergence_attribute(evaluated if render else mesh)
    if not force:
        old = numpy.empty(count, numpy.float32)
        attribute.data.foreach_get("value", old)
        if numpy.array_equal(old, values):
            return None
    attribute.data.foreach_set("value", values)
    if not render:
        mesh.update_tag()
    elapsed = (time.perf_counter() - start) * 1000
    _Geometric.last_ms[obj.name_full] = elapsed
    return elapsed


def _geometric_objects(scene):
    return [obj for obj in scene.objects if obj.type == "MESH" and obj.perfuse.geometric]


@bpy.app.handlers.persistent
def on_frame_change(scene, depsgraph=None):
    if _Geometric.busy or depsgraph is None:
        return
    _Geometric.busy = True
    try:
        for obj in _geometric_objects(scene):
            try:
                update_divergence(obj, depsgraph)
            except (Failure, core.CoreMissing) as error:
                print(f"Perfuse geometric mode: {error}")
    finally:
        _Geometric.busy = False


@bpy.app.handlers.persistent
def on_depsgraph_update(scene, depsgraph=None):
    """Viewport edits (a shape-key slider) without a frame change; writes only when values change, so
    the update it causes ends the loop."""
    if depsgraph is None or _Geometric.busy:
        return
    objects = _geometric_objects(scene)
    if not objects:
        return
    on_frame_change(scene, depsgraph)


class PERFUSE_OT_geometric(bpy.types.Operator):
    """Geometric mode: write the mesh's per-vertex surface divergence (against the rest shape) into the
    point attribute perfuse_divergence every frame, for the rig's geometric outputs"""
    bl_idname = "perfuse.geometric"
    bl_label = "Geometric Mode"
    bl_options = {"REGISTER", "UNDO"}

    enable: BoolProperty(name="Enable", default=True)

    def execute(self, context):
        obj = context.active_object
        try:
            _load_core()
            check_mesh_target(obj, need_uv=False)
            obj.perfuse.geometric = self.enable
            text = ""
            if self.enable:
                update_divergence(obj, context.evaluated_depsgraph_get(), force=True)
                text = f" ({len(obj.data.vertices)} vertices, {_Geometric.last_ms[obj.name_full]:.1f} ms per update)"
        except Exception as error:  # a Failure, or a bug or an unexpected input: a report, the mode left off

            def switch_off():
                if obj is not None and obj.type == "MESH":
                    obj.perfuse.geometric = False

            return _cancelled(self, error, switch_off)
        self.report({"INFO"}, f"Perfuse: geometric mode {'on' if self.enable else 'off'} for {obj.name}{text}")
        return {"FINISHED"}


# ---------------------------------------------------------------------------------------------------------
# Bake

def weights_from_node(node):
    return {socket.name: float(socket.default_value) for socket in node.inputs if socket.type == "VALUE"}


class PERFUSE_OT_bake(bpy.types.Operator):
    """Write the rig's haemoglobin (and albedo) for a frame range as EXR files through the core"""
    bl_idname = "perfuse.bake"
    bl_label = "Bake Perfuse Maps"
    bl_options = {"REGISTER"}

    directory: StringProperty(name="Folder", subtype="DIR_PATH", default="//perfuse_bake/")
    frame_start: IntProperty(name="Start", default=1)
    frame_end: IntProperty(name="End", default=1)
    use_scene_range: BoolProperty(name="Scene frame range", default=True)
    albedo: BoolProperty(name="Albedo", default=False, description="Also bake the albedo (needs an albedo LUT)")
    skip_existing: BoolProperty(name="Skip existing", default=True,
                                description="Leave files that exist (off: overwrite them)")

    def execute(self, context):
        from perfuse import host

        obj, scene = context.active_object, context.scene
        wm = context.window_manager
        try:
            perfuse = _load_core()
            _, node = perfuse_group_node(obj)
            if node is None:
                raise Failure(f"{obj.name if obj else 'nothing'} selected has no Perfuse Skin material")
            rig = perfuse.Rig.load(Path(node.node_tree["perfuse_rig"]))
            outputs = ["haemoglobin"]
            if self.albedo:
                if "albedo" not in node.node_tree.get("perfuse_outputs", []):
                    raise Failure("this rig has no albedo LUT: bake haemoglobin only, or rebuild the rig with one")
                outputs.append("albedo")
            start, end = (scene.frame_start, scene.frame_end) if self.use_scene_range else \
                (self.frame_start, self.frame_end)
            if end < start:
                raise Failure(f"frame range {start}-{end} is empty")
            folder = Path(bpy.path.abspath(self.directory))
            original = scene.frame_current

            def weights_at(frame):
                scene.frame_set(frame)  # drivers and keys are evaluated and flushed to the node's sockets
                return weights_from_node(node)

            wm.progress_begin(0, (end - start + 1) * len(outputs))
            try:
                report = host.bake_sequence(rig, range(start, end + 1), weights_at, folder, outputs,
                                            existing="skip" if self.skip_existing else "overwrite",
                                            progress=lambda done, total, path: wm.progress_update(done))
            finally:
                wm.progress_end()
                scene.frame_set(original)
        except Exception as error:  # a Failure, or a bug or an unexpected input: a report
            return _cancelled(self, error)
        self.report({"INFO"}, f"Perfuse: baked {len(report.written)} file(s), skipped {len(report.skipped)} "
                              f"existing, in {folder}")
        return {"FINISHED"}


# ---------------------------------------------------------------------------------------------------------
# Capture import

class PERFUSE_OT_import_capture(bpy.types.Operator):
    """Put captured melanin and haemoglobin maps (EXR) onto a material in one step"""
    bl_idname = "perfuse.import_capture"
    bl_label = "Import Capture Maps"
    bl_options = {"REGISTER", "UNDO"}

    melanin: StringProperty(name="Melanin", subtype="FILE_PATH")
    haemoglobin: StringProperty(name="Haemoglobin", subtype="FILE_PATH")

    def execute(self, context):
        created = []
        obj = context.active_object
        try:
            perfuse = _load_core()
            check_mesh_target(obj)
            maps = {}
            for quantity, path in (("melanin", self.melanin), ("haemoglobin", self.haemoglobin)):
                path = Path(bpy.path.abspath(path))
                try:
                    maps[quantity] = (path, perfuse.load_quantity(path, quantity))
                except perfuse.PerfuseError as error:
                    raise Failure(f"capture import: {quantity}: {error}") from None
            (_, m), (_, h) = maps["melanin"], maps["haemoglobin"]
            if (m.width, m.height) != (h.width, h.height):
                raise Failure(f"capture import: melanin is {m.width} x {m.height}, haemoglobin {h.width} x "
                              f"{h.height}; they must share the UV resolution")
            material = nodes.node_material(f"Perfuse Capture {obj.name}")
            created.append(material)
            tree = material.node_tree
            info = {}
            for row, (quantity, (path, image_map)) in enumerate(maps.items()):
                image = nodes.image_from_map(perfuse, path, [quantity], f"{path.stem} {quantity}", created,
                                             image_map=image_map)
                node = tree.nodes.new("ShaderNodeTexImage")
                node.image, node.interpolation, node.extension = image, "Linear", "EXTEND"
                node.name = node.label = quantity.capitalize()
                node.location = (-700, -300 * row)
                info[quantity] = {"file": str(path), "unit": image_map.unit, "color_space": image_map.color_space}
            calibration = Path(maps["haemoglobin"][0]).with_name("calibration.json")
            if calibration.is_file():
                try:
                    info["calibration"] = json.loads(calibration.read_text())
                except (OSError, ValueError) as error:
                    raise Failure(f"capture import: {calibration}: not readable JSON ({error})") from None
            material["perfuse_capture"] = json.dumps(info)
            assign_material(obj, material, created)
        except Exception as error:  # a Failure, or a bug or an unexpected file: a report, nothing half-built
            return _cancelled(self, error, lambda: _remove(created))
        self.report({"INFO"}, f"Perfuse: capture maps on {material.name}")
        return {"FINISHED"}


CLASSES = (PERFUSE_OT_import_rig, PERFUSE_OT_auto_match, PERFUSE_OT_drive_weights, PERFUSE_OT_geometric,
           PERFUSE_OT_bake, PERFUSE_OT_import_capture)
