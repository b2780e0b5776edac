"""The Houdini bake (perfuse_houdini.bake, the Bake button and `hython -m perfuse_houdini.bake`) against
the hou stand-in: per-frame OBJ out of the SOP's inputs, texel-space maps by the perfuse command. A
uniform scale s gives the analytic divergence 2 (s − 1) in every texel; with a β map the geometric
haemoglobin is the rig's neutral + β · divergence (docs/science.md §6); maps already there are not rewritten."""
import numpy as np
import pytest

import hou
import perfuse
import perfuse_houdini.bake as bake
from conftest import grid_mesh


def uv_geometry(points, sizes, corners, uv):
    polygons, start = [], 0
    for size in sizes:
        polygons.append(list(corners[start:start + size]))
        start += size
    geometry = hou.standin_geometry(points, polygons)
    geometry.standin_uv = [tuple(map(float, p)) for p in uv]
    return geometry


@pytest.fixture
def scene():
    points, sizes, corners = grid_mesh(9)
    uv = points[:, :2]
    frames = {1.0: uv_geometry(points * 1.1, sizes, corners, uv), 2.0: uv_geometry(points * 0.9, sizes, corners, uv)}
    deformed = hou.StandInSop("/obj/face/anim", frames=frames)
    rest = hou.StandInSop("/obj/face/rest", geometry=uv_geometry(points, sizes, corners, uv))
    sop = hou.StandInSop("/obj/face/perfuse_divergence1", {"attribute": "perfuse_divergence"}, [deformed, rest])
    hou.standin_register(sop)
    return sop


def finite(path):
    values = perfuse.load(str(path)).array[0]
    mask = np.isfinite(values)
    assert mask.mean() > 0.5, f"{path}: only {mask.mean():.0%} of the texels are covered"
    return values[mask], mask


def test_bake_writes_the_analytic_divergence_per_frame_and_skips_existing(scene, tmp_path):
    pattern = str(tmp_path / "maps" / "divergence.$F4.exr")
    written, skipped = bake.bake(scene.path(), [1, 2], pattern, size=16)
    assert [p.name for p in written] == ["divergence.0001.exr", "divergence.0002.exr"] and skipped == []
    for path, expected in zip(written, (0.2, -0.2)):
        values, _ = finite(path)
        np.testing.assert_allclose(values, expected, atol=1e-4)
    stamps = [p.stat().st_mtime_ns for p in written]
    written_again, skipped = bake.bake(scene.path(), [1, 2], pattern, size=16)
    assert written_again == [] and skipped == written and [p.stat().st_mtime_ns for p in written] == stamps


def test_bake_with_beta_writes_the_geometric_haemoglobin(scene, tmp_path, rig_folder):
    rig = perfuse.Rig.load(rig_folder)
    beta = tmp_path / "beta.exr"
    perfuse.Map.from_array(np.full((rig.height, rig.width), 0.5, dtype=np.float32), ["beta"]).save(str(beta))
    written, _ = bake.bake(scene.path(), [1], str(tmp_path / "divergence.$F4.exr"), rig=str(rig_folder),
                           beta=str(beta), geometric_pattern=str(tmp_path / "geometric.$F4.exr"))
    assert [p.name for p in written] == ["divergence.0001.exr", "geometric.0001.exr"]
    geometric = perfuse.load(str(written[1])).array[0]
    assert geometric.shape == (rig.height, rig.width)
    _, mask = finite(written[0])
    np.testing.assert_allclose(geometric[mask], rig.evaluate({}).array[0][mask] + 0.5 * 0.2, atol=1e-4)


def test_command_line_bake_and_its_errors(scene, tmp_path, capsys):
    out = str(tmp_path / "d.$F.exr")
    assert bake.main(["--node", scene.path(), "--frames", "2", "--out", out, "--size", "8"]) == 0
    assert (tmp_path / "d.2.exr").is_file() and "1 maps written" in capsys.readouterr().out
    assert bake.main(["--node", "/obj/nothing", "--frames", "1-2", "--out", out]) == 1
    assert "no node /obj/nothing" in capsys.readouterr().err
    # A frame whose topology differs from the rest: the core's message comes through, nothing is written.
    points, sizes, corners = grid_mesh(5)
    scene.input(0)._frames[3.0] = uv_geometry(points, sizes, corners, points[:, :2])
    assert bake.main(["--node", scene.path(), "--frames", "3", "--out", out, "--size", "8"]) == 1
    message = capsys.readouterr().err
    assert "frame 3" in message and "25" in message and "81" in message, message
    assert not (tmp_path / "d.3.exr").exists()
    with pytest.raises(SystemExit):
        bake.main(["--node", scene.path(), "--frames", "5-2", "--out", out])


def test_bake_uses_the_rigs_own_beta(scene, tmp_path, full_rig_folder):
    rig = perfuse.Rig.load(full_rig_folder)
    beta = perfuse.load(str(full_rig_folder.parent / "beta.exr")).array[0]
    written, _ = bake.bake(scene.path(), [1], str(tmp_path / "divergence.$F4.exr"), rig=str(full_rig_folder),
                           geometric_pattern=str(tmp_path / "geometric.$F4.exr"))
    assert [p.name for p in written] == ["divergence.0001.exr", "geometric.0001.exr"]
    _, mask = finite(written[0])
    geometric = perfuse.load(str(written[1])).array[0]
    np.testing.assert_allclose(geometric[mask], (rig.evaluate({}).array[0] + beta * 0.2)[mask], atol=1e-4)


def test_frames_and_patterns_are_the_sequence_layers(scene, tmp_path, capsys, monkeypatch):
    """--frames is the frame list of every Perfuse tool (x steps and comma lists too), and $F4, #### and
    %04d in --out name the same file (perfuse.sequence); Houdini's other variables are still expanded."""
    import argparse
    assert bake.parse_frames("1-10x2,20") == [1, 3, 5, 7, 9, 20]
    assert bake.parse_frames("-2-0") == [-2, -1, 0]
    with pytest.raises(argparse.ArgumentTypeError, match=r'--frames "5-2": "5-2" is an empty range'):
        bake.parse_frames("5-2")
    monkeypatch.setitem(hou.variables, "SHOT", str(tmp_path))
    for folder, pattern in (("a", "d.$F4.exr"), ("b", "d.####.exr"), ("c", "d.%04d.exr")):
        assert bake.main(["--node", scene.path(), "--frames", "1,2", "--out", f"$SHOT/{folder}/{pattern}",
                          "--size", "8"]) == 0
        assert sorted(p.name for p in (tmp_path / folder).iterdir()) == ["d.0001.exr", "d.0002.exr"], pattern
    assert "2 maps written" in capsys.readouterr().out
    # Several frames into one file: refused before anything is written, naming the option.
    assert bake.main(["--node", scene.path(), "--frames", "1-2", "--out", str(tmp_path / "one.exr")]) == 1
    assert "--out" in capsys.readouterr().err and not (tmp_path / "one.exr").exists()
