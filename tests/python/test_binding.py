"""The ctypes binding (core/python/perfuse) over libperfuse.so, in Debian's python3.

ctest sets PERFUSE_LIBRARY (the freshly built library), PYTHONPATH (core/python) and PERFUSE_OIIOTOOL.
Expectations come from outside the binding: perfuse.h's index formula read through raw memory,
OpenImageIO's oiiotool reading the files, numpy's float16 rounding, IEC 61966-2-1's matrix.
"""

import contextlib
import ctypes
import gc
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import perfuse
from perfuse import ErrorCode

REPO = Path(__file__).resolve().parents[2]

# IEC 61966-2-1:1999, linear sRGB (Rec.709 primaries, D65) -> CIE XYZ, as published to 4 digits.
IEC_RGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])


@pytest.fixture
def oiiotool():
    tool = os.environ.get("PERFUSE_OIIOTOOL") or shutil.which("oiiotool")
    if not tool:
        pytest.skip("oiiotool not found (set PERFUSE_OIIOTOOL or install openimageio-tools)")
    return tool


def oiio_info(tool, path):
    return subprocess.run([tool, "--info", "-v", str(path)], check=True, capture_output=True, text=True).stdout


def oiio_pixels(tool, path):
    """The file's pixels as OpenImageIO reads them: (channel names, array (C, H, W) float64)."""
    info = oiio_info(tool, path)
    names = [name.split(" (")[0].strip() for name in re.search(r"channel list: (.*)", info).group(1).split(",")]
    dump = subprocess.run([tool, "--dumpdata", str(path)], check=True, capture_output=True, text=True).stdout
    pixels = {}
    for match in re.finditer(r"Pixel \((\d+), (\d+)\):((?: \S+)+)", dump):
        pixels[int(match.group(1)), int(match.group(2))] = [float(v) for v in match.group(3).split()]
    width = 1 + max(x for x, _ in pixels)
    height = 1 + max(y for _, y in pixels)
    array = np.empty((len(names), height, width))
    for (x, y), values in pixels.items():
        array[:, y, x] = values
    return names, array


def ramp(channels, height, width):
    """value = 100 c + 10 y + x: every (c, y, x) distinct and exact in float32 and half."""
    c, y, x = np.meshgrid(np.arange(channels), np.arange(height), np.arange(width), indexing="ij")
    return (100.0 * c + 10.0 * y + x).astype(np.float32)


@contextlib.contextmanager
def raises_perfuse(code):
    """pytest.raises(perfuse.PerfuseError) that also asserts the error's code."""
    with pytest.raises(perfuse.PerfuseError) as info:
        yield info
    assert info.value.code == code, f"expected {code!r}, got {info.value.code!r}: {info.value}"


# ---- version ----


def test_version_matches_the_project_version():
    cmake = (REPO / "CMakeLists.txt").read_text()
    project = re.search(r"project\(perfuse VERSION (\d+)\.(\d+)\.(\d+)", cmake)
    expected = tuple(int(part) for part in project.groups())
    assert perfuse.version_info() == expected
    assert perfuse.version().startswith("%d.%d.%d" % expected)


# ---- zero copy and layout ----


def test_array_is_a_zero_copy_view(tmp_path):
    image = perfuse.Map.create(5, 4, ["R", "G", "B"])
    first = image.array
    assert first.shape == (3, 4, 5) and first.dtype == np.float32
    assert first.flags.c_contiguous and first.flags.writeable
    assert first.ctypes.data == perfuse._native.lib.perfuse_map_data(image._handle)
    assert not first.any()  # perfuse_map_create zero-fills

    first[2, 3, 4] = 7.5
    first[0, 0, 0] = -1.25
    second = image.array
    assert np.shares_memory(first, second)
    assert second[2, 3, 4] == 7.5 and second[0, 0, 0] == -1.25

    image.save(tmp_path / "written.exr", "float")
    loaded = perfuse.load(tmp_path / "written.exr").array
    expected = np.zeros((3, 4, 5), np.float32)
    expected[2, 3, 4], expected[0, 0, 0] = 7.5, -1.25
    np.testing.assert_array_equal(loaded, expected)


