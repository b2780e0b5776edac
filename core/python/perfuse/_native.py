"""The ctypes declarations of every symbol in core/c_api/perfuse.h: the only module that knows them.

C types: enums (PerfuseError, PerfusePixelType, PerfuseExistingOutput, PerfuseFrameAction) are c_int;
PerfuseMap is c_void_p (a handle, as an int or None); strings are c_char_p (bytes in, bytes or None out); `const char* const*` is
POINTER(c_char_p); `float*` pixels are c_void_p so the address can be handed to numpy.
"""

from ctypes import CFUNCTYPE, POINTER, c_char_p, c_double, c_float, c_int, c_void_p

from ._library import load_library

Status = c_int  # PerfuseError
PixelTypeCode = c_int  # PerfusePixelType
MapHandle = c_void_p  # PerfuseMap
RigHandle = c_void_p  # PerfuseRig
DivergenceHandle = c_void_p  # PerfuseDivergence
NameArray = POINTER(c_char_p)  # const char* const*

# typedef void (*PerfuseErrorCallback)(void* user_data, PerfuseError code, const char* message);
ErrorCallback = CFUNCTYPE(None, c_void_p, Status, c_char_p)

# name: (restype, argtypes), in the order of perfuse.h.
SIGNATURES = {
    # version and errors
    "perfuse_version_string": (c_char_p, []),
    "perfuse_version": (None, [POINTER(c_int), POINTER(c_int), POINTER(c_int)]),
    "perfuse_last_error": (Status, []),
    "perfuse_last_error_message": (c_char_p, []),
    "perfuse_error_name": (c_char_p, [Status]),
    "perfuse_set_error_callback": (None, [ErrorCallback, c_void_p]),
    "perfuse_set_threads": (Status, [c_int]),
    # maps
    "perfuse_map_create": (Status, [c_int, c_int, c_int, NameArray, POINTER(MapHandle)]),
    "perfuse_map_retain": (None, [MapHandle]),
    "perfuse_map_release": (None, [MapHandle]),
    "perfuse_map_width": (c_int, [MapHandle]),
    "perfuse_map_height": (c_int, [MapHandle]),
    "perfuse_map_channels": (c_int, [MapHandle]),
    "perfuse_map_channel_name": (c_char_p, [MapHandle, c_int]),
    "perfuse_map_set_channel_name": (Status, [MapHandle, c_int, c_char_p]),
    "perfuse_map_color_space": (c_char_p, [MapHandle]),
    "perfuse_map_set_color_space": (Status, [MapHandle, c_char_p]),
    "perfuse_map_unit": (c_char_p, [MapHandle]),
    "perfuse_map_set_unit": (Status, [MapHandle, c_char_p]),
    "perfuse_map_data": (c_void_p, [MapHandle]),
    "perfuse_map_load": (Status, [c_char_p, NameArray, c_int, POINTER(MapHandle)]),
    "perfuse_map_load_quantity": (Status, [c_char_p, c_char_p, POINTER(MapHandle)]),
    "perfuse_map_save": (Status, [MapHandle, c_char_p, PixelTypeCode]),
    # colour
    "perfuse_color_transform": (Status, [MapHandle, c_char_p, c_char_p, c_char_p]),
    "perfuse_color_space_names": (c_char_p, [c_char_p]),
    # the appearance rig
    "perfuse_rig_load": (Status, [c_char_p, POINTER(RigHandle)]),
    "perfuse_rig_retain": (None, [RigHandle]),
    "perfuse_rig_release": (None, [RigHandle]),
    "perfuse_rig_width": (c_int, [RigHandle]),
    "perfuse_rig_height": (c_int, [RigHandle]),
    "perfuse_rig_expression_count": (c_int, [RigHandle]),
    "perfuse_rig_expression_name": (c_char_p, [RigHandle, c_int]),
    "perfuse_rig_state_count": (c_int, [RigHandle]),
    "perfuse_rig_state_name": (c_char_p, [RigHandle, c_int]),
    "perfuse_rig_json": (c_char_p, [RigHandle]),
    "perfuse_rig_evaluate": (Status, [RigHandle, NameArray, POINTER(c_double), c_int, c_int, POINTER(MapHandle)]),
    "perfuse_rig_evaluate_states": (Status, [RigHandle, NameArray, POINTER(c_double), c_int, NameArray,
                                             POINTER(c_double), c_int, c_int, POINTER(MapHandle)]),
    "perfuse_rig_evaluate_output": (Status, [RigHandle, c_char_p, NameArray, POINTER(c_double), c_int, MapHandle,
                                             POINTER(MapHandle)]),
    "perfuse_rig_map": (Status, [RigHandle, c_char_p, POINTER(MapHandle)]),
    "perfuse_rig_wheel_weights": (Status, [RigHandle, c_double, c_double, POINTER(c_double), POINTER(c_double)]),
    # surface divergence
    "perfuse_divergence_create": (Status, [POINTER(c_float), c_int, POINTER(c_int), c_int, POINTER(c_int),
                                           POINTER(DivergenceHandle)]),
    "perfuse_divergence_release": (None, [DivergenceHandle]),
    "perfuse_divergence_per_vertex": (Status, [DivergenceHandle, POINTER(c_float), c_int, POINTER(c_float)]),
    "perfuse_divergence_set_uv_layout": (Status, [DivergenceHandle, POINTER(c_float), c_int, POINTER(c_int), c_int,
                                                  c_int, c_int, c_int]),
    "perfuse_divergence_per_texel": (Status, [DivergenceHandle, POINTER(c_float), c_int, POINTER(MapHandle)]),
    "perfuse_geometric_haemoglobin": (Status, [MapHandle, MapHandle, MapHandle, POINTER(MapHandle)]),
    # frame sequences
    "perfuse_frame_list": (Status, [c_char_p, c_char_p, c_int, POINTER(POINTER(c_int)), POINTER(c_int)]),
    "perfuse_frame_pattern": (Status, [c_char_p, c_char_p, POINTER(c_int), POINTER(c_int)]),
    "perfuse_frame_path": (Status, [c_char_p, c_int, c_char_p, POINTER(c_char_p)]),
    "perfuse_padded_frame": (Status, [c_int, c_int, POINTER(c_char_p)]),
    "perfuse_sequence_plan": (Status, [POINTER(c_int), c_int, POINTER(c_int), NameArray, c_int, c_char_p, c_char_p,
                                       POINTER(c_int)]),
}

