"""Import Perfuse Rig: the rig's host graph as a network of standard Maya shading nodes.

The graph is perfuse.host.host_graph(rig) (raw weight inputs, the normalisation of docs/science.md Eq 5.1 inside
the graph, named outputs; older rigs' graphs are rewritten to it) and perfuse.host.walk_graph calls
MayaGraphHost once per op, in order. One node per op (DESIGN "Hosts"):
  texture_fetch     file (colorSpace Raw, ignoreColorSpaceFileRules on, no pre-filter) fed by one shared
                    place2dTexture (the mesh UVs; wrap off); the value is outColorR, G, B or outAlpha for
                    the file's first to fourth stored channel (rig files hold e.g. "bias" and "scale")
  texture_fetch_2d  file with uCoord / vCoord driven by ops a and b; the value is outColor
  attribute_input   file reading the baked per-frame divergence (useFrameExtension on): Maya's renderers
                    read file nodes, not the per-vertex data of custom nodes
  weight_input      a keyable attribute w_<name> on the rig's control node (a `network` node); blend
                    shape weights or the wheel connect there (blendshape.py, perfuseWheel)
  add               plusMinusAverage (sum of input1D[0], input1D[1])
  multiply, divide  multiplyDivide (operation 1, 2) on input1X, input2X
  maximum, minimum  condition (Greater Than / Less Than) choosing between the two terms
  log               log (Maya 2024 math node) with base e
  constant          no node: the value is set on the input it feeds
Maya 2024's newer math nodes (sum, multiply, divide) are distance-typed in 2024 and unitless from 2025;
the classic render utilities are unitless in every version and translated by Arnold, so they are used
wherever one exists (log has none).

If any step fails, every node made so far is deleted and the error goes through MGlobal.displayError.
"""

import math
import os
import re

from maya import cmds

import perfuse
from perfuse import host

from .errors import fail, warn

CONTROL_TYPE = "network"


def safe_name(name):
    return re.sub(r"[^A-Za-z0-9_]", "_", name)


class RigNetwork:
    """What import_rig built: the control node, op index -> node (None for constants and weights), each
    op's value (("plug", "node.attr") or ("constant", x)), the named output plugs, every node made."""

    def __init__(self, rig, folder, control):
        self.rig, self.rig_folder, self.control = rig, folder, control
        self.graph = None
        self.op_nodes, self.values, self.outputs, self.weight_plugs = {}, [], {}, {}
        self.nodes = [control]