def test_array_layout_is_the_documented_index_formula():
    channels, height, width = 3, 4, 5
    values = ramp(channels, height, width)
    image = perfuse.Map.from_array(values[:, :, ::-1][:, :, ::-1])  # a non-contiguous source on purpose
    address = perfuse._native.lib.perfuse_map_data(image._handle)
    raw = np.ctypeslib.as_array((ctypes.c_float * values.size).from_address(address))
    for c in range(channels):
        for y in range(height):
            for x in range(width):
                # perfuse.h: channel c, row y, column x is data[(c * height + y) * width + x]
                assert raw[(c * height + y) * width + x] == 100 * c + 10 * y + x
    np.testing.assert_array_equal(image.array, values)


def test_saved_layout_is_what_oiiotool_reads(tmp_path, oiiotool):
    values = ramp(3, 4, 5)
    path = tmp_path / "ramp.exr"
    perfuse.Map.from_array(values, ["R", "G", "B"]).save(path, "float")
    names, pixels = oiio_pixels(oiiotool, path)
    assert names == ["R", "G", "B"]
    np.testing.assert_array_equal(pixels, values)  # oiiotool's (x, y) pixel c == 100 c + 10 y + x


def test_two_dimensional_array_is_one_channel():
    values = ramp(1, 3, 2)[0].astype(np.float64)
    image = perfuse.Map.from_array(values, ["melanin"])
    assert image.shape == (1, 3, 2) and image.channel_names == ("melanin",)
    assert image.color_space == "Raw"
    np.testing.assert_array_equal(image.array[0], values)


# ---- file round trips ----


def test_float_exr_round_trip_is_bit_exact(tmp_path, oiiotool):
    rng = np.random.default_rng(7)
    values = (rng.standard_normal((2, 6, 7)) * 1000.0).astype(np.float32)
    special = np.array([0.0, -0.0, 1e-45, 1.17549435e-38, 3.4028235e38, -3.4028235e38, np.inf, -np.inf, 1 / 3],
                       np.float32)
    values.reshape(-1)[: special.size] = special
    path = tmp_path / "float.exr"
    perfuse.Map.from_array(values, ["X", "Y"]).save(path, "float")
    assert "float openexr" in oiio_info(oiiotool, path)
    loaded = perfuse.load(path)
    assert loaded.channel_names == ("X", "Y")
    np.testing.assert_array_equal(loaded.array.view(np.uint32), values.view(np.uint32))


def test_half_exr_round_trip_matches_numpy_float16(tmp_path, oiiotool):
    rng = np.random.default_rng(11)
    representable = rng.uniform(-60000.0, 60000.0, (3, 5, 6)).astype(np.float16).astype(np.float32)
    path = tmp_path / "half.exr"
    perfuse.Map.from_array(representable, ["R", "G", "B"]).save(path, "half")
    assert "half openexr" in oiio_info(oiiotool, path)
    np.testing.assert_array_equal(perfuse.load(path).array.view(np.uint32), representable.view(np.uint32))

    # Values half cannot hold are rounded as numpy rounds float32 -> float16 (nearest, ties to even).
    arbitrary = (rng.standard_normal((1, 8, 8)) * np.logspace(-6, 4, 8)[None, :, None]).astype(np.float32)
    perfuse.Map.from_array(arbitrary).save(tmp_path / "rounded.exr", "half")
    expected = arbitrary.astype(np.float16).astype(np.float32)
    np.testing.assert_array_equal(perfuse.load(tmp_path / "rounded.exr").array, expected)


