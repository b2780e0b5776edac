"""The numpy backend's OpenEXR reader (perfuse._numpy.exr, perfuse._numpy.map) against the native library.

The files come from two writers: OpenImageIO's oiiotool (every compression × pixel type) and the native
library's Map.save (what rigs are made of: channel order, colour-space and unit tags). The expectation is
the native library reading the same file (OpenImageIO over OpenEXR): pixel values equal bit for bit,
channel names in the same order, the same tags, the same errors.
"""

import os
import shutil
import struct
import subprocess
import sys

import numpy as np
import pytest

import perfuse
from perfuse import ErrorCode
from perfuse._numpy import exr
from _compare import _numpy, bits, needs_native

pytestmark = needs_native

COMPRESSIONS = ("none", "rle", "zips", "zip", "piz")
PIXEL_TYPES = {"half": "half", "float": "float", "uint": "uint32"}  # exr name: oiiotool's -d


@pytest.fixture(scope="module")
def oiiotool():
    tool = os.environ.get("PERFUSE_OIIOTOOL") or shutil.which("oiiotool")
    if not tool:
        pytest.skip("oiiotool not found (set PERFUSE_OIIOTOOL or install openimageio-tools)")
    return tool


# Three images per case, so that every compression really compresses some chunk of one of them (a chunk
# that would not shrink is stored raw): a smooth gradient with mild noise over odd sizes (301 x 77: partial
# ZIP and PIZ chunks, odd PIZ wavelet rows and columns); a wide checker over a gradient (over 2^14 distinct
# 16-bit words per PIZ chunk in float: the 16-bit wavelet); blocks of zero and a colour (byte runs for RLE).
PATTERNS = {
    "gradient": ["--pattern", "fill:topleft=0.1,0.2,-0.3:topright=0.9,0.4,0.2:bottomleft=0.5,3,0.7:"
                 "bottomright=-1,0.01,100", "301x77", "3", "--pattern", "noise:type=gaussian:mean=0:stddev=0.001",
                 "301x77", "3", "--add"],
    "wide": ["--pattern", "checker:width=37:height=11:color1=0.25,0.5,2:color2=0.75,-4,0.125", "2048x40", "3",
             "--pattern", "fill:left=0,0,0:right=0.001,0.002,0.003", "2048x40", "3", "--add"],
    "blocks": ["--pattern", "checker:width=8:height=8:color1=0,0,0:color2=0.5,-4,1.25", "96x40", "3"],
}


def oiio_write(tool, path, pattern, compression, pixel_type, extra=()):
    subprocess.run([tool, *PATTERNS[pattern], "-d", PIXEL_TYPES[pixel_type], *extra, "--compression", compression,
                    "-o", str(path)], check=True, capture_output=True)


