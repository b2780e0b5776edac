"""Maya bakes against the stand-ins: the rig's outputs per frame from the animated blend-shape weights
(equal to rig.evaluate of the curves' values at each frame), and the texel-space divergence per frame
(the analytic 2 (s − 1) of a uniform scale s); existing files are left alone, cancelling stops."""
import numpy as np
import pytest

import perfuse
import perfuse_maya
from perfuse_maya import bake
from conftest import grid_mesh
from test_maya_network import make_blend_shape


def test_bake_outputs_follows_the_animated_weights(rig_folder, maya_scene, tmp_path):
    network = perfuse_maya.import_rig(rig_folder, name="face")
    blend = make_blend_shape(maya_scene, "faceBS", ["joy", "anger"])
    blend.curves = {"weight[0]": lambda t: 0.1 * t, "weight[1]": lambda t: 0.5}
    perfuse_maya.connect_blend_shape(network, "faceBS")
    outputs = ("haemoglobin", "melanin")
    report = bake.bake_outputs(network, [1, 2, 3], tmp_path / "maps", outputs=outputs)
    assert [p.name for p in report.written] == [f"{o}.{f:04d}.exr" for f in (1, 2, 3) for o in outputs]
    rig = perfuse.Rig.load(rig_folder)
    for frame in (1, 2, 3):
        baked = perfuse.load(str(tmp_path / "maps" / f"haemoglobin.{frame:04d}.exr")).array[0]
        np.testing.assert_allclose(baked, rig.evaluate({"joy": 0.1 * frame, "anger": 0.5}).array[0], atol=1e-7)
    np.testing.assert_array_equal(perfuse.load(str(tmp_path / "maps" / "melanin.0002.exr")).array,
                                  rig.evaluate_output("melanin", {}).array)
    assert maya_scene.progress[-1] == {"endProgress": True}
    again = bake.bake_outputs(network, [1, 2, 3], tmp_path / "maps", outputs=outputs)
    assert again.written == [] and len(again.skipped) == 6
    maya_scene.cancel_after = 1
    cancelled = bake.bake_outputs(network, [1, 2, 3], tmp_path / "other")
    assert cancelled.cancelled and len(cancelled.written) == 1
    with pytest.raises(perfuse_maya.PerfuseMayaError, match="albedo"):  # this rig has no LUT
        bake.bake_outputs(network, [1], tmp_path / "albedo", outputs=("albedo",))
    assert not list((tmp_path / "albedo").glob("*.exr"))


def mesh_node(scene, name, scale_at):
    points, sizes, corners = grid_mesh(7)
    node = scene.create("mesh", name)
    node.user_mesh = lambda t: {"points": points * scale_at(t), "counts": sizes, "vertices": corners,
                                "us": points[:, 0], "vs": points[:, 1], "uv_counts": sizes, "uv_ids": corners}
    return node


def test_bake_divergence_writes_the_analytic_divergence_per_frame(maya_scene, tmp_path):
    mesh_node(maya_scene, "faceShape", lambda t: 1 + 0.1 * (t - 1))
    mesh_node(maya_scene, "restShape", lambda t: 1.0)
    maya_scene.time = 7.0
    written, skipped = bake.bake_divergence("faceShape", "restShape", [2, 3], str(tmp_path / "div.####.exr"),
                                            size=12)
    assert [p.name for p in written] == ["div.0002.exr", "div.0003.exr"] and skipped == []
    for path, expected in zip(written, (0.2, 0.4)):
        values = perfuse.load(str(path)).array[0]
        covered = values[np.isfinite(values)]
        assert covered.size > 0.5 * values.size
        np.testing.assert_allclose(covered, expected, atol=1e-4)
    assert maya_scene.time == 7.0  # the scene's time is put back
    again = bake.bake_divergence("faceShape", "restShape", [2], str(tmp_path / "div.####.exr"))
    assert again == ([], [written[0]])


def test_bake_divergence_errors(maya_scene, tmp_path):
    mesh_node(maya_scene, "restShape", lambda t: 1.0)
    maya_scene.create("network", "notAMesh")
    with pytest.raises(perfuse_maya.PerfuseMayaError, match="notAMesh"):
        bake.bake_divergence("notAMesh", "restShape", [1], str(tmp_path / "d.%d.exr"))
    points, sizes, corners = grid_mesh(5)
    small = maya_scene.create("mesh", "smallShape")
    small.user_mesh = lambda t: {"points": points, "counts": sizes, "vertices": corners, "us": points[:, 0],
                                 "vs": points[:, 1], "uv_counts": sizes, "uv_ids": corners}
    with pytest.raises(perfuse_maya.PerfuseMayaError, match="frame 1"):
        bake.bake_divergence("smallShape", "restShape", [1], str(tmp_path / "d.%d.exr"))
    assert not list(tmp_path.glob("d.*")) and maya_scene.messages[-1][0] == "error"
    # The pattern is the sequence layer's (perfuse.sequence): a Python format field is no frame token, and a
    # token Perfuse does not read is named, before anything is written.
    mesh_node(maya_scene, "faceShape", lambda t: 1.0)
    with pytest.raises(perfuse_maya.PerfuseMayaError, match="no frame token"):
        bake.bake_divergence("faceShape", "restShape", [1, 2], str(tmp_path / "d.{frame:04d}.exr"))
    with pytest.raises(perfuse_maya.PerfuseMayaError, match=r'"%4d" is not a frame token'):
        bake.bake_divergence("faceShape", "restShape", [1, 2], str(tmp_path / "d.%4d.exr"))
    assert not list(tmp_path.glob("d.*"))


def test_bake_divergence_reads_every_spelling_of_the_frame(maya_scene, tmp_path):
    """####, %04d and $F4 name the same files (the core's one meaning each), %d the frame as it is."""
    mesh_node(maya_scene, "faceShape", lambda t: 1 + 0.1 * (t - 1))
    mesh_node(maya_scene, "restShape", lambda t: 1.0)
    for folder, pattern in (("a", "div.####.exr"), ("b", "div.%04d.exr"), ("c", "div.$F4.exr"), ("d", "div.%d.exr")):
        (tmp_path / folder).mkdir()
        written, _ = bake.bake_divergence("faceShape", "restShape", [9, 10], str(tmp_path / folder / pattern), size=8)
        expected = ["div.9.exr", "div.10.exr"] if folder == "d" else ["div.0009.exr", "div.0010.exr"]
        assert [p.name for p in written] == expected, pattern
