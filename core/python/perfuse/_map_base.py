"""What both backends' Map share: the pixel-type enum, argument checks, and the methods written in terms
of the others (from_array, shape, repr). perfuse.map is the native Map, perfuse._numpy.map the numpy one;
perfuse.Map is the one perfuse.backend() names. Nothing here touches the C library."""

import enum

import numpy

from ._convert import text_in
from ._handle import OwnedHandle

FLOAT32 = numpy.dtype(numpy.float32)


class PixelType(enum.IntEnum):
    """Mirrors PerfusePixelType: the pixel type written to a file (a Map is float32 in memory)."""

    DEFAULT = 0  # the file's own type when the map was read, else the format's default
    FLOAT = 1
    HALF = 2
    UINT16 = 3
    UINT8 = 4


def pixel_type_in(pixel_type):
    if isinstance(pixel_type, PixelType):
        return pixel_type
    if isinstance(pixel_type, str):
        try:
            return PixelType[pixel_type.upper()]
        except KeyError:
            pass
    choices = ", ".join(repr(member.name.lower()) for member in PixelType)
    raise ValueError(f"pixel_type must be one of {choices} or a PixelType, got {pixel_type!r}")


def names_in(names, parameter):
    """A sequence of channel names as a list of UTF-8 bytes (a lone str is refused, not split)."""
    if isinstance(names, (str, bytes)):
        raise TypeError(f"{parameter} must be a sequence of names, not one string: use [{names!r}]")
    return [text_in(name, parameter) for name in names]


def selection_in(channels):
    """load()'s `channels` argument: None for all, else a non-empty list of names as UTF-8 bytes."""
    if channels is None:
        return None
    encoded = names_in(channels, "channels")
    if not encoded:
        raise ValueError("channels must name at least one channel (None reads them all)")
    return encoded


class MapBase(OwnedHandle):
    """A planar float32 image: channels × height × width, channel names, colour-space and unit tags.

    Make one with Map.create, Map.from_array, perfuse.load or perfuse.load_quantity. close() (or a
    `with` block) releases it now; otherwise it is released when garbage-collected.
    """

    _what = "perfuse.Map"

    def __init__(self, *args, **kwargs):
        raise TypeError("make a Map with Map.create, Map.from_array, perfuse.load or perfuse.load_quantity")

    @classmethod
    def from_array(cls, array, channel_names=None, color_space="Raw"):
        """A map holding a copy of `array`: floating point, shape (channels, height, width) or
        (height, width) for one channel. channel_names: one per channel (None: create's defaults)."""
        source = numpy.asarray(array)
        if not numpy.issubdtype(source.dtype, numpy.floating):
            raise TypeError(f"array must hold floating-point values, not {source.dtype}")
        if source.ndim == 2:
            source = source[numpy.newaxis]
        elif source.ndim != 3:
            raise ValueError(f"array must have shape (channels, height, width) or (height, width), got {source.shape}")
        channels, height, width = source.shape
        if channel_names is None:
            channel_names = channels
        elif isinstance(channel_names, int) or len(channel_names) != channels:
            raise ValueError(f"channel_names must hold {channels} names, one per channel, got {channel_names!r}")
        result = cls.create(width, height, channel_names)
        try:
            numpy.copyto(result.array, source, casting="same_kind")
            result.color_space = color_space
        except BaseException:
            result.close()
            raise
        return result

    @property
    def shape(self):
        """(channels, height, width), the shape of .array."""
        return (self.channels, self.height, self.width)

    def __repr__(self):
        if self.closed:
            return "<perfuse.Map closed>"
        return (f"<perfuse.Map {self.width}x{self.height} channels={','.join(self.channel_names)} "
                f"color_space={self.color_space!r} unit={self.unit!r}>")