def compressed_chunks(path):
    """How many of the file's chunks are stored compressed (smaller than their raw bytes)."""
    data = path.read_bytes()
    header = exr.read_header(path, data)
    lines = exr.LINES_PER_CHUNK[header.compression]
    count = -(-header.height // lines)
    line_bytes = sum(c.dtype.itemsize for c in header.channels) * header.width
    offsets = np.frombuffer(data, "<u8", count, header.header_end)
    return sum(struct.unpack_from("<ii", data, int(offset))[1] < min(lines, header.height - i * lines) * line_bytes
               for i, offset in enumerate(offsets))


def assert_same_map(ours, theirs, what):
    assert ours.channel_names == theirs.channel_names, what
    assert (ours.color_space, ours.unit) == (theirs.color_space, theirs.unit), what
    assert ours.array.dtype == np.float32 and ours.array.shape == theirs.array.shape, what
    np.testing.assert_array_equal(bits(ours.array), bits(theirs.array), err_msg=what)


@pytest.mark.parametrize("pixel_type", PIXEL_TYPES)
@pytest.mark.parametrize("compression", COMPRESSIONS)
def test_oiiotool_files_read_bit_exact(tmp_path, oiiotool, compression, pixel_type):
    compressed = 0
    for pattern in PATTERNS:
        path = tmp_path / f"{pattern}_{compression}_{pixel_type}.exr"
        oiio_write(oiiotool, path, pattern, compression, pixel_type)
        header = exr.read_header(path)
        assert header.compression == compression and {c.pixel_type for c in header.channels} == {pixel_type}
        compressed += compressed_chunks(path)
        assert_same_map(_numpy.load(path), perfuse.load(path), path.name)
        assert_same_map(_numpy.load(path, ["B", "R"]), perfuse.load(path, ["B", "R"]), path.name)
    if compression != "none":
        assert compressed > 0, f"no chunk of the {compression} {pixel_type} files is compressed: the case tests nothing"


@pytest.mark.parametrize("size", ["1x1", "5x3", "3x40"])
def test_tiny_piz_images_read_bit_exact(tmp_path, oiiotool, size):
    path = tmp_path / f"tiny_{size}.exr"
    subprocess.run([oiiotool, "--pattern", "fill:top=0.1,0.5,7:bottom=0.9,-2,8", size, "3", "-d", "half",
                    "--compression", "piz", "-o", str(path)], check=True, capture_output=True)
    assert_same_map(_numpy.load(path), perfuse.load(path), size)


def test_a_data_window_off_the_origin_reads_as_the_native_library_reads_it(tmp_path, oiiotool):
    path = tmp_path / "window.exr"
    oiio_write(oiiotool, path, "gradient", "zip", "half", extra=["--origin", "+7+3"])
    assert exr.read_header(path).data_window[:2] == (7, 3)
    assert_same_map(_numpy.load(path), perfuse.load(path), "data window")


def test_channel_order_is_openimageios(tmp_path, oiiotool):
    """Without perfuse:ChannelOrder the channels come in OpenImageIO's order: by layer, then R, G, B, Y,
    A, Z... before other names (X, Y, Z as a vector in a layer holding X), then by name."""
    path = tmp_path / "names.exr"
    names = "Z,A,diffuse.R,diffuse.G,N.X,N.Y,N.Z,zeta,alpha,b,Y,P.y,P.x"
    subprocess.run([oiiotool, "--pattern", "fill:left=0,1,2,3,4,5,6,7,8,9,10,11,12:right=12,11,10,9,8,7,6,5,4,3,2,1,0",
                    "31x7", "13", "--chnames", names, "-d", "half", "--compression", "zip", "-o", str(path)],
                   check=True, capture_output=True)
    native = perfuse.load(path)
    assert_same_map(_numpy.load(path), native, "names")
    assert native.channel_names[:4] == ("b", "Y", "A", "alpha")  # a case the order rule must get right
    assert_same_map(_numpy.load(path, ["N.Y", "b"]), perfuse.load(path, ["N.Y", "b"]), "selection")
    assert_same_map(_numpy.load_quantity(path, "ZETA"), perfuse.load_quantity(path, "ZETA"), "quantity")


def ramp(channels, height, width):
    c, y, x = np.meshgrid(np.arange(channels), np.arange(height), np.arange(width), indexing="ij")
    return (0.001 * (100.0 * c + 10.0 * y + x) - 0.5).astype(np.float32)


@pytest.mark.parametrize("pixel_type", ["float", "half"])
def test_native_files_read_bit_exact_with_their_order_and_tags(tmp_path, pixel_type):
    path = tmp_path / "written.exr"
    written = perfuse.Map.from_array(ramp(4, 33, 70), ["scale", "bias", "Alpha", "B"], color_space="ACEScg")
    written.unit = "mm^-1"
    written.save(path, pixel_type)
    native = perfuse.load(path)
    assert native.channel_names == ("scale", "bias", "Alpha", "B")  # perfuse:ChannelOrder kept
    assert_same_map(_numpy.load(path), native, pixel_type)
    assert_same_map(_numpy.load(path, ["B", "scale"]), perfuse.load(path, ["B", "scale"]), pixel_type)
    assert_same_map(_numpy.load_quantity(path, "bias"), perfuse.load_quantity(path, "bias"), pixel_type)
    single = tmp_path / "single.exr"
    perfuse.Map.from_array(ramp(1, 5, 6), ["Zebra_7"]).save(single, pixel_type)
    assert_same_map(_numpy.load_quantity(single, "haemoglobin"), perfuse.load_quantity(single, "haemoglobin"),
                    "single channel")
    assert _numpy.load(single).color_space == "Raw"


def errors_of(call):
    try:
        call()
    except perfuse.PerfuseError as error:
        return error
    raise AssertionError(f"{call} did not fail")


def test_errors_are_the_native_libraries(tmp_path):
    """Same class and code, and the message names the file (and the channel) as the native one does."""
    path = tmp_path / "two.exr"
    perfuse.Map.from_array(ramp(2, 3, 4), ["melanin", "haemoglobin"]).save(path, "float")
    cases = {
        "missing": lambda backend: backend.load(tmp_path / "absent.exr"),
        "directory": lambda backend: backend.load(tmp_path),
        "channel": lambda backend: backend.load(path, ["bilirubin"]),
        "quantity": lambda backend: backend.load_quantity(path, "bilirubin"),
        "twice": lambda backend: backend.load(path, ["melanin", "melanin"]),
    }
    for name, case in cases.items():
        ours, theirs = errors_of(lambda: case(_numpy)), errors_of(lambda: case(perfuse))
        assert (type(ours), ours.code) == (type(theirs), theirs.code), name
        assert str(ours) == str(theirs), name
    assert errors_of(lambda: _numpy.load(tmp_path / "absent.exr")).filename == str(tmp_path / "absent.exr")


def test_corrupt_and_truncated_files_are_file_read_errors_naming_the_file(tmp_path):
    path = tmp_path / "whole.exr"
    perfuse.Map.from_array(ramp(1, 40, 50), ["Y"]).save(path, "float")
    data = path.read_bytes()
    cases = {"truncated.exr": data[: len(data) // 2], "garbage.exr": b"not an image at all",
             "bad_magic.exr": b"\0" + data[1:], "bad_zip.exr": data[:-200] + bytes(200)}
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
        assert errors_of(lambda: perfuse.load(tmp_path / name)).code == ErrorCode.FILE_READ, name
        error = errors_of(lambda: _numpy.load(tmp_path / name))
        assert isinstance(error, perfuse.FileReadError) and str(tmp_path / name) in str(error), name


def test_what_the_reader_does_not_decode_needs_the_native_library(tmp_path, oiiotool):
    """Tiled files, DWAA and PXR24, and other formats: NativeLibraryRequired naming the file and what."""
    cases = {"tiled.exr": ["--tile", "16", "16", "--compression", "zip"], "dwaa.exr": ["--compression", "dwaa"],
             "pxr24.exr": ["--compression", "pxr24"]}
    for name, options in cases.items():
        path = tmp_path / name
        subprocess.run([oiiotool, *PATTERNS["gradient"], "-d", "half", *options, "-o", str(path)],
                       check=True, capture_output=True)
        assert perfuse.load(path).width == 301  # the native library reads it
        error = errors_of(lambda: _numpy.load(path))
        assert isinstance(error, perfuse.NativeLibraryRequired) and isinstance(error, NotImplementedError)
        assert str(path) in str(error) and name.split(".")[0] in str(error) and "native library" in str(error)
    png = tmp_path / "preview.png"
    perfuse.Map.from_array(ramp(3, 4, 5) + 0.5, ["R", "G", "B"]).save(png)
    error = errors_of(lambda: _numpy.load(png))
    assert isinstance(error, perfuse.NativeLibraryRequired) and "PNG" in str(error) and str(png) in str(error)


@pytest.mark.parametrize("pixel_type", ["float", "half"])
def test_numpy_written_files_read_bit_exact_through_openimageio_and_the_host_runtime(tmp_path, pixel_type):
    """The numpy backend's writer (exr.encode: scanline, ZIP, Perfuse's tags) against the two native
    readers: OpenImageIO in libperfuse, and tinyexr in the host runtime (a child process on it)."""
    pixels = ramp(3, 41, 29)
    pixels[1, 3, 4] = np.nan
    written = _numpy.Map.from_array(pixels, ["melanin", "haemoglobin", "beta"])
    written.unit = "volume fraction"
    path = tmp_path / "numpy.exr"
    written.save(path, pixel_type)
    expected = pixels if pixel_type == "float" else pixels.astype(np.float16).astype(np.float32)
    native = perfuse.load(path)
    assert native.channel_names == ("melanin", "haemoglobin", "beta")  # perfuse:ChannelOrder written
    assert (native.unit, native.color_space) == ("volume fraction", "Raw")
    assert np.array_equal(bits(native.array), bits(expected)), pixel_type
    assert np.array_equal(bits(_numpy.load(path).array), bits(expected))
    # Read as a file with a half channel, saved again "default": still half.
    again = tmp_path / "again.exr"
    _numpy.load(path).save(again)
    assert np.array_equal(bits(perfuse.load(again).array), bits(expected))
    runtime = os.path.join(os.path.dirname(os.environ.get("PERFUSE_LIBRARY", "build/lib/libperfuse.so")),
                           "libperfuse_runtime.so")
    code = ("import sys, numpy, perfuse; m = perfuse.load(sys.argv[1]); "
            "print(m.channel_names, m.unit); numpy.save(sys.argv[2], m.array)")
    env = dict(os.environ, PERFUSE_LIBRARY=runtime)
    result = subprocess.run([sys.executable, "-c", code, str(path), str(tmp_path / "runtime.npy")], env=env,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "('melanin', 'haemoglobin', 'beta') volume fraction" in result.stdout
    assert np.array_equal(bits(np.load(tmp_path / "runtime.npy")), bits(expected))


def test_numpy_save_refuses_what_it_cannot_write(tmp_path):
    written = _numpy.Map.from_array(ramp(1, 4, 4), ["Y"])
    with pytest.raises(perfuse.NativeLibraryRequired, match="preview.png"):
        written.save(tmp_path / "preview.png")
    with pytest.raises(perfuse.InvalidArgumentError, match="uint8"):
        written.save(tmp_path / "a.exr", "uint8")
    with pytest.raises(perfuse.FileWriteError, match="does not exist"):
        written.save(tmp_path / "missing" / "a.exr")
    assert sorted(p.name for p in tmp_path.iterdir()) == []
