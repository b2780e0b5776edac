"""Map under the numpy backend: the same planar float32 image, held by numpy, and read from OpenEXR files
by perfuse._numpy.exr as the native library reads them through OpenImageIO (core/src/image/io.cpp):
the same channel order, pixel values, colour-space and unit tags.

Map.array is the map's own float32 array (channels, height, width), so views stay valid after close(),
as they do under the native backend. Saving writes OpenEXR (exr.encode); colour transforms need the
native library.
"""

import os

import numpy

from . import exr
from .report import error, native_required
from .._convert import int_in, path_in, text_in
from .._map_base import MapBase, PixelType, names_in, pixel_type_in, selection_in
from ..errors import ChannelNotFoundError, FileReadError, FileWriteError, InvalidArgumentError, MissingFileError

__all__ = ["Map", "PixelType", "load", "load_quantity", "read_file_info"]

# OpenImageIO's attribute names (perfuse/image/io.h).
COLOR_SPACE_ATTRIBUTE = "perfuse:ColorSpace"
UNIT_ATTRIBUTE = "perfuse:Unit"
CHANNEL_ORDER_ATTRIBUTE = "perfuse:ChannelOrder"


def _release_nothing(store):
    pass  # numpy frees the pixels when the last view goes


class _Store:
    """What a numpy Map holds: pixels and tags."""

    def __init__(self, pixels, names, color_space="Raw", unit="", file_half=None):
        self.pixels, self.names, self.color_space, self.unit = pixels, list(names), color_space, unit
        self.file_half = file_half  # per channel, whether the file it was read from stored it as half


def default_channel_names(count):
    """perfuse_map_create's names for `count` channels: "Y"; "R", "G"(, "B"(, "A")); "C0", "C1", ..."""
    if count == 1:
        return ["Y"]
    if 2 <= count <= 4:
        return ["R", "G", "B", "A"][:count]
    return [f"C{c}" for c in range(count)]


def check_channel_names(names):
    """The core Map's rule: at least one name, none empty, none twice."""
    if not names:
        raise error(InvalidArgumentError, "a map needs at least one channel")
    seen = set()
    for name in names:
        if not name:
            raise error(InvalidArgumentError, "channel names must not be empty")
        if name in seen:
            raise error(InvalidArgumentError, f"channel name \"{name}\" appears twice")
        seen.add(name)


