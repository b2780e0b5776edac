"""A pure-Python OpenEXR reader (struct + zlib + numpy): what the numpy backend reads rigs and maps with.

Scope: single-part scanline images (OpenEXR 2 file layout, "OpenEXR File Layout" in the OpenEXR
documentation); compressions NONE, RLE, ZIPS, ZIP and PIZ; pixel types UINT, HALF and FLOAT; channels
at full resolution (x and y sampling 1). Anything else — tiled, multi-part, deep, subsampled channels,
PXR24, B44, B44A, DWAA, DWAB — raises NativeLibraryRequired naming the file and the feature, since the
native library (OpenImageIO) reads those.

    header = read_header(path)                  # ExrHeader: size, channels in file order, attributes
    planes = read_channels(path, ["R", "G"])    # {name: (height, width) array of the file's type}

Planes keep the file's own type (float16, float32, uint32); converting to the float32 of a Map is the
caller's (perfuse._numpy.map), as OpenImageIO does it.
"""

import struct
import zlib
from dataclasses import dataclass, field

import numpy

from . import piz
from .report import error
from ..errors import FileReadError, NativeLibraryRequired

MAGIC = 20000630
# Version-field flags (OpenEXR File Layout, "Version Field").
_TILED, _LONG_NAMES, _NON_IMAGE, _MULTIPART = 0x200, 0x400, 0x800, 0x1000

PIXEL_TYPES = {0: ("uint", numpy.dtype("<u4")), 1: ("half", numpy.dtype("<f2")), 2: ("float", numpy.dtype("<f4"))}
COMPRESSIONS = ("none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab")
# Scanlines per chunk for each compression this reader decodes.
LINES_PER_CHUNK = {"none": 1, "rle": 1, "zips": 1, "zip": 16, "piz": 32}


@dataclass
class ExrChannel:
    name: str
    pixel_type: str  # "uint", "half" or "float"
    dtype: numpy.dtype
    x_sampling: int = 1
    y_sampling: int = 1


@dataclass
class ExrHeader:
    path: str
    width: int
    height: int
    data_window: tuple  # (x_min, y_min, x_max, y_max)
    compression: str
    channels: list  # ExrChannel, in file order (sorted by name, as OpenEXR stores them)
    attributes: dict = field(default_factory=dict)  # name → (type name, value: str for strings, else bytes)
    header_end: int = 0  # byte offset of the chunk offset table

    def string(self, name):
        """A string attribute's text, or None."""
        kind, value = self.attributes.get(name, (None, None))
        return value if kind == "string" else None


class _Reader:
    """Bounds-checked reads from the file's bytes; every failure names the file."""

    def __init__(self, path, data):
        self.path, self.data, self.at = path, data, 0

    def fail(self, what):
        return error(FileReadError, f"{self.path}: cannot read image: {what} (corrupt or truncated OpenEXR file)",
                     self.path)

    def take(self, count):
        if count < 0 or self.at + count > len(self.data):
            raise self.fail(f"needs {count} bytes at offset {self.at}, the file has {len(self.data)}")
        chunk = self.data[self.at:self.at + count]
        self.at += count
        return chunk

    def unpack(self, fmt):
        return struct.unpack(fmt, self.take(struct.calcsize(fmt)))

    def name(self, limit):
        end = self.data.find(b"\0", self.at, self.at + limit + 1)
        if end < 0:
            raise self.fail(f"a name at offset {self.at} is not terminated within {limit} bytes")
        text = self.data[self.at:end].decode("utf-8", "replace")
        self.at = end + 1
        return text


def _parse_channels(reader, value):
    inner = _Reader(reader.path, value)
    channels = []
    while inner.at < len(value) and value[inner.at] != 0:
        name = inner.name(255)
        code, _linear, x_sampling, y_sampling = inner.unpack("<iB3xii")
        if code not in PIXEL_TYPES:
            raise reader.fail(f"channel \"{name}\" has pixel type {code}, expected 0 (uint), 1 (half) or 2 (float)")
        kind, dtype = PIXEL_TYPES[code]
        channels.append(ExrChannel(name, kind, dtype, x_sampling, y_sampling))
    return channels


def _decode_attribute(kind, value):
    if kind == "string":
        return value.decode("utf-8", "replace")
    return value


