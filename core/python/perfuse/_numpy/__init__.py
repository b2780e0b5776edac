"""The numpy backend: the binding's public API in pure Python and numpy, for hosts where no native build of
libperfuse.so fits (another OS or CPU), or with $PERFUSE_BACKEND=numpy. perfuse.backend() says whether it
is in use. Importable beside the native backend too (the tests compare the two on the same inputs).

    exr         an OpenEXR reader (scanline; none, rle, zips, zip, piz; half, float, uint)
    map         Map, load, load_quantity (OpenEXR only; saving needs the native library)
    rig_folder  rig.json and its maps, validated as the core validates them
    rig_graph   the host graph, built as the core builds it
    rig         Rig: evaluate, evaluate_output (through perfuse.host.interpret_graph), wheel_weights
    divergence  Divergence: per-vertex and per-texel surface divergence; geometric_haemoglobin
    uv_raster   the UV raster and the bake of per-vertex values to texels (per_texel)
"""

from .divergence import Divergence, geometric_haemoglobin
from .map import Map, load, load_quantity
from .report import native_required
from .rig import Rig

__all__ = ["Divergence", "Map", "Rig", "color_spaces", "geometric_haemoglobin", "load", "load_quantity"]


def color_spaces(config=None):
    """Needs the native library (OpenColorIO): raises NativeLibraryRequired."""
    raise native_required("perfuse.color_spaces (the colour space names are OpenColorIO's)")