# In libperfuse.so only: the host runtime (libperfuse_runtime.so, docs/host_runtime.md) leaves colour to
# the host's own OpenColorIO. Without them the library still loads; Map.transform and color_spaces say so.
OPTIONAL = frozenset({"perfuse_color_transform", "perfuse_color_space_names"})


def _declare(library):
    missing = [name for name in SIGNATURES if name not in OPTIONAL and not hasattr(library, name)]
    if missing:
        raise ImportError(
            f"{library._name} lacks {', '.join(missing)} from perfuse.h: it is an older or partial build; "
            "rebuild it (`make build`) or point PERFUSE_LIBRARY at a current one"
        )
    for name, (restype, argtypes) in SIGNATURES.items():
        if name in OPTIONAL and not hasattr(library, name):
            continue
        function = getattr(library, name)
        function.restype = restype
        function.argtypes = argtypes
    return library


lib = _declare(load_library())


def has(name):
    """Whether the loaded library exports `name` (one of OPTIONAL; the others it must have)."""
    return hasattr(lib, name)


def without_colour(what):
    """The error for a colour function the loaded library does not have (the host runtime)."""
    from .errors import NativeLibraryRequired

    return NativeLibraryRequired(f"{what}: {lib._name} has no colour functions (it is the host runtime, which "
                                 f"leaves colour to the host's OpenColorIO); load libperfuse.so for them")


def name_array(names):
    """A `const char* const*` holding `names` (a list of bytes); the result keeps them alive."""
    return (c_char_p * len(names))(*names)
