"""Map under the native backend: a planar float32 image owned by the library, with zero-copy numpy access.

A Map holds one reference to a PerfuseMap handle. `Map.array` is a numpy view of shape
(channels, height, width) over perfuse_map_data, so array[c, y, x] is data[(c * height + y) * width + x]
(perfuse.h). Each view holds its own reference to the handle, so the pixels stay valid while any view
lives, even after the Map is closed or garbage-collected.
"""

import ctypes
import os

import numpy

from . import _native
from ._convert import check, int_in, optional_path_in, optional_text_in, path_in, text_in, text_out
from ._map_base import FLOAT32, MapBase, PixelType, names_in, pixel_type_in, selection_in

__all__ = ["Map", "PixelType", "load", "load_quantity"]


class _Pixels:
    """The base object of every Map.array view: exposes the pixels and holds a handle reference."""

    def __init__(self, handle, shape):
        address = _native.lib.perfuse_map_data(handle)
        if not address:
            raise RuntimeError("perfuse_map_data returned NULL for a live map")
        _native.lib.perfuse_map_retain(handle)
        self._handle = handle
        self._release = _native.lib.perfuse_map_release  # kept: module globals may be gone at exit
        self.__array_interface__ = {"shape": shape, "typestr": FLOAT32.str, "data": (address, False), "version": 3}

    def __del__(self):
        self._release(self._handle)


class Map(MapBase):
    __doc__ = MapBase.__doc__

    @classmethod
    def _adopt(cls, handle):
        """A Map owning `handle` (one reference, which it releases)."""
        return cls.__new__(cls)._own(handle, _native.lib.perfuse_map_release)

    # ---- construction ----

    @classmethod
    def create(cls, width, height, channel_names):
        """A zero-filled map. channel_names: a sequence of names, or a count for the library's defaults
        (1: "Y"; 2-4: "R", "G", "B", "A"; more: "C0", "C1", ...)."""
        width, height = int_in(width, "width"), int_in(height, "height")
        if isinstance(channel_names, int):
            channels, names = int_in(channel_names, "channel count"), None
        else:
            encoded = names_in(channel_names, "channel_names")
            channels, names = len(encoded), _native.name_array(encoded)
        handle = ctypes.c_void_p()
        check(_native.lib.perfuse_map_create(width, height, channels, names, ctypes.byref(handle)))
        return cls._adopt(handle.value)

    # ---- shape and tags ----

    @property
    def width(self):
        return _native.lib.perfuse_map_width(self._live())

    @property
    def height(self):
        return _native.lib.perfuse_map_height(self._live())

    @property
    def channels(self):
        return _native.lib.perfuse_map_channels(self._live())

    @property
    def channel_names(self):
        """The channel names, a tuple of str in channel order."""
        handle = self._live()
        return tuple(text_out(_native.lib.perfuse_map_channel_name(handle, c)) for c in range(self.channels))

    def set_channel_name(self, channel, name):
        """Renames channel number `channel`; a repeated or empty name is an InvalidArgumentError."""
        check(_native.lib.perfuse_map_set_channel_name(self._live(), int_in(channel, "channel"), text_in(name, "name")))

    @property
    def color_space(self):
        """The colour-space tag: an OpenColorIO space name, "Raw" for data."""
        return text_out(_native.lib.perfuse_map_color_space(self._live()))

    @color_space.setter
    def color_space(self, color_space):
        check(_native.lib.perfuse_map_set_color_space(self._live(), text_in(color_space, "color_space")))

    @property
    def unit(self):
        """The unit tag ("volume fraction", "mm^-1"; "" when none)."""
        return text_out(_native.lib.perfuse_map_unit(self._live()))

    @unit.setter
    def unit(self, unit):
        check(_native.lib.perfuse_map_set_unit(self._live(), text_in(unit, "unit")))

    @property
    def array(self):
        """A zero-copy, writable float32 numpy view (channels, height, width) of the pixels."""
        handle = self._live()
        return numpy.asarray(_Pixels(handle, self.shape))

    # ---- files and colour ----

    def save(self, path, pixel_type="default"):
        """Writes the map atomically; the format follows the extension. pixel_type: "default" (the
        file's own type when read, else the format's), "float", "half", "uint16", "uint8"."""
        code = pixel_type_in(pixel_type)
        check(_native.lib.perfuse_map_save(self._live(), path_in(path), code), filename=os.fspath(path))

    def transform(self, to_space, from_space=None, config=None):
        """Converts the R, G, B channels in place from `from_space` (None: the map's tag) to `to_space`
        and retags the map. config: an OpenColorIO config path; None for $OCIO, else the built-in one."""
        if not _native.has("perfuse_color_transform"):
            raise _native.without_colour(f"Map.transform to \"{to_space}\"")
        check(_native.lib.perfuse_color_transform(
            self._live(), optional_text_in(from_space, "from_space"), text_in(to_space, "to_space"),
            optional_path_in(config, "config")))


def load(path, channels=None):
    """Reads an image file as a Map; channels: None for all, else a sequence of names, in that order."""
    encoded = selection_in(channels)
    names, count = (None, 0) if encoded is None else (_native.name_array(encoded), len(encoded))
    handle = ctypes.c_void_p()
    check(_native.lib.perfuse_map_load(path_in(path), names, count, ctypes.byref(handle)), filename=os.fspath(path))
    return Map._adopt(handle.value)


def load_quantity(path, quantity):
    """Reads one quantity ("haemoglobin"): a single-channel file whatever its channel is called, else
    the channel of that name. The Map has one channel named `quantity`."""
    handle = ctypes.c_void_p()
    check(_native.lib.perfuse_map_load_quantity(path_in(path), text_in(quantity, "quantity"), ctypes.byref(handle)),
          filename=os.fspath(path))
    return Map._adopt(handle.value)