def test_default_pixel_type_keeps_the_files_own_type(tmp_path, oiiotool):
    values = ramp(3, 2, 2)
    perfuse.Map.from_array(values, ["R", "G", "B"]).save(tmp_path / "half.exr", "half")
    perfuse.load(tmp_path / "half.exr").save(tmp_path / "again.exr")  # pixel_type="default"
    assert "half openexr" in oiio_info(oiiotool, tmp_path / "again.exr")
    perfuse.Map.from_array(values, ["R", "G", "B"]).save(tmp_path / "new.exr")  # not read: EXR's default
    assert "float openexr" in oiio_info(oiiotool, tmp_path / "new.exr")


@pytest.mark.parametrize("pixel_type, extension, levels", [("uint16", "tif", 65535), ("uint8", "png", 255)])
def test_integer_pixel_types_quantize_to_nearest_level(tmp_path, pixel_type, extension, levels):
    values = np.linspace(0.0, 1.0, 3 * 4 * 9, dtype=np.float32).reshape(3, 4, 9)
    path = tmp_path / f"quantized.{extension}"
    perfuse.Map.from_array(values, ["R", "G", "B"]).save(path, pixel_type)
    expected = np.round(values.astype(np.float64) * levels) / levels
    np.testing.assert_allclose(perfuse.load(path).array, expected, rtol=0, atol=1e-6)


def test_tags_and_channel_selection_round_trip(tmp_path):
    image = perfuse.Map.from_array(ramp(3, 2, 3), ["R", "G", "B"], color_space="ACEScg")
    image.unit = "mm^-1"
    assert (image.color_space, image.unit) == ("ACEScg", "mm^-1")
    path = tmp_path / "café ø.exr"  # a non-ASCII name, as os.PathLike
    image.save(path, "float")
    loaded = perfuse.load(str(path), channels=["B", "R"])
    assert loaded.channel_names == ("B", "R")
    assert (loaded.color_space, loaded.unit) == ("ACEScg", "mm^-1")
    np.testing.assert_array_equal(loaded.array, ramp(3, 2, 3)[[2, 0]])


def test_load_quantity_reads_a_single_channel_file_whatever_its_channel_is_called(tmp_path, oiiotool):
    values = ramp(1, 3, 4) / 1000.0
    path = tmp_path / "blood.exr"
    perfuse.Map.from_array(values, ["Zebra_7"]).save(path, "float")
    assert oiio_pixels(oiiotool, path)[0] == ["Zebra_7"]
    quantity = perfuse.load_quantity(path, "haemoglobin")
    assert quantity.channel_names == ("haemoglobin",)
    np.testing.assert_array_equal(quantity.array, values)


def test_load_quantity_picks_the_named_channel_of_a_multichannel_file(tmp_path):
    values = ramp(2, 3, 4)
    path = tmp_path / "chromophores.exr"
    perfuse.Map.from_array(values, ["melanin", "haemoglobin"]).save(path, "float")
    quantity = perfuse.load_quantity(path, "haemoglobin")
    assert quantity.channel_names == ("haemoglobin",)
    np.testing.assert_array_equal(quantity.array, values[1:2])
    with raises_perfuse(ErrorCode.CHANNEL_NOT_FOUND) as error:
        perfuse.load_quantity(path, "bilirubin")
    assert "bilirubin" in str(error.value)


# ---- colour ----


def test_rec709_primaries_to_xyz_are_the_iec_61966_2_1_matrix():
    primaries = np.eye(3, dtype=np.float32).reshape(3, 1, 3)  # pixel x is primary x
    image = perfuse.Map.from_array(primaries, ["R", "G", "B"], color_space="Linear Rec.709")
    before = image.array
    image.transform("CIE XYZ D65")
    assert image.color_space == "CIE XYZ D65"
    assert np.shares_memory(before, image.array)  # in place: an earlier view sees the result
    np.testing.assert_allclose(before[:, 0, 0], [0.4124, 0.2126, 0.0193], atol=1e-3)
    np.testing.assert_allclose(before[:, 0, :], IEC_RGB_TO_XYZ, atol=1e-3)