def read_header(path, data=None):
    """The header of the EXR `path` (its bytes `data` when already read). Raises FileReadError for a file
    that is not OpenEXR or is corrupt, NativeLibraryRequired for a layout this reader does not decode."""
    if data is None:
        with open(path, "rb") as file:
            data = file.read()
    reader = _Reader(str(path), data)
    magic, version = reader.unpack("<ii")
    if magic != MAGIC:
        raise reader.fail("not an OpenEXR file (wrong magic number)")
    flags = version & ~0xFF
    for flag, what in ((_MULTIPART, "multi-part"), (_NON_IMAGE, "deep (non-image)"), (_TILED, "tiled")):
        if flags & flag:
            raise error(NativeLibraryRequired, f"{path}: a {what} OpenEXR file; the numpy backend reads single-part "
                        f"scanline files only — reading it needs the native library", str(path))
    name_limit = 255 if flags & _LONG_NAMES else 31
    attributes = {}
    while True:
        if reader.at < len(data) and data[reader.at] == 0:
            reader.at += 1
            break
        name = reader.name(name_limit)
        kind = reader.name(name_limit)
        (size,) = reader.unpack("<i")
        attributes[name] = (kind, _decode_attribute(kind, reader.take(size)))
    for required in ("channels", "compression", "dataWindow", "lineOrder"):
        if required not in attributes:
            raise reader.fail(f"the header has no \"{required}\" attribute")
    channels = _parse_channels(reader, attributes["channels"][1])
    if not channels:
        raise reader.fail("the header lists no channels")
    compression_code = attributes["compression"][1][0]
    if compression_code >= len(COMPRESSIONS):
        raise reader.fail(f"unknown compression {compression_code}")
    x_min, y_min, x_max, y_max = struct.unpack("<iiii", attributes["dataWindow"][1])
    width, height = x_max - x_min + 1, y_max - y_min + 1
    if width <= 0 or height <= 0:
        raise reader.fail(f"data window {x_min},{y_min} – {x_max},{y_max} holds no pixels")
    return ExrHeader(str(path), width, height, (x_min, y_min, x_max, y_max), COMPRESSIONS[compression_code],
                     channels, attributes, reader.at)


# ---- decompression (OpenEXR's ImfRle, ImfZip, ImfPiz) ----

def _undo_predictor_and_interleave(data):
    """RLE and ZIP store the bytes split into even and odd halves, each as differences (+128) from the
    byte before: undo both (ImfZip.cpp, ImfRleCompressor.cpp)."""
    values = numpy.frombuffer(data, dtype=numpy.uint8).copy()
    if values.size == 0:
        return b""
    values[1:] += 128  # (d - 128) mod 256 as an unsigned addend
    values = numpy.cumsum(values, dtype=numpy.uint8)  # wraps modulo 256, as the C loop does
    half = (values.size + 1) // 2
    out = numpy.empty_like(values)
    out[0::2] = values[:half]
    out[1::2] = values[half:]
    return out.tobytes()


def _rle_expand(reader, data, expected):
    """OpenEXR's run-length code: a signed count byte n, then -n literal bytes (n < 0) or one byte
    repeated n + 1 times."""
    out = bytearray()
    at, end = 0, len(data)
    while at < end:
        count = data[at] - 256 if data[at] > 127 else data[at]
        at += 1
        if count < 0:
            out += data[at:at - count]
            at -= count
        else:
            if at >= end:
                raise reader.fail("an RLE run is cut short")
            out += data[at:at + 1] * (count + 1)
            at += 1
        if len(out) > expected:
            raise reader.fail(f"RLE data expands past the {expected} bytes of its chunk")
    return bytes(out)


def _decompress(reader, header, packed, expected, lines):
    """One chunk's bytes, uncompressed: `lines` scanlines of every channel, `expected` bytes."""
    if len(packed) >= expected and header.compression != "none":
        return packed  # OpenEXR stores a chunk raw when compressing would not make it smaller
    compression = header.compression
    if compression == "none":
        raw = packed
    elif compression == "rle":
        raw = _undo_predictor_and_interleave(_rle_expand(reader, packed, expected))
    elif compression in ("zip", "zips"):
        try:
            raw = _undo_predictor_and_interleave(zlib.decompress(packed))
        except zlib.error as failure:
            raise reader.fail(f"zlib: {failure}") from None
    else:  # piz
        try:
            raw = piz.decompress(packed, [(c.dtype.itemsize, header.width) for c in header.channels], lines)
        except piz.PizError as failure:
            raise reader.fail(f"PIZ: {failure}") from None
    if len(raw) != expected:
        raise reader.fail(f"a chunk decodes to {len(raw)} bytes, expected {expected}")
    return raw


