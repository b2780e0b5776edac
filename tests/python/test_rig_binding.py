"""The rig and divergence entries of the binding, as the hosts use them.

The rig is built by the `perfuse rig build` CLI (PERFUSE_CLI), a second path to the same core: the
binding's evaluation must agree with `perfuse rig eval`, and with the rig's defining properties.
"""
import math
import os
import subprocess

import numpy as np
import pytest

import perfuse

CLI = os.environ.get("PERFUSE_CLI", "build/bin/perfuse")


def smooth_field(rng, size, scale):
    y, x = np.mgrid[0:size, 0:size] / size
    return scale * (1 + 0.3 * np.sin(6 * x + rng.random()) * np.cos(5 * y + rng.random())) + \
        0.002 * rng.standard_normal((size, size))


@pytest.fixture(scope="module")
def rig_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rig")
    rng = np.random.default_rng(4)
    maps = {"neutral": smooth_field(rng, 48, 0.02), "melanin": smooth_field(rng, 48, 0.05),
            "joy": smooth_field(rng, 48, 0.03), "anger": smooth_field(rng, 48, 0.025),
            "fear": smooth_field(rng, 48, 0.015)}
    for name, values in maps.items():
        perfuse.Map.from_array(values.astype(np.float32), ["Y"]).save(folder / f"{name}.exr")
    rig = folder / "subject.perfuse"
    subprocess.run([CLI, "rig", "build", "--neutral", folder / "neutral.exr", "--melanin", folder / "melanin.exr",
                    "--expression", f"joy={folder / 'joy.exr'}", "--expression", f"anger={folder / 'anger.exr'}",
                    "--expression", f"fear={folder / 'fear.exr'}",
                    # Three spokes 120° apart: a wheel needs its neighbours under 180° apart.
                    "--angle", "joy=0", "--angle", "fear=120", "--angle", "anger=240",
                    "--radius", "4", "--out", rig], check=True, capture_output=True)
    return folder, rig, maps


def test_rig_loads_with_its_expressions_and_graph(rig_folder):
    _, path, _ = rig_folder
    with perfuse.Rig.load(path) as rig:
        assert (rig.width, rig.height) == (48, 48)
        assert sorted(rig.expressions) == ["anger", "fear", "joy"]
        ops = rig.graph["ops"]
        assert 0 <= rig.graph["output"] < len(ops)
        assert {op["op"] for op in ops} >= {"texture_fetch", "weight_input", "multiply", "add"}
        # Raw blend-shape weights, one per expression: the graph normalises them itself (Eq 5.1).
        assert {op["weight"] for op in ops if op["op"] == "weight_input"} == {"anger", "fear", "joy"}
        assert rig.graph["outputs"]["haemoglobin"] == rig.graph["output"]
        assert rig.outputs == ["haemoglobin", "melanin"]  # no LUT, no beta in this rig
        assert os.path.isfile(rig.file_path("rig.json"))


def test_neutral_alone_gives_back_the_neutral_map(rig_folder):
    _, path, maps = rig_folder
    rig = perfuse.Rig.load(path)
    h = rig.evaluate({})
    assert list(h.channel_names) == ["haemoglobin"]
    np.testing.assert_allclose(h.array[0], maps["neutral"].astype(np.float32), atol=1e-6)


def test_evaluation_agrees_with_the_cli(rig_folder, tmp_path):
    _, path, _ = rig_folder
    out = tmp_path / "h.exr"
    subprocess.run([CLI, "rig", "eval", path, "--weights", "joy=0.6,anger=0.4", "--out", out],
                   check=True, capture_output=True)
    cli = perfuse.load(out).array[0]
    ours = perfuse.Rig.load(path).evaluate({"joy": 0.6, "anger": 0.4}).array[0]
    np.testing.assert_allclose(ours, cli, rtol=0, atol=1e-7)