def test_transform_from_an_explicit_space_ignores_the_tag():
    image = perfuse.Map.from_array(np.array([[[1.0]], [[0.0]], [[0.0]]]), ["R", "G", "B"], color_space="Raw")
    image.transform("CIE XYZ D65", from_space="Linear Rec.709")
    np.testing.assert_allclose(image.array[:, 0, 0], IEC_RGB_TO_XYZ[:, 0], atol=1e-3)


def test_color_spaces_lists_the_builtin_config():
    names = perfuse.color_spaces()
    for name in ("Linear Rec.709", "sRGB", "ACES2065-1", "ACEScg", "CIE XYZ D65", "Raw"):
        assert name in names
    assert len(names) == len(set(names))


def test_set_threads_runs_with_one_thread_and_refuses_negative_counts():
    perfuse.set_threads(1)
    try:
        image = perfuse.Map.from_array(np.ones((3, 8, 8)), ["R", "G", "B"], color_space="Linear Rec.709")
        image.transform("CIE XYZ D65")
        np.testing.assert_allclose(image.array[1], 1.0, atol=1e-3)  # white: Y = 1
    finally:
        perfuse.set_threads(0)
    with raises_perfuse(ErrorCode.INVALID_ARGUMENT):
        perfuse.set_threads(-1)


# ---- errors ----


def test_missing_file_is_file_not_found_and_names_the_path(tmp_path):
    path = tmp_path / "absent.exr"
    with raises_perfuse(ErrorCode.FILE_NOT_FOUND) as error:
        perfuse.load(path)
    assert str(path) in str(error.value)
    assert isinstance(error.value, FileNotFoundError) and isinstance(error.value, perfuse.MissingFileError)
    assert error.value.filename == str(path)


def test_corrupt_file_is_file_read(tmp_path):
    path = tmp_path / "x.exr"
    path.write_bytes(b"this is not an OpenEXR file\0\xff\x17" * 64)
    with raises_perfuse(ErrorCode.FILE_READ) as error:
        perfuse.load(path)
    assert str(path) in str(error.value) and isinstance(error.value, OSError)


def test_unknown_channel_is_channel_not_found_and_names_it(tmp_path):
    path = tmp_path / "rgb.exr"
    perfuse.Map.create(2, 2, ["R", "G", "B"]).save(path)
    with raises_perfuse(ErrorCode.CHANNEL_NOT_FOUND) as error:
        perfuse.load(path, channels=["R", "Melanin"])
    assert "Melanin" in str(error.value) and isinstance(error.value, LookupError)


def test_unknown_color_space_is_color_space_error():
    image = perfuse.Map.create(1, 1, ["R", "G", "B"])
    image.color_space = "Linear Rec.709"
    with raises_perfuse(ErrorCode.COLOR_SPACE) as error:
        image.transform("Not A Space")
    assert "Not A Space" in str(error.value)
    assert image.color_space == "Linear Rec.709"  # a failed transform leaves the tag


