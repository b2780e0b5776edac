"""The rig's host graph as a Blender shader node group ("Perfuse Skin"), built by perfuse.host.walk_graph.

Each op becomes one node: texture_fetch → Image Texture (Linear, Extend, Non-Color) + Separate Color
(red); texture_fetch_2d → Combine XYZ (u, v, 0) → Image Texture; weight_input → a group input named after
the expression; state_input → a group input named after the state (0..1; the add-on drives it from the
object's custom property perfuse_state_NAME, animatable); attribute_input → Attribute (Geometry); constant → Value; add / multiply / divide /
maximum / minimum / log → Math. The group's outputs: Haemoglobin, Melanin, Albedo (and Geometric
Haemoglobin / Geometric Albedo when the rig has β). Everything evaluates in the renderer (Cycles and
EEVEE): no per-frame Python for the blend.

Images are made from the rig's EXR channels through the core (a rig file's channel is named e.g. "bias",
which Blender's own EXR reader would not map) and packed into the .blend, so a farm needs no rig folder.
"""

import json

import bpy
import numpy

GROUP_NAME = "Perfuse Skin"
OUTPUTS = [("haemoglobin", "Haemoglobin", "NodeSocketFloat"), ("melanin", "Melanin", "NodeSocketFloat"),
           ("albedo", "Albedo", "NodeSocketColor"),
           ("geometric_haemoglobin", "Geometric Haemoglobin", "NodeSocketFloat"),
           ("geometric_albedo", "Geometric Albedo", "NodeSocketColor")]
REQUIRED_OUTPUTS = ("haemoglobin", "melanin", "albedo")
MATH = {"add": "ADD", "multiply": "MULTIPLY", "divide": "DIVIDE", "maximum": "MAXIMUM", "minimum": "MINIMUM",
        "log": "LOGARITHM"}


def node_material(name):
    """A new material with a node tree (Principled BSDF → Material Output). Blender 5.0 always gives a
    material nodes and deprecates Material.use_nodes (removed in 6.0); before 5.0 use_nodes makes them."""
    material = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        material.use_nodes = True
    return material


def uses_nodes(material):
    """Whether the material renders with its node tree (always, from Blender 5.0)."""
    if bpy.app.version >= (5, 0, 0):
        return material.node_tree is not None
    return material.use_nodes


def _new_socket(tree, in_out, name, socket_type):
    if hasattr(tree, "interface"):  # Blender 4.0+
        return tree.interface.new_socket(name, in_out=in_out, socket_type=socket_type)
    sockets = tree.inputs if in_out == "INPUT" else tree.outputs
    return sockets.new(socket_type, name)


def group_inputs(tree):
    if hasattr(tree, "interface"):
        return [item for item in tree.interface.items_tree if getattr(item, "in_out", None) == "INPUT"]
    return list(tree.inputs)


def image_from_map(perfuse, path, channels, name, created, image_map=None):
    """A float Blender image holding `channels` of the EXR at `path` (1 → R = G = B), Non-Color, packed.
    image_map: the Map already loaded (then path and channels only label the image)."""
    if image_map is None:
        image_map = perfuse.load(path, list(channels))
    values = numpy.asarray(image_map.array, dtype=numpy.float32)
    count, height, width = values.shape
    rgba = numpy.ones((height, width, 4), numpy.float32)
    for c in range(3):
        rgba[:, :, c] = values[min(c, count - 1)]
    image = bpy.data.images.new(name, width=width, height=height, alpha=False, float_buffer=True)
    created.append(image)
    image.colorspace_settings.name = "Non-Color"
    image.pixels.foreach_set(rgba[::-1].ravel())  # the core's row 0 is the top, Blender's the bottom
    image.file_format = "OPEN_EXR"
    image.pack()
    image["perfuse_source"] = f"{path}:{','.join(channels)}"
    return image


