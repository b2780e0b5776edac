"""The perfuse binding inside headless Blender (its embedded Python, Debian's numpy).

    PERFUSE_LIBRARY=build/lib/libperfuse.so \
        blender -b --factory-startup --python-exit-code 1 -P tests/blender/test_binding_blender.py

Any failure raises, so Blender exits 1; success prints one PASS line.
"""

import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "core" / "python"))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import perfuse  # noqa: E402

# IEC 61966-2-1:1999: linear sRGB red (1, 0, 0) in CIE XYZ (D65), the matrix's first column.
IEC_RED_XYZ = (0.4124, 0.2126, 0.0193)


def check(condition, message):
    if not condition:
        raise AssertionError(message)


def check_version():
    version = perfuse.version()
    check(version.startswith("%d.%d.%d" % perfuse.version_info()),
          f"version {version!r} disagrees with version_info {perfuse.version_info()}")
    return version


def check_exr_round_trip(folder):
    height, width = 3, 4
    c, y, x = np.meshgrid(np.arange(3), np.arange(height), np.arange(width), indexing="ij")
    values = (100.0 * c + 10.0 * y + x + 0.25).astype(np.float32)  # distinct, exact in float32
    path = folder / "ramp.exr"
    perfuse.Map.from_array(values, ["R", "G", "B"], color_space="Linear Rec.709").save(path, "float")
    loaded = perfuse.load(path)
    check(loaded.shape == (3, height, width), f"loaded shape {loaded.shape}, expected {(3, height, width)}")
    check(np.array_equal(loaded.array, values), f"EXR round trip changed pixels:\n{loaded.array}\nvs\n{values}")
    return loaded


def check_red_to_xyz():
    red = perfuse.Map.from_array(np.array([[[1.0]], [[0.0]], [[0.0]]]), ["R", "G", "B"], color_space="Linear Rec.709")
    red.transform("CIE XYZ D65")
    xyz = red.array[:, 0, 0]
    check(np.allclose(xyz, IEC_RED_XYZ, atol=1e-3), f"Rec.709 red in XYZ is {xyz}, IEC 61966-2-1 gives {IEC_RED_XYZ}")


def check_blender_image(image_map):
    """Copies a Map into a float bpy image (rows bottom-up, RGBA) and reads one pixel back."""
    channels, height, width = image_map.shape
    rgba = np.ones((height, width, 4), np.float32)
    rgba[:, :, :3] = np.moveaxis(image_map.array[:3], 0, -1)  # (C, H, W) -> (H, W, C)
    image = bpy.data.images.new("perfuse_binding_test", width=width, height=height, alpha=True, float_buffer=True)
    try:
        image.pixels.foreach_set(rgba[::-1].ravel())  # Perfuse row 0 is the top; Blender's is the bottom
        pixels = np.empty(width * height * 4, np.float32)
        image.pixels.foreach_get(pixels)
        x, y = 2, 0  # Perfuse's top row is Blender's row height - 1
        got = pixels[((height - 1 - y) * width + x) * 4:][:4]
        expected = [*image_map.array[:3, y, x], 1.0]
        check(np.array_equal(got, expected), f"Blender pixel ({x}, {height - 1 - y}) is {got}, expected {expected}")
    finally:
        bpy.data.images.remove(image)


def check_divergence_of_a_blender_mesh():
    """The geometric model's host path: a Blender mesh's arrays → per-vertex divergence (2(s − 1) for a
    uniform scale s, analytic)."""
    import bmesh

    mesh = bpy.data.meshes.new("perfuse_grid")
    builder = bmesh.new()
    bmesh.ops.create_grid(builder, x_segments=10, y_segments=8, size=1.0)
    builder.to_mesh(mesh)
    builder.free()
    positions = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", positions)
    sizes = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", sizes)
    corners = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corners)
    positions = positions.reshape(-1, 3)
    divergence = perfuse.Divergence(positions, sizes, corners)
    values = divergence.per_vertex(positions * 1.25)
    check(np.allclose(values, 0.5, atol=1e-5), f"uniform scale 1.25 gave {values.min()}..{values.max()}, expected 0.5")
    bpy.data.meshes.remove(mesh)


def main():
    version = check_version()
    with tempfile.TemporaryDirectory(prefix="perfuse_blender_") as folder:
        loaded = check_exr_round_trip(Path(folder))
    check_red_to_xyz()
    check_divergence_of_a_blender_mesh()
    check_blender_image(loaded)
    print(f"PASS blender_binding: perfuse {version} in Blender {bpy.app.version_string} "
          f"(Python {sys.version.split()[0]}, numpy {np.__version__})", flush=True)


main()