class Map(MapBase):
    __doc__ = MapBase.__doc__

    @classmethod
    def _adopt(cls, store):
        return cls.__new__(cls)._own(store, _release_nothing)

    @classmethod
    def _of(cls, pixels, names, color_space="Raw", unit=""):
        """A Map holding `pixels` ((C, H, W) float32, C-contiguous: not copied)."""
        return cls._adopt(_Store(pixels, names, color_space, unit))

    @classmethod
    def create(cls, width, height, channel_names):
        """A zero-filled map. channel_names: a sequence of names, or a count for the library's defaults
        (1: "Y"; 2-4: "R", "G", "B", "A"; more: "C0", "C1", ...)."""
        width, height = int_in(width, "width"), int_in(height, "height")
        if isinstance(channel_names, int):
            count = int_in(channel_names, "channel count")
            if count <= 0:
                raise error(InvalidArgumentError, "channels must be positive")
            names = default_channel_names(count)
        else:
            names = [name.decode("utf-8") for name in names_in(channel_names, "channel_names")]
            if not names:
                raise error(InvalidArgumentError, "channels must be positive")
        if width <= 0 or height <= 0:
            raise error(InvalidArgumentError, f"map size must be positive, got {width} x {height}")
        check_channel_names(names)
        return cls._of(numpy.zeros((len(names), height, width), dtype=numpy.float32), names)

    @property
    def width(self):
        return self._live().pixels.shape[2]

    @property
    def height(self):
        return self._live().pixels.shape[1]

    @property
    def channels(self):
        return self._live().pixels.shape[0]

    @property
    def channel_names(self):
        """The channel names, a tuple of str in channel order."""
        return tuple(self._live().names)

    def set_channel_name(self, channel, name):
        """Renames channel number `channel`; a repeated or empty name is an InvalidArgumentError."""
        store, channel, name = self._live(), int_in(channel, "channel"), text_in(name, "name").decode("utf-8")
        if not 0 <= channel < len(store.names):
            raise error(InvalidArgumentError, f"channel index {channel} is out of range (the map has {len(store.names)})")
        if not name:
            raise error(InvalidArgumentError, "channel names must not be empty")
        if name in store.names and store.names.index(name) != channel:
            raise error(InvalidArgumentError, f"channel name \"{name}\" is already used")
        store.names[channel] = name

    @property
    def color_space(self):
        """The colour-space tag: an OpenColorIO space name, "Raw" for data."""
        return self._live().color_space

    @color_space.setter
    def color_space(self, color_space):
        store = self._live()
        store.color_space = text_in(color_space, "color_space").decode("utf-8")

    @property
    def unit(self):
        """The unit tag ("volume fraction", "mm^-1"; "" when none)."""
        return self._live().unit

    @unit.setter
    def unit(self, unit):
        store = self._live()
        store.unit = text_in(unit, "unit").decode("utf-8")

    @property
    def array(self):
        """The map's own writable float32 numpy array (channels, height, width) (no copy)."""
        return self._live().pixels

    def save(self, path, pixel_type="default"):
        """Writes the map atomically (beside, then renamed) as OpenEXR — the one format the numpy backend
        writes — scanline, ZIP, with the tags the native writers store (channel order, colour space, unit),
        so either backend reads it back the same. pixel_type: "default" (the file's own type when read,
        else float), "float" or "half"; other formats and types need the native library."""
        code = pixel_type_in(pixel_type)
        store, path = self._live(), os.fspath(path)
        if not path.lower().endswith(".exr"):
            raise native_required(f"Map.save ({path}): the numpy backend writes OpenEXR (.exr) only")
        if code not in (PixelType.DEFAULT, PixelType.FLOAT, PixelType.HALF):
            raise error(InvalidArgumentError, f"{path}: openexr cannot store {pixel_type} pixels (EXR: half or float)")
        count = len(store.names)
        if code == PixelType.DEFAULT:
            half = list(store.file_half) if store.file_half and len(store.file_half) == count else [False] * count
        else:
            half = [code == PixelType.HALF] * count
        attributes = {COLOR_SPACE_ATTRIBUTE: store.color_space}
        if not any("," in name for name in store.names):
            attributes[CHANNEL_ORDER_ATTRIBUTE] = ",".join(store.names)
        if store.unit:
            attributes[UNIT_ATTRIBUTE] = store.unit
        data = exr.encode(numpy.ascontiguousarray(store.pixels, dtype=numpy.float32), store.names, half, attributes)
        folder = os.path.dirname(path) or "."
        if not os.path.isdir(folder):
            raise error(FileWriteError, f"cannot write {path}: folder {folder} does not exist")
        temporary = os.path.join(folder, f".{os.path.basename(path)}.tmp-{os.getpid()}.exr")
        try:
            with open(temporary, "wb") as stream:
                stream.write(data)
            os.replace(temporary, path)
        except OSError as failure:
            if os.path.exists(temporary):
                os.remove(temporary)
            raise error(FileWriteError, f"cannot write {path}: {failure.strerror or failure}") from None

    def transform(self, to_space, from_space=None, config=None):
        """Needs the native library (colour is OpenColorIO's): raises NativeLibraryRequired."""
        self._live()
        raise native_required(f"Map.transform to \"{to_space}\" (colour transforms are OpenColorIO's)")


# ---- reading (io.cpp's read_file_info / read_map / read_quantity) ----

# OpenImageIO's order for the channels of an EXR layer (src/openexr.imageio/exrinput.cpp, 2.4):
# reserved names first in this order, then the rest by name; "X" with "Y" or "Z" in a layer is a vector.
_SPECIAL = ("R", "Red", "G", "Green", "B", "Blue", "Y", "real", "imag", "A", "Alpha", "AR", "RA", "AG", "GA",
            "AB", "BA", "Z", "Depth", "Zback")
_SPECIAL_XYZ = ("R", "Red", "G", "Green", "B", "Blue", "X", "Y", "Z", "real", "imag", "A", "Alpha", "AR", "RA",
                "AG", "GA", "AB", "BA", "Depth", "Zback")


def _split_layer(name):
    dot = name.rfind(".")
    return ("", name) if dot < 0 else (name[:dot + 1], name[dot + 1:])


def oiio_channel_order(names):
    """The EXR channel names (file order) in the order OpenImageIO presents them."""
    split = [_split_layer(name) for name in names]
    suffixes_by_layer = {}
    for layer, suffix in split:
        suffixes_by_layer.setdefault(layer, set()).add(suffix.lower())
    order = []
    for name, (layer, suffix) in zip(names, split):
        present = suffixes_by_layer[layer]
        special = _SPECIAL_XYZ if "x" in present and ("y" in present or "z" in present) else _SPECIAL
        rank = next((i for i, s in enumerate(special) if s.lower() == suffix.lower()), 10000)
        order.append(((layer, rank, suffix), name))
    return [name for _, name in sorted(order)]


