"""Perfuse Maya plug-in (Python API 2.0): two dependency nodes over the perfuse binding.

perfuseDivergence  inMesh, restMesh (meshes) -> outDivergence (doubleArray, one value per vertex): the
                   core's per-vertex surface divergence of inMesh against restMesh (thesis §8). Connect
                   e.g. skinCluster/blendShape output -> inMesh and the rest shape's outMesh -> restMesh.
perfuseWheel       rigFolder (string), x, y (double, the wheel position in the unit disc) -> weight
                   (multi double, in rig expression order): the rig's wheel weights, to drive the
                   network's w_<expression> attributes.

Bad input (no rest mesh, topology mismatch, a missing rig) goes through MGlobal.displayError naming the
node, and the output is left empty rather than stale. Load with cmds.loadPlugin("perfuse_maya_plugin.py");
written to the Maya 2024 API reference and tested against a recorded stand-in, not yet run in Maya.
"""

import sys

from maya.api import OpenMaya as om

import perfuse
from perfuse_maya import menu
from perfuse_maya.divergence import DivergenceCache, TopologyMismatch, mesh_arrays

VENDOR = "Perfuse"
# Node ids from the range Autodesk leaves for local, unregistered use (0x00000–0x7FFFF): a studio that
# ships this must replace them with ids from its own registered block.
DIVERGENCE_ID = om.MTypeId(0x0007F0A1)
WHEEL_ID = om.MTypeId(0x0007F0A2)


def maya_useNewAPI():
    """Tells Maya this plug-in uses the Python API 2.0."""


def _typed(long_name, short_name, data_type, writable=True):
    fn = om.MFnTypedAttribute()
    attribute = fn.create(long_name, short_name, data_type)
    fn.storable = writable
    fn.writable = writable
    return attribute


def _node_name(node):
    try:
        return om.MFnDependencyNode(node.thisMObject()).name()
    except Exception:  # the stand-in and early compute calls have no name to give
        return type(node).TYPE_NAME


class PerfuseDivergence(om.MPxNode):
    TYPE_NAME = "perfuseDivergence"
    in_mesh = None
    rest_mesh = None
    out_divergence = None

    def __init__(self):
        om.MPxNode.__init__(self)
        self._cache = DivergenceCache()

    @staticmethod
    def creator():
        return PerfuseDivergence()

    @staticmethod
    def initialize():
        cls = PerfuseDivergence
        cls.in_mesh = _typed("inMesh", "im", om.MFnData.kMesh)
        cls.rest_mesh = _typed("restMesh", "rm", om.MFnData.kMesh)
        cls.out_divergence = _typed("outDivergence", "od", om.MFnData.kDoubleArray, writable=False)
        for attribute in (cls.in_mesh, cls.rest_mesh, cls.out_divergence):
            cls.addAttribute(attribute)
        cls.attributeAffects(cls.in_mesh, cls.out_divergence)
        cls.attributeAffects(cls.rest_mesh, cls.out_divergence)

    def compute(self, plug, data):
        if plug != PerfuseDivergence.out_divergence:
            return None
        values = []
        frame = data.inputValue(PerfuseDivergence.in_mesh).asMesh()
        rest = data.inputValue(PerfuseDivergence.rest_mesh).asMesh()
        name = _node_name(self)
        if frame.isNull() or rest.isNull():
            om.MGlobal.displayError(f"Perfuse: {name}: connect both inMesh and restMesh (a mesh each)")
        else:
            try:
                values = self._cache.per_vertex(mesh_arrays(rest), mesh_arrays(frame), f"{name}.inMesh")
            except (TopologyMismatch, perfuse.PerfuseError, ValueError) as error:
                om.MGlobal.displayError(f"Perfuse: {name}: {error}")
                values = []
        output = data.outputValue(PerfuseDivergence.out_divergence)
        output.setMObject(om.MFnDoubleArrayData().create(list(map(float, values))))
        output.setClean()
        return None