def test_save_onto_a_directory_is_file_write_and_leaves_nothing(tmp_path):
    target = tmp_path / "out.exr"
    target.mkdir()
    with raises_perfuse(ErrorCode.FILE_WRITE) as error:
        perfuse.Map.create(2, 2, 1).save(target, "float")
    assert str(target) in str(error.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.exr"] and not any(target.iterdir())


def test_save_into_a_missing_folder_is_file_write(tmp_path):
    target = tmp_path / "missing" / "out.exr"
    with raises_perfuse(ErrorCode.FILE_WRITE):
        perfuse.Map.create(2, 2, 1).save(target)
    assert not any(tmp_path.iterdir())


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders; see the two tests above")
def test_save_into_a_read_only_folder_is_file_write_and_leaves_nothing(tmp_path):
    folder = tmp_path / "read_only"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with raises_perfuse(ErrorCode.FILE_WRITE):
            perfuse.Map.create(2, 2, 1).save(folder / "out.exr")
        assert not any(folder.iterdir())
    finally:
        folder.chmod(0o755)


def test_invalid_arguments():
    with raises_perfuse(ErrorCode.INVALID_ARGUMENT) as error:
        perfuse.Map.create(0, 3, 1)
    assert isinstance(error.value, ValueError)
    with raises_perfuse(ErrorCode.INVALID_ARGUMENT):
        perfuse.Map.create(2, 2, ["R", "R"])
    with pytest.raises(TypeError):
        perfuse.Map.from_array(np.zeros((2, 2), np.int32))
    with pytest.raises(ValueError):
        perfuse.Map.from_array(np.zeros((1, 2, 2, 2)))
    with pytest.raises(ValueError):
        perfuse.Map.from_array(np.zeros((2, 2, 2)), ["R"])
    with pytest.raises(ValueError):
        perfuse.Map.create(2, 2, 1).save("unused.exr", "double")
    with pytest.raises(TypeError):
        perfuse.Map(1, 1)


def test_error_callback_sees_each_error_before_it_is_raised(tmp_path):
    seen = []
    perfuse.set_error_callback(lambda code, message: seen.append((code, message)))
    try:
        with pytest.raises(perfuse.PerfuseError) as error:
            perfuse.load(tmp_path / "absent.exr")
    finally:
        perfuse.set_error_callback(None)
    assert seen == [(ErrorCode.FILE_NOT_FOUND, error.value.message)]
    with pytest.raises(perfuse.PerfuseError):
        perfuse.load(tmp_path / "absent.exr")
    assert len(seen) == 1  # removed


def run_python(code, library):
    env = dict(os.environ, PERFUSE_LIBRARY=str(library), PYTHONPATH=str(REPO / "core" / "python"))
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)


IMPORT_AND_REPORT = """
try:
    import perfuse
except ImportError as error:
    print(type(error).__name__)
    print(error)
    raise SystemExit(3)
"""


def test_missing_library_gives_the_clear_not_found_error(tmp_path):
    library = tmp_path / "nowhere" / "libperfuse.so"
    result = run_python(IMPORT_AND_REPORT, library)
    assert result.returncode == 3, result.stderr
    assert result.stdout.startswith("PerfuseLibraryNotFound\n")
    assert str(library) in result.stdout and "no such file" in result.stdout
    assert "make build" in result.stdout and "PERFUSE_LIBRARY" in result.stdout


def test_unloadable_library_says_why(tmp_path):
    library = tmp_path / "libperfuse.so"
    library.write_bytes(b"not an ELF file")
    result = run_python(IMPORT_AND_REPORT, library)
    assert result.returncode == 3, result.stderr
    assert str(library) in result.stdout and "not loadable" in result.stdout


# ---- lifetime ----


def test_array_keeps_the_pixels_alive_after_the_map_is_gone():
    def ramp_array():
        return perfuse.Map.from_array(ramp(3, 16, 16), ["R", "G", "B"]).array  # the Map is dropped here

    array = ramp_array()
    gc.collect()
    others = [perfuse.Map.create(16, 16, ["R", "G", "B"]) for _ in range(8)]  # would reuse freed memory
    for other in others:
        other.array[...] = -9.0
    np.testing.assert_array_equal(array, ramp(3, 16, 16))
    array += 1.0  # still writable memory the library owns
    np.testing.assert_array_equal(array, ramp(3, 16, 16) + 1.0)


def test_close_releases_the_map_but_not_its_views():
    with perfuse.Map.from_array(ramp(1, 2, 2)) as image:
        view = image.array
    assert image.closed and repr(image) == "<perfuse.Map closed>"
    with pytest.raises(ValueError):
        image.width
    image.close()  # idempotent
    gc.collect()
    np.testing.assert_array_equal(view, ramp(1, 2, 2))