class BlenderGraphHost:
    """perfuse.host.GraphHost for a shader node tree (methods return output sockets)."""

    def __init__(self, perfuse, tree, subject, created):
        self.perfuse, self.tree, self.subject, self.created = perfuse, tree, subject, created
        self.nodes, self.links = tree.nodes, tree.links
        self.column = 0
        self.images = {}
        self.weights = {}
        self.inputs_node = self._node("NodeGroupInput", -600, 0)
        self.uv = self._node("ShaderNodeTexCoord", -600, -400).outputs["UV"]

    def _node(self, kind, x=None, y=None):
        node = self.nodes.new(kind)
        if x is None:
            self.column += 1
            x, y = self.column // 8 * 220, -(self.column % 8) * 160
        node.location = (x, y)
        return node

    def _image(self, path, channels):
        key = (str(path), tuple(channels))
        if key not in self.images:
            name = f"{self.subject} {path.stem}" + ("" if len(channels) > 1 else f" {channels[0]}")
            self.images[key] = image_from_map(self.perfuse, path, channels, name, self.created)
        return self.images[key]

    def _texture(self, image, label):
        node = self._node("ShaderNodeTexImage")
        node.image, node.interpolation, node.extension, node.label = image, "Linear", "EXTEND", label
        return node

    def texture(self, op, path):
        node = self._texture(self._image(path, [op["channel"]]), op.get("texture", path.stem))
        self.links.new(self.uv, node.inputs["Vector"])
        separate = self._node("ShaderNodeSeparateColor" if hasattr(bpy.types, "ShaderNodeSeparateColor")
                              else "ShaderNodeSeparateRGB")
        self.links.new(node.outputs["Color"], separate.inputs[0])
        return separate.outputs[0]

    def texture_2d(self, op, path, u, v):
        node = self._texture(self._image(path, op["channels"]), op.get("texture", path.stem))
        combine = self._node("ShaderNodeCombineXYZ")
        self.links.new(u, combine.inputs[0])
        self.links.new(v, combine.inputs[1])
        self.links.new(combine.outputs[0], node.inputs["Vector"])
        return node.outputs["Color"]

    def _float_input(self, name, maximum):
        if name not in self.weights:
            socket = _new_socket(self.tree, "INPUT", name, "NodeSocketFloat")
            socket.default_value = 0.0
            socket.min_value, socket.max_value = 0.0, maximum
            self.weights[name] = self.inputs_node.outputs[name]
        return self.weights[name]

    def weight(self, name):
        return self._float_input(name, 10.0)  # a shape-key value (Eq 5.1 normalises sums above 1)

    def state(self, name):
        return self._float_input(name, 1.0)  # a state's intensity, 0 … 1

    def attribute(self, name):
        node = self._node("ShaderNodeAttribute")
        node.attribute_type, node.attribute_name = "GEOMETRY", name
        return node.outputs["Fac"]

    def constant(self, value):
        node = self._node("ShaderNodeValue")
        node.outputs[0].default_value = value
        node.label = repr(value)
        return node.outputs[0]

    def math(self, kind, a, b=None):
        node = self._node("ShaderNodeMath")
        node.operation, node.use_clamp = MATH[kind], False
        self.links.new(a, node.inputs[0])
        if kind == "log":
            node.inputs[1].default_value = 2.718281828459045
        else:
            self.links.new(b, node.inputs[1])
        return node.outputs[0]


def _rig_stamp(rig):
    """What identifies a rig's content: its manifest (which names every file) as text."""
    return json.dumps(rig.manifest, sort_keys=True)


def find_group(rig, folder):
    """An existing Perfuse Skin group built from this rig folder with this same manifest, or None (then a
    second import, e.g. for another mesh, shares the group and its images)."""
    stamp = _rig_stamp(rig)
    for group in bpy.data.node_groups:
        if group.get("perfuse_rig") == str(folder) and group.get("perfuse_stamp") == stamp:
            return group
    return None


def build_group(perfuse, rig, folder, created, graph=None):
    """Builds the node group of `rig` (a perfuse.Rig); returns (group, graph). Every datablock made is
    appended to `created` (so a caller can remove them all if a later step fails). graph: another host
    graph to build (default: host.host_graph(rig))."""
    from perfuse import host

    graph = host.host_graph(rig) if graph is None else graph
    group = bpy.data.node_groups.new(GROUP_NAME, "ShaderNodeTree")
    created.append(group)
    builder = BlenderGraphHost(perfuse, group, rig.manifest.get("subject") or folder.stem, created)
    # The inputs first, in rig order, so the node shows them in the order of the rig's expressions.
    for name in host.graph_weights(graph):
        builder.weight(name)
    for name in host.graph_states(graph):  # then the states (exercise, alcohol, …)
        builder.state(name)
    results = host.walk_graph(graph, folder, builder)
    out = builder._node("NodeGroupOutput", (builder.column // 8 + 2) * 220, 0)
    for key, label, socket_type in OUTPUTS:
        if key in results or key in REQUIRED_OUTPUTS:
            _new_socket(group, "OUTPUT", label, socket_type)
        if key in results:
            group.links.new(results[key], out.inputs[label])
    group["perfuse_rig"] = str(folder)
    group["perfuse_stamp"] = _rig_stamp(rig) if graph is None or graph == host.host_graph(rig) else ""
    group["perfuse_subject"] = rig.manifest.get("subject", "")
    group["perfuse_expressions"] = list(rig.expressions)
    group["perfuse_states"] = host.graph_states(graph)
    group["perfuse_outputs"] = sorted(results)
    return group, graph
