"""Colour spaces through OpenColorIO (the transform itself is Map.transform)."""

from . import _native
from ._convert import last_error, optional_path_in, text_out


def color_spaces(config=None):
    """The colour space names of an OpenColorIO config file (None: $OCIO, else the built-in config)."""
    if not _native.has("perfuse_color_space_names"):
        raise _native.without_colour("perfuse.color_spaces")
    names = _native.lib.perfuse_color_space_names(optional_path_in(config, "config"))
    if names is None:
        raise last_error(filename=config)
    return [name for name in text_out(names).split("\n") if name]
