"""Perfuse for Blender: the appearance rig as a shader node group, driven by shape keys or the wheel;
geometric mode; bake; capture import. A thin layer over the core's Python binding (perfuse) and its
host-neutral layer (perfuse.host); see docs/blender.md."""

bl_info = {
    "name": "Perfuse",
    "author": "Perfuse contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > Perfuse Rig; Properties > Object > Perfuse",
    "description": "Dynamic facial blood flow: appearance rig node group, driven weights, geometric mode, bake",
    "category": "Import-Export",
}

import atexit  # noqa: E402

import bpy  # noqa: E402
from bpy.props import BoolProperty, CollectionProperty, PointerProperty, StringProperty  # noqa: E402

from . import core, ops  # noqa: E402


class PerfusePreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    python_folder: StringProperty(
        name="Perfuse Python folder", subtype="DIR_PATH",
        description="A folder holding the perfuse package (a checkout's core/python); empty: the bundled copy",
        update=lambda self, context: core.reset())
    library_path: StringProperty(
        name="Library", subtype="FILE_PATH",
        description="The Perfuse library to load (empty: $PERFUSE_LIBRARY, then the bundled host runtime)",
        update=lambda self, context: core.reset())

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "python_folder")
        layout.prop(self, "library_path")
        ok, text = core.status()
        box = layout.box()
        for i, line in enumerate(text.splitlines()):
            box.label(text=line, icon=("CHECKMARK" if ok else "ERROR") if i == 0 else "BLANK1")


class PerfuseLink(bpy.types.PropertyGroup):
    expression: StringProperty(name="Expression")
    source: StringProperty(name="Shape key",
                           description="What drives this expression: a shape key, or a data path of the object "
                                       "such as [\"my_property\"] (empty: nothing)",
                           update=lambda self, context: setattr(self, "edited", True))
    edited: BoolProperty(default=False, description="Set by the artist: auto-match keeps it")


class PerfuseObjectSettings(bpy.types.PropertyGroup):
    links: CollectionProperty(type=PerfuseLink)
    geometric: BoolProperty(name="Geometric mode", default=False,
                            description="Write the per-vertex surface divergence every frame")


class PERFUSE_PT_object(bpy.types.Panel):
    bl_label = "Perfuse"
    bl_space_type, bl_region_type, bl_context = "PROPERTIES", "WINDOW", "object"

    def draw(self, context):
        layout, obj = self.layout, context.active_object
        ok, text = core.status()
        if not ok:
            for line in text.splitlines():
                layout.label(text=line, icon="ERROR")
            return
        layout.label(text=text.splitlines()[-1], icon="INFO")  # which path computes: native or numpy
        layout.operator(ops.PERFUSE_OT_import_rig.bl_idname, icon="IMPORT")
        if obj is None or obj.type != "MESH":
            layout.label(text="Select a mesh to drive a rig", icon="INFO")
            return
        material, node = ops.perfuse_group_node(obj)
        if node is None:
            layout.label(text="No Perfuse Skin material on this mesh", icon="INFO")
        else:
            layout.label(text=f"Rig: {node.node_tree.get('perfuse_rig', '?')}")
            box = layout.box()
            box.label(text="Weights")
            keys = obj.data.shape_keys
            for link in obj.perfuse.links:
                row = box.row()
                if keys is not None and not ops.is_property_path(link.source):
                    row.prop_search(link, "source", keys, "key_blocks", text=link.expression)
                else:
                    row.prop(link, "source", text=link.expression)
            unmatched = ops.unmatched_shape_keys(obj)
            if unmatched:
                box.label(text="Shape keys driving nothing: " + ", ".join(unmatched), icon="ERROR")
            row = box.row()
            row.operator(ops.PERFUSE_OT_auto_match.bl_idname)
            row.operator(ops.PERFUSE_OT_drive_weights.bl_idname).use_wheel = False
            box.operator(ops.PERFUSE_OT_drive_weights.bl_idname, text="Drive Weights + Wheel").use_wheel = True
            if ops.WHEEL_X in obj:
                row = box.row()
                row.prop(obj, f'["{ops.WHEEL_X}"]', text="Wheel x")
                row.prop(obj, f'["{ops.WHEEL_Y}"]', text="Wheel y")
            states = [name for name in node.node_tree.get("perfuse_states", []) if ops.state_property(name) in obj]
            if states:  # the rig's physiological states, keyable intensities 0..1
                box = layout.box()
                box.label(text="States")
                for name in states:
                    box.prop(obj, f'["{ops.state_property(name)}"]', text=name)
            box = layout.box()
            row = box.row()
            row.prop(obj.perfuse, "geometric")
            ms = ops._Geometric.last_ms.get(obj.name_full)
            if ms is not None:
                row.label(text=f"last update {ms:.1f} ms")
            layout.operator(ops.PERFUSE_OT_bake.bl_idname, icon="RENDER_ANIMATION")
        layout.operator(ops.PERFUSE_OT_import_capture.bl_idname, icon="IMAGE_DATA")
        if material is not None and "perfuse_capture" in material:
            layout.label(text="Capture: " + material["perfuse_capture"][:120])


CLASSES = (PerfusePreferences, PerfuseLink, PerfuseObjectSettings, PERFUSE_PT_object) + ops.CLASSES


def _handlers():
    return ((bpy.app.handlers.frame_change_post, ops.on_frame_change),
            (bpy.app.handlers.depsgraph_update_post, ops.on_depsgraph_update))


def _remove_handlers():
    for handlers, handler in _handlers():
        if handler in handlers:
            handlers.remove(handler)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Object.perfuse = PointerProperty(type=PerfuseObjectSettings)
    bpy.types.TOPBAR_MT_file_import.append(ops.menu_import)
    for handlers, handler in _handlers():
        handlers.append(handler)
    # Blender 4.5 as a Python module (PyPI's bpy) never exits while a Python function is left in
    # bpy.app.handlers (a deadlock in its exit; 5.0.1 and the program are not affected), and nothing
    # unregisters add-ons when a script ends: take the handlers out at interpreter exit.
    atexit.register(_remove_handlers)


def unregister():
    atexit.unregister(_remove_handlers)
    _remove_handlers()
    bpy.types.TOPBAR_MT_file_import.remove(ops.menu_import)
    del bpy.types.Object.perfuse
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