class MayaGraphHost(host.GraphHost):
    """Makes one Maya node per graph op; walk_graph calls exactly one method per op, in op order."""

    def __init__(self, network, prefix, divergence_sequence):
        self.network, self.prefix, self.divergence_sequence = network, prefix, divergence_sequence
        self.place2d = None
        self.channels = {}  # file path -> its channel names, in stored order

    # -- helpers
    def _record(self, value, node=None):
        self.network.op_nodes[len(self.network.values)] = node
        self.network.values.append(value)
        return value

    def _node(self, node_type, role, classification="asUtility"):
        index = len(self.network.values)
        name = cmds.shadingNode(node_type, name=f"{self.prefix}_{index:03d}_{role}", **{classification: True})
        self.network.nodes.append(name)
        return name

    @staticmethod
    def feed(value, destination):
        kind, payload = value
        if kind == "constant":
            cmds.setAttr(destination, float(payload))
        else:
            cmds.connectAttr(payload, destination, force=True)

    def _file(self, role, path):
        node = self._node("file", role, "asTexture")
        cmds.setAttr(f"{node}.fileTextureName", os.fspath(path), type="string")
        cmds.setAttr(f"{node}.colorSpace", "Raw", type="string")
        cmds.setAttr(f"{node}.ignoreColorSpaceFileRules", True)
        cmds.setAttr(f"{node}.filterType", 0)
        return node

    def _mesh_uv(self, node):
        if self.place2d is None:
            self.place2d = cmds.shadingNode("place2dTexture", asUtility=True, name=f"{self.prefix}_place2d")
            self.network.nodes.append(self.place2d)
            cmds.setAttr(f"{self.place2d}.wrapU", False)
            cmds.setAttr(f"{self.place2d}.wrapV", False)
        cmds.connectAttr(f"{self.place2d}.outUV", f"{node}.uvCoord")
        cmds.connectAttr(f"{self.place2d}.outUvFilterSize", f"{node}.uvFilterSize")

    def channel_output(self, path, channel):
        """The file node output carrying `channel` of the EXR at `path`: the file's channels in stored
        order are R, G, B, A (a one-channel file is luminance, so R)."""
        path = os.fspath(path)
        if path not in self.channels:
            self.channels[path] = list(perfuse.load(path).channel_names)
        names = self.channels[path]
        if channel not in names:
            raise ValueError(f"{path} has no channel {channel!r} (it has {', '.join(names)})")
        index = names.index(channel)
        if index > 3:
            raise ValueError(f"{path}: channel {channel!r} is the file's channel {index + 1}; a file node reads "
                             f"four (R, G, B, A)")
        return ("outColorR", "outColorG", "outColorB", "outAlpha")[index]

    # -- one method per op kind (perfuse.host.GraphHost)
    def texture(self, op, path):
        node = self._file(safe_name(op.get("texture", op["channel"])), path)
        self._mesh_uv(node)
        return self._record(("plug", f"{node}.{self.channel_output(path, op['channel'])}"), node)

    def texture_2d(self, op, path, u, v):
        node = self._file(safe_name(op.get("texture", "lut")), path)
        self.feed(u, f"{node}.uCoord")
        self.feed(v, f"{node}.vCoord")
        return self._record(("plug", f"{node}.outColor"), node)

    def attribute(self, name):
        node = self._file(safe_name(name), self.divergence_sequence or "")
        cmds.setAttr(f"{node}.useFrameExtension", True)
        self._mesh_uv(node)
        if not self.divergence_sequence:
            warn(f"{node} reads the per-frame divergence maps; set {node}.fileTextureName to the first frame "
                 f"of that sequence")
        return self._record(("plug", f"{node}.outColorR"), node)

    def weight(self, name):
        plug = self.network.weight_plugs.get(name)
        if plug is None:
            attribute = "w_" + safe_name(name)
            cmds.addAttr(self.network.control, longName=attribute, attributeType="double", defaultValue=0.0,
                         keyable=True)
            plug = self.network.weight_plugs[name] = f"{self.network.control}.{attribute}"
        return self._record(("plug", plug))

    def constant(self, value):
        return self._record(("constant", float(value)))

    def math(self, kind, a, b=None):
        if kind == "add":
            node = self._node("plusMinusAverage", "add")
            cmds.setAttr(f"{node}.operation", 1)  # Sum
            self.feed(a, f"{node}.input1D[0]")
            self.feed(b, f"{node}.input1D[1]")
            return self._record(("plug", f"{node}.output1D"), node)
        if kind in ("multiply", "divide"):
            node = self._node("multiplyDivide", kind)
            cmds.setAttr(f"{node}.operation", 1 if kind == "multiply" else 2)
            self.feed(a, f"{node}.input1X")
            self.feed(b, f"{node}.input2X")
            return self._record(("plug", f"{node}.outputX"), node)
        if kind in ("maximum", "minimum"):
            node = self._node("condition", kind)
            cmds.setAttr(f"{node}.operation", 2 if kind == "maximum" else 4)  # Greater Than / Less Than
            self.feed(a, f"{node}.firstTerm")
            self.feed(b, f"{node}.secondTerm")
            self.feed(a, f"{node}.colorIfTrueR")
            self.feed(b, f"{node}.colorIfFalseR")
            return self._record(("plug", f"{node}.outColorR"), node)
        if kind == "log":
            node = self._node("log", "log")
            cmds.setAttr(f"{node}.base", math.e)
            self.feed(a, f"{node}.input")
            return self._record(("plug", f"{node}.output"), node)
        raise ValueError(f"graph op {len(self.network.values)}: no Maya node for {kind!r}")


def load_rig(folder):
    try:
        return perfuse.Rig.load(folder)
    except (perfuse.PerfuseError, OSError) as error:
        fail(f"cannot load the rig {folder}: {error}")


def import_rig(folder, name="perfuse", divergence_sequence=None):
    """Builds the shading network of the rig folder `folder` (NAME.perfuse/). Returns a RigNetwork; on
    any failure deletes what it made, shows the error through MGlobal.displayError and raises
    PerfuseMayaError. divergence_sequence: the first file of the per-frame divergence maps, for rigs
    whose graph reads the per-vertex divergence (the geometric outputs)."""
    folder = os.path.abspath(os.fspath(folder))
    rig = load_rig(folder)
    try:
        graph = host.host_graph(rig)
        host.check_graph(graph)
    except (ValueError, KeyError) as error:
        fail(f"the rig {folder} has a graph hosts cannot build: {error}")
    cmds.undoInfo(openChunk=True, chunkName="Import Perfuse Rig")
    network = None
    try:
        control = cmds.createNode(CONTROL_TYPE, name=f"{name}_rig", skipSelect=True)
        network = RigNetwork(rig, folder, control)
        network.graph = graph
        cmds.addAttr(control, longName="rigFolder", dataType="string")
        cmds.setAttr(f"{control}.rigFolder", folder, type="string")
        for output, (kind, payload) in host.walk_graph(graph, folder, MayaGraphHost(network, name,
                                                                                    divergence_sequence)).items():
            if kind != "plug":
                raise ValueError(f"the graph output {output} is a constant, not a map")
            network.outputs[output] = payload
            cmds.addAttr(control, longName=f"out_{safe_name(output)}", dataType="string")
            cmds.setAttr(f"{control}.out_{safe_name(output)}", payload, type="string")
        return network
    except Exception as error:  # roll back: nothing half-built stays in the scene
        made = network.nodes if network is not None else []
        for node in reversed(made):
            if cmds.objExists(node):
                cmds.delete(node)
        fail(f"importing the rig {folder} failed, nothing was built: {error}")
    finally:
        cmds.undoInfo(closeChunk=True)