class FileInfo:
    """What io.h's FileInfo holds that the binding uses: size, channels in the map's order (the written
    order when the file records it), pixel types, tags; and the EXR header behind it."""

    def __init__(self, path, header):
        self.path, self.header = path, header
        self.width, self.height = header.width, header.height
        by_name = {channel.name: channel for channel in header.channels}
        names = oiio_channel_order(list(by_name))
        written = header.string(CHANNEL_ORDER_ATTRIBUTE)
        if written:
            order = written.split(",")
            if sorted(order) == sorted(names) and len(set(names)) == len(names):
                names = order
        self.channel_names = names
        self.pixel_types = [by_name[name].pixel_type for name in names]
        self.color_space = self._guess_color_space(header, len(names))
        self.unit = header.string(UNIT_ATTRIBUTE) or ""

    @staticmethod
    def _guess_color_space(header, channel_count):
        tagged = header.string(COLOR_SPACE_ATTRIBUTE)
        if tagged:
            return tagged
        if channel_count == 1:
            return "Raw"
        oiio_space = header.string("oiio:ColorSpace") or "Linear"  # OpenImageIO's EXR default
        return "Linear Rec.709" if oiio_space in ("Linear", "linear") else oiio_space


_SIGNATURES = ((b"\x89PNG\r\n\x1a\n", "PNG"), (b"II*\0", "TIFF"), (b"MM\0*", "TIFF"), (b"\xff\xd8\xff", "JPEG"))


def _read_bytes(path):
    name = os.fsdecode(os.fspath(path))
    path_in(path)
    if not os.path.exists(name):
        raise error(MissingFileError, f"{name}: no such file", name)
    if os.path.isdir(name):
        raise error(FileReadError, f"{name}: is a directory, expected an image file", name)
    try:
        with open(name, "rb") as file:
            data = file.read()
    except OSError as failure:
        raise error(FileReadError, f"{name}: cannot read image: {failure.strerror}", name) from None
    if data[:4] != b"\x76\x2f\x31\x01":
        kind = next((kind for signature, kind in _SIGNATURES if data.startswith(signature)), None)
        if kind is not None:
            raise native_required(f"reading {name} (a {kind} file: the numpy backend reads OpenEXR only)")
        raise error(FileReadError, f"{name}: cannot read image: not an OpenEXR file (the numpy backend reads "
                    f"OpenEXR only)", name)
    return name, data


def read_file_info(path):
    """The FileInfo of the EXR `path`, without decoding its pixels."""
    name, data = _read_bytes(path)
    return FileInfo(name, exr.read_header(name, data))


def _as_float32(plane, pixel_type):
    """A file plane as OpenImageIO converts it to float: half and float exactly; uint32 scaled to [0, 1]
    (OpenImageIO's rule for integer types, value / (2^32 - 1))."""
    if pixel_type == "uint":
        return (plane.astype(numpy.float64) * (1.0 / 4294967295.0)).astype(numpy.float32)
    return plane.astype(numpy.float32)


def _read_map(path, channels=None):
    name, data = _read_bytes(path)
    header = exr.read_header(name, data)
    info = FileInfo(name, header)
    wanted = info.channel_names if channels is None else list(channels)
    for channel in wanted:
        if channel not in info.channel_names:
            raise error(ChannelNotFoundError, f"{name}: no channel \"{channel}\" (the file has: "
                        f"{', '.join(info.channel_names)})", name)
    check_channel_names(wanted)
    planes = exr.read_channels(name, set(wanted), data, header)
    pixels = numpy.empty((len(wanted), info.height, info.width), dtype=numpy.float32)
    for c, channel in enumerate(wanted):
        pixels[c] = _as_float32(planes[channel], info.pixel_types[info.channel_names.index(channel)])
    result = Map._of(pixels, wanted, info.color_space, info.unit)
    result._live().file_half = [info.pixel_types[info.channel_names.index(c)] == "half" for c in wanted]
    return result


def load(path, channels=None):
    """Reads an OpenEXR file as a Map; channels: None for all, else a sequence of names, in that order."""
    encoded = selection_in(channels)
    return _read_map(path, None if encoded is None else [name.decode("utf-8") for name in encoded])


def load_quantity(path, quantity):
    """Reads one quantity ("haemoglobin"): a single-channel file whatever its channel is called, else
    the channel of that name (case-insensitive). The Map has one channel named `quantity`."""
    quantity = text_in(quantity, "quantity").decode("utf-8")
    info = read_file_info(path)
    if len(info.channel_names) == 1:
        channel = info.channel_names[0]
    else:
        matches = [name for name in info.channel_names if name.lower() == quantity.lower()]
        if not matches:
            raise error(ChannelNotFoundError, f"{info.path}: no channel \"{quantity}\" (the file has: "
                        f"{', '.join(info.channel_names)}); expected a single-channel file or a channel of that name",
                        info.path)
        channel = matches[-1]
    result = _read_map(path, [channel])
    result.set_channel_name(0, quantity)
    return result