def test_graph_outputs_by_the_interpreter_agree_with_the_evaluator(rig_folder):
    _, path, maps = rig_folder
    rig = perfuse.Rig.load(path)
    for raw in ({"joy": 0.3}, {"joy": 0.9, "anger": 0.6}, {"fear": -0.2, "anger": 0.5}):
        graphed = rig.evaluate_output("haemoglobin", raw).array[0]
        evaluated = rig.evaluate(raw, clamp_negative=True).array[0]
        np.testing.assert_allclose(graphed, evaluated, rtol=0, atol=2e-7)
    np.testing.assert_array_equal(rig.evaluate_output("melanin", {}).array[0], maps["melanin"].astype(np.float32))
    with pytest.raises(perfuse.InvalidArgumentError, match="albedo"):
        rig.evaluate_output("albedo", {})
    with pytest.raises(perfuse.InvalidArgumentError, match="frown"):
        rig.evaluate_output("haemoglobin", {"frown": 1})


def test_albedo_output_agrees_with_the_albedo_verb(rig_folder, tmp_path):
    """A rig built with an albedo LUT: the graph's albedo equals `perfuse albedo` of the CPU blend."""
    folder, path, _ = rig_folder
    lut = tmp_path / "lut.exr"
    subprocess.run([CLI, "albedo", "--melanin", folder / "melanin.exr", "--haemoglobin", folder / "neutral.exr",
                    "--out", tmp_path / "unused.exr", "--lut-out", lut, "--grid", "32", "--space", "Linear Rec.709"],
                   check=True, capture_output=True)
    rig_path = tmp_path / "lut.perfuse"
    subprocess.run([CLI, "rig", "build", "--neutral", folder / "neutral.exr", "--melanin", folder / "melanin.exr",
                    "--expression", f"joy={folder / 'joy.exr'}", "--radius", "4", "--albedo-lut", lut,
                    "--out", rig_path], check=True, capture_output=True)
    rig = perfuse.Rig.load(rig_path)
    assert rig.outputs == ["albedo", "haemoglobin", "melanin"]
    assert rig.manifest["albedo_lut"]["working_space"] == "Linear Rec.709"
    rig.evaluate({"joy": 0.7}).save(tmp_path / "h.exr")
    subprocess.run([CLI, "albedo", "--melanin", folder / "melanin.exr", "--haemoglobin", tmp_path / "h.exr",
                    "--out", tmp_path / "albedo.exr", "--grid", "32", "--space", "Linear Rec.709"],
                   check=True, capture_output=True)
    expected = perfuse.load(tmp_path / "albedo.exr").array
    graphed = rig.evaluate_output("albedo", {"joy": 0.7})
    assert list(graphed.channel_names) == ["R", "G", "B"]
    np.testing.assert_allclose(graphed.array, expected, rtol=0, atol=2e-5)
    # The CLI's --output albedo is the same graph.
    subprocess.run([CLI, "rig", "eval", rig_path, "--weights", "joy=0.7", "--output", "albedo",
                    "--out", tmp_path / "cli_albedo.exr"], check=True, capture_output=True)
    np.testing.assert_allclose(perfuse.load(tmp_path / "cli_albedo.exr").array, graphed.array, atol=1e-7)


def test_wheel_weights_are_barycentric(rig_folder):
    _, path, _ = rig_folder
    rig = perfuse.Rig.load(path)
    centre = rig.wheel_weights(0, 0)
    assert centre["neutral"] == pytest.approx(1) and centre["joy"] == pytest.approx(0)
    joy_angle = math.radians(rig.manifest["expressions"][rig.expressions.index("joy")]["wheel_angle_degrees"])
    halfway = rig.wheel_weights(0.5 * math.cos(joy_angle), 0.5 * math.sin(joy_angle))
    assert halfway["joy"] == pytest.approx(0.5) and halfway["neutral"] == pytest.approx(0.5)
    assert halfway["fear"] == pytest.approx(0, abs=1e-12)
    assert sum(halfway.values()) == pytest.approx(1)