class PerfuseWheel(om.MPxNode):
    TYPE_NAME = "perfuseWheel"
    rig_folder = None
    x = None
    y = None
    neutral = None
    weight = None

    def __init__(self):
        om.MPxNode.__init__(self)
        self._folder, self._rig = None, None

    @staticmethod
    def creator():
        return PerfuseWheel()

    @staticmethod
    def initialize():
        cls = PerfuseWheel
        cls.rig_folder = _typed("rigFolder", "rf", om.MFnData.kString)
        numeric = om.MFnNumericAttribute()
        cls.x = numeric.create("wheelX", "wx", om.MFnNumericData.kDouble, 0.0)
        numeric.keyable = True
        cls.y = numeric.create("wheelY", "wy", om.MFnNumericData.kDouble, 0.0)
        numeric.keyable = True
        cls.neutral = numeric.create("neutral", "nw", om.MFnNumericData.kDouble, 1.0)
        numeric.writable = False
        numeric.storable = False
        cls.weight = numeric.create("weight", "w", om.MFnNumericData.kDouble, 0.0)
        numeric.writable = False
        numeric.storable = False
        numeric.array = True
        numeric.usesArrayDataBuilder = True
        for attribute in (cls.rig_folder, cls.x, cls.y, cls.neutral, cls.weight):
            cls.addAttribute(attribute)
        for source in (cls.rig_folder, cls.x, cls.y):
            cls.attributeAffects(source, cls.neutral)
            cls.attributeAffects(source, cls.weight)

    def weights(self, folder, x, y):
        """{"neutral": w0, expression: w, ...} from the rig at `folder` (loaded once per folder)."""
        if folder != self._folder:
            self._rig, self._folder = perfuse.Rig.load(folder), folder
        return self._rig.wheel_weights(x, y), self._rig.expressions

    def compute(self, plug, data):
        if plug != PerfuseWheel.weight and plug != PerfuseWheel.neutral:
            return None
        folder = data.inputValue(PerfuseWheel.rig_folder).asString()
        x = data.inputValue(PerfuseWheel.x).asDouble()
        y = data.inputValue(PerfuseWheel.y).asDouble()
        try:
            weights, expressions = self.weights(folder, x, y)
        except (perfuse.PerfuseError, OSError, ValueError) as error:
            om.MGlobal.displayError(f"Perfuse: {_node_name(self)}: {error}")
            weights, expressions = {"neutral": 1.0}, []
        data.outputValue(PerfuseWheel.neutral).setDouble(weights["neutral"])
        handle = data.outputArrayValue(PerfuseWheel.weight)
        builder = handle.builder()
        for index, name in enumerate(expressions):
            builder.addElement(index).setDouble(weights[name])
        handle.set(builder)
        handle.setAllClean()
        data.setClean(plug)
        return None


NODES = ((PerfuseDivergence, DIVERGENCE_ID), (PerfuseWheel, WHEEL_ID))


def initializePlugin(plugin_object):
    plugin = om.MFnPlugin(plugin_object, VENDOR, perfuse.version(), "Any")
    for node_class, type_id in NODES:
        try:
            plugin.registerNode(node_class.TYPE_NAME, type_id, node_class.creator, node_class.initialize,
                                om.MPxNode.kDependNode)
        except Exception:
            sys.stderr.write(f"Perfuse: failed to register the node {node_class.TYPE_NAME}\n")
            raise
    menu.install()  # the Perfuse menu, when Maya has a UI


def uninitializePlugin(plugin_object):
    menu.uninstall()
    plugin = om.MFnPlugin(plugin_object)
    for node_class, type_id in NODES:
        try:
            plugin.deregisterNode(type_id)
        except Exception:
            sys.stderr.write(f"Perfuse: failed to deregister the node {node_class.TYPE_NAME}\n")
            raise