def read_channels(path, names=None, data=None, header=None):
    """The pixels of channels `names` (None: all) of the EXR `path`: {name: (height, width) array of the
    file's type, row 0 at the top of the data window}. Raises as read_header does, and
    NativeLibraryRequired for a compression this reader does not decode."""
    if data is None:
        with open(path, "rb") as file:
            data = file.read()
    header = header or read_header(path, data)
    reader = _Reader(str(path), data)
    if header.compression not in LINES_PER_CHUNK:
        readable = ", ".join(LINES_PER_CHUNK)
        raise error(NativeLibraryRequired, f"{path}: compression \"{header.compression}\" is not read by the numpy "
                    f"backend (it reads {readable}); reading this file needs the native library", str(path))
    for channel in header.channels:
        if channel.x_sampling != 1 or channel.y_sampling != 1:
            raise error(NativeLibraryRequired, f"{path}: channel \"{channel.name}\" is subsampled "
                        f"({channel.x_sampling}, {channel.y_sampling}); the numpy backend reads full-resolution "
                        f"channels only", str(path))
    width, height = header.width, header.height
    y_min = header.data_window[1]
    lines_per_chunk = LINES_PER_CHUNK[header.compression]
    chunk_count = (height + lines_per_chunk - 1) // lines_per_chunk
    line_bytes = sum(c.dtype.itemsize for c in header.channels) * width

    reader.at = header.header_end
    offsets = numpy.frombuffer(reader.take(8 * chunk_count), dtype="<u8")
    image = numpy.empty((height, line_bytes), dtype=numpy.uint8)
    filled = numpy.zeros(chunk_count, dtype=bool)
    for offset in offsets:
        reader.at = int(offset)
        y, size = reader.unpack("<ii")
        first = y - y_min
        if first < 0 or first >= height or first % lines_per_chunk:
            raise reader.fail(f"a chunk starts at line {y}, outside the data window or off its {lines_per_chunk}-line "
                              f"grid")
        lines = min(lines_per_chunk, height - first)
        raw = _decompress(reader, header, reader.take(size), lines * line_bytes, lines)
        image[first:first + lines] = numpy.frombuffer(raw, dtype=numpy.uint8).reshape(lines, line_bytes)
        filled[first // lines_per_chunk] = True
    if not filled.all():
        missing = int(numpy.argmin(filled)) * lines_per_chunk + y_min
        raise reader.fail(f"no chunk holds line {missing}")

    # Each scanline holds every channel in file order, `width` samples each.
    wanted = [c.name for c in header.channels] if names is None else list(names)
    planes, start = {}, 0
    for channel in header.channels:
        stop = start + channel.dtype.itemsize * width
        if channel.name in wanted:
            planes[channel.name] = numpy.ascontiguousarray(image[:, start:stop]).view(channel.dtype).reshape(height, width)
        start = stop
    return planes


# ---- writing (what the native writers write: scanline, ZIP, half or float, Perfuse's tags) ----

def _apply_predictor_and_interleave(raw):
    """The inverse of _undo_predictor_and_interleave: even bytes then odd bytes, each as its difference
    (+128) from the byte before (ImfZip.cpp)."""
    values = numpy.frombuffer(raw, dtype=numpy.uint8)
    if values.size == 0:
        return b""
    half = (values.size + 1) // 2
    split = numpy.empty_like(values)
    split[:half] = values[0::2]
    split[half:] = values[1::2]
    out = split.copy()
    out[1:] = split[1:] - split[:-1] + 128  # uint8 arithmetic wraps modulo 256, as the C loop does
    return out.tobytes()


def _attribute(name, kind, value):
    return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value


def encode(planes, names, half, attributes):
    """The bytes of a scanline OpenEXR file, ZIP-compressed (16 lines a chunk): planes (C, H, W) float32
    in `names`' order (stored sorted by name, as OpenEXR requires); half: per channel; attributes:
    {name: str} string attributes (perfuse:ChannelOrder, perfuse:ColorSpace, perfuse:Unit, ...)."""
    channels, height, width = planes.shape
    order = sorted(range(channels), key=lambda c: names[c].encode())
    dtypes = [numpy.dtype("<f2") if half[c] else numpy.dtype("<f4") for c in order]
    channel_list = b"".join(names[c].encode() + b"\0" + struct.pack("<iB3xii", 1 if half[c] else 2, 0, 1, 1)
                            for c in order) + b"\0"
    box = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    header = struct.pack("<ii", MAGIC, 2)
    header += _attribute("channels", "chlist", channel_list)
    header += _attribute("compression", "compression", bytes([COMPRESSIONS.index("zip")]))
    header += _attribute("dataWindow", "box2i", box)
    header += _attribute("displayWindow", "box2i", box)
    header += _attribute("lineOrder", "lineOrder", b"\0")
    header += _attribute("pixelAspectRatio", "float", struct.pack("<f", 1.0))
    header += _attribute("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
    header += _attribute("screenWindowWidth", "float", struct.pack("<f", 1.0))
    for name, text in sorted(attributes.items()):
        header += _attribute(name, "string", text.encode("utf-8"))
    header += b"\0"
    lines = LINES_PER_CHUNK["zip"]
    typed = [planes[c].astype(dtype) for c, dtype in zip(order, dtypes)]
    chunks = []
    for y in range(0, height, lines):
        rows = range(y, min(y + lines, height))
        raw = b"".join(plane[row].tobytes() for row in rows for plane in typed)
        packed = zlib.compress(_apply_predictor_and_interleave(raw), 6)
        chunks.append(struct.pack("<ii", y, len(packed) if len(packed) < len(raw) else len(raw)) +
                      (packed if len(packed) < len(raw) else raw))
    offsets, at = [], len(header) + 8 * len(chunks)
    for chunk in chunks:
        offsets.append(at)
        at += len(chunk)
    return header + struct.pack(f"<{len(offsets)}Q", *offsets) + b"".join(chunks)