def test_rig_errors_name_the_problem(rig_folder, tmp_path):
    _, path, _ = rig_folder
    with pytest.raises(perfuse.MissingFileError):
        perfuse.Rig.load(tmp_path / "absent.perfuse")
    rig = perfuse.Rig.load(path)
    with pytest.raises(perfuse.PerfuseError, match="frown"):
        rig.evaluate({"frown": 1.0})
    with pytest.raises(perfuse.InvalidArgumentError):
        rig.evaluate({"joy": -0.5})
    assert rig.evaluate({"joy": -0.5}, clamp_negative=True).array[0].shape == (48, 48)


def grid_mesh(n):
    """An n x n quad grid in the z = 0 plane, as a host hands it over."""
    y, x = np.mgrid[0:n, 0:n]
    positions = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], axis=1).astype(np.float32) / (n - 1)
    faces = [(j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i) for j in range(n - 1) for i in range(n - 1)]
    return positions, np.full(len(faces), 4), np.array(faces).ravel()


def test_divergence_of_uniform_scale_and_rigid_motion():
    positions, sizes, corners = grid_mesh(12)
    divergence = perfuse.Divergence(positions, sizes, corners)
    # Analytic: a uniform scale s gives 2(s - 1) everywhere; a rotation plus translation gives 0.
    np.testing.assert_allclose(divergence.per_vertex(positions * 1.1), 0.2, atol=1e-5)
    angle = 0.7
    rotation = np.array([[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0], [0, 0, 1]])
    np.testing.assert_allclose(divergence.per_vertex(positions @ rotation.T + [3, -1, 2]), 0, atol=1e-5)
    # A stretch by eps along x alone gives eps.
    stretched = positions * [1.05, 1, 1]
    np.testing.assert_allclose(divergence.per_vertex(stretched), 0.05, atol=1e-5)


def test_divergence_errors():
    positions, sizes, corners = grid_mesh(4)
    with pytest.raises(ValueError, match="face_sizes"):
        perfuse.Divergence(positions, sizes, corners[:-1])
    divergence = perfuse.Divergence(positions, sizes, corners)
    with pytest.raises(perfuse.InvalidArgumentError):
        divergence.per_vertex(positions[:-1])


def test_states_multiply_the_haemoglobin_by_their_gain(rig_folder, tmp_path):
    """A rig with a state (a gain map: 2 on the left half, 1.25 on the right): at intensity w each texel's
    haemoglobin is the stateless one times 1 + w (G − 1) away from the halves' border (the closed form);
    host.evaluate_output splits a host's inputs into weights and states as the bake does."""
    from perfuse import host

    folder, _, _ = rig_folder
    gain = np.where(np.arange(48)[None, :] < 24, 2.0, 1.25) * np.ones((48, 1))
    perfuse.Map.from_array(gain.astype(np.float32), ["gain"]).save(tmp_path / "gain.exr")
    path = tmp_path / "states.perfuse"
    subprocess.run([CLI, "rig", "build", "--neutral", folder / "neutral.exr", "--melanin", folder / "melanin.exr",
                    "--expression", f"joy={folder / 'joy.exr'}", "--radius", "4", "--state",
                    f"exercise={tmp_path / 'gain.exr'}", "--out", path], check=True, capture_output=True)
    with perfuse.Rig.load(path) as rig:
        assert rig.states == ["exercise"] and rig.expressions == ["joy"]
        assert [op["state"] for op in rig.graph["ops"] if op["op"] == "state_input"] == ["exercise"]
        plain = rig.evaluate({"joy": 0.7}).array[0]
        for w in (0.25, 1.0):
            h = rig.evaluate({"joy": 0.7}, states={"exercise": w}).array[0]
            ratio = h / plain
            np.testing.assert_allclose(ratio[:, :16], 1 + w * 1.0, rtol=1e-6)
            np.testing.assert_allclose(ratio[:, 32:], 1 + w * 0.25, rtol=1e-6)
            via_host = host.evaluate_output(rig, "haemoglobin", {"joy": 0.7, "exercise": w}).array[0]
            np.testing.assert_array_equal(via_host, h)
        with pytest.raises(perfuse.PerfuseError, match="did you mean exercise"):
            rig.evaluate({}, states={"exercize": 0.5})
