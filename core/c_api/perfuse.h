/* perfuse.h — the stable C ABI of the Perfuse core.
 *
 * Conventions (as in Embree's API):
 * - Objects are opaque handles with create/retain/release; a handle is reference counted and freed
 *   when its count drops to zero. Releasing NULL is a no-op.
 * - Every function that can fail returns a PerfuseError (PERFUSE_OK = 0) and, on failure, sets a
 *   thread-local last error (code and a one-line message naming the file, channel or parameter) that
 *   perfuse_last_error_message() returns, and calls the error callback if one is set.
 * - No C++ exception ever crosses this boundary.
 * - Strings are UTF-8, NUL-terminated. Returned strings are owned by the library: a handle's strings
 *   live as long as the handle, others until the next call on the same thread.
 * - Maps are planar float32: channel c, row y, column x is data[(c * height + y) * width + x].
 *
 * Two libraries export this ABI. libperfuse.so is the whole core (image I/O through OpenImageIO, colour
 * through OpenColorIO, oneTBB threads), for pipeline scripts and the farm. libperfuse_runtime.so is what a
 * host (Blender, Maya, Houdini) loads into its own process: everything here except the colour functions,
 * needing only the C library, libm and the loader (OpenEXR files through a compiled-in reader and writer,
 * std::thread workers, libstdc++ linked in), so it never meets the host's own OpenImageIO, OpenColorIO or
 * oneTBB. docs/hosts_runtime.md says what each holds.
 */
#ifndef PERFUSE_H
#define PERFUSE_H

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32)
#define PERFUSE_API __declspec(dllexport)
#else
#define PERFUSE_API __attribute__((visibility("default")))
#endif

typedef enum PerfuseError {
  PERFUSE_OK = 0,
  PERFUSE_ERROR_INVALID_ARGUMENT = 1,
  PERFUSE_ERROR_FILE_NOT_FOUND = 2,
  PERFUSE_ERROR_FILE_READ = 3,
  PERFUSE_ERROR_FILE_WRITE = 4,
  PERFUSE_ERROR_CHANNEL_NOT_FOUND = 5,
  PERFUSE_ERROR_COLOR_SPACE = 6,
  PERFUSE_ERROR_OUT_OF_MEMORY = 7,
  PERFUSE_ERROR_INTERNAL = 8
} PerfuseError;

typedef enum PerfusePixelType {
  PERFUSE_PIXEL_DEFAULT = 0, /* the file's own type when the map was read, else the format's default */
  PERFUSE_PIXEL_FLOAT = 1,
  PERFUSE_PIXEL_HALF = 2,
  PERFUSE_PIXEL_UINT16 = 3,
  PERFUSE_PIXEL_UINT8 = 4
} PerfusePixelType;

typedef struct PerfuseMapHandle* PerfuseMap;
typedef struct PerfuseRigHandle* PerfuseRig;
typedef struct PerfuseDivergenceHandle* PerfuseDivergence;

typedef void (*PerfuseErrorCallback)(void* user_data, PerfuseError code, const char* message);

/* ---- version and errors ---- */
PERFUSE_API const char* perfuse_version_string(void);
PERFUSE_API void perfuse_version(int* major, int* minor, int* patch);
PERFUSE_API PerfuseError perfuse_last_error(void);
PERFUSE_API const char* perfuse_last_error_message(void);
PERFUSE_API const char* perfuse_error_name(PerfuseError code);
PERFUSE_API void perfuse_set_error_callback(PerfuseErrorCallback callback, void* user_data);
PERFUSE_API PerfuseError perfuse_set_threads(int nthreads); /* 0 = all cores */

/* ---- maps ---- */
/* A zero-filled map; channel_names holds `channels` names (NULL: "R", "G", "B", "A" / "Y" / "C0"...). */
PERFUSE_API PerfuseError perfuse_map_create(int width, int height, int channels,
                                            const char* const* channel_names, PerfuseMap* out_map);
PERFUSE_API void perfuse_map_retain(PerfuseMap map);
PERFUSE_API void perfuse_map_release(PerfuseMap map);
PERFUSE_API int perfuse_map_width(PerfuseMap map);
PERFUSE_API int perfuse_map_height(PerfuseMap map);
PERFUSE_API int perfuse_map_channels(PerfuseMap map);
/* NULL for a NULL map or an index outside [0, channels). */
PERFUSE_API const char* perfuse_map_channel_name(PerfuseMap map, int channel);
PERFUSE_API PerfuseError perfuse_map_set_channel_name(PerfuseMap map, int channel, const char* name);
PERFUSE_API const char* perfuse_map_color_space(PerfuseMap map);
PERFUSE_API PerfuseError perfuse_map_set_color_space(PerfuseMap map, const char* color_space);
PERFUSE_API const char* perfuse_map_unit(PerfuseMap map);
PERFUSE_API PerfuseError perfuse_map_set_unit(PerfuseMap map, const char* unit);
/* The planar float32 pixels (see the layout above); valid while the map lives. */
PERFUSE_API float* perfuse_map_data(PerfuseMap map);

/* Reads an image. channels: NULL for all (channel_count is then ignored), else `channel_count` >= 1
 * names to select, in that order. */
PERFUSE_API PerfuseError perfuse_map_load(const char* path, const char* const* channels, int channel_count,
                                          PerfuseMap* out_map);
/* Reads one quantity ("haemoglobin"): a single-channel file whatever its channel is called, else the
 * channel of that name. The result has one channel named `quantity`. */
PERFUSE_API PerfuseError perfuse_map_load_quantity(const char* path, const char* quantity,
                                                   PerfuseMap* out_map);
/* Writes atomically (a temporary beside `path`, then a rename); format from the extension. A pixel
 * type the format cannot store (uint8 or uint16 in EXR, half in PNG or JPEG) is an INVALID_ARGUMENT
 * error, as is a map with more channels than the format holds (FILE_WRITE). */
PERFUSE_API PerfuseError perfuse_map_save(PerfuseMap map, const char* path, PerfusePixelType pixel_type);

/* ---- colour (libperfuse only: the host runtime libperfuse_runtime leaves these out, since a host
 *      converts colour with its own OpenColorIO) ---- */
/* Transforms the map's colour channels in place — R, G, B by name, or the first three channels not named
 * A when none is named R, G or B — from `from_space` (NULL: the map's tag) to `to_space`
 * and sets the tag. config_path: an OpenColorIO config file; NULL or "" for $OCIO when it is set, else
 * Perfuse's built-in config. */
PERFUSE_API PerfuseError perfuse_color_transform(PerfuseMap map, const char* from_space, const char* to_space,
                                                 const char* config_path);
/* The colour space names of a config, one per line (valid until the next call on this thread); NULL on
 * failure (a missing config file is FILE_NOT_FOUND, a bad one COLOR_SPACE). */
PERFUSE_API const char* perfuse_color_space_names(const char* config_path);

/* ---- the appearance rig (docs/science.md §4; docs/rig.md) ---- */
/* Loads and validates a rig folder (NAME.perfuse/ with rig.json and its EXR maps); the first problem
 * found is the error message. */
PERFUSE_API PerfuseError perfuse_rig_load(const char* folder, PerfuseRig* out_rig);
PERFUSE_API void perfuse_rig_retain(PerfuseRig rig);
PERFUSE_API void perfuse_rig_release(PerfuseRig rig);
PERFUSE_API int perfuse_rig_width(PerfuseRig rig); /* UV resolution of H0 and the output */
PERFUSE_API int perfuse_rig_height(PerfuseRig rig);
PERFUSE_API int perfuse_rig_expression_count(PerfuseRig rig);
/* NULL for an index outside [0, count). */
PERFUSE_API const char* perfuse_rig_expression_name(PerfuseRig rig, int index);
/* The rig's states (exercise, alcohol, ...: per-texel gain maps on the haemoglobin; docs/rig.md "States"),
 * 0 when it has none; a name is NULL for an index outside [0, count). */
PERFUSE_API int perfuse_rig_state_count(PerfuseRig rig);
PERFUSE_API const char* perfuse_rig_state_name(PerfuseRig rig, int index);
/* The rig's manifest as JSON (what rig.json holds, including the host graph "graph": {ops, output});
 * valid while the rig lives. Hosts build their shading nodes from its graph. */
PERFUSE_API const char* perfuse_rig_json(PerfuseRig rig);
/* Haemoglobin for blend-shape weights: names[i] has weight weights[i] (i < count); the neutral takes
 * max(0, 1 - sum), then all are normalised to sum to one (a rig whose rig.json says "blending":
 * "additive", a FACS rig's keys: the weights as given, the neutral 1 - sum, the result clamped at 0). A
 * weight below -1e-6 is an error unless clamp_negative is non-zero (then it counts as 0). The result is width
 * x height x 1 ("haemoglobin"). */
PERFUSE_API PerfuseError perfuse_rig_evaluate(PerfuseRig rig, const char* const* names, const double* weights,
                                              int count, int clamp_negative, PerfuseMap* out_map);
/* perfuse_rig_evaluate with states: state_names[i] at intensity state_intensities[i] (0 ... 1; i <
 * state_count; states not given are 0) multiplies the result by max(0, 1 + sum w_s (G_s - 1)). A name the
 * rig lacks or an intensity outside 0 ... 1 is an error naming it. */
PERFUSE_API PerfuseError perfuse_rig_evaluate_states(PerfuseRig rig, const char* const* names,
                                                     const double* weights, int count,
                                                     const char* const* state_names,
                                                     const double* state_intensities, int state_count,
                                                     int clamp_negative, PerfuseMap* out_map);
/* Any output of the rig's host graph (rig.json "graph"."outputs": "haemoglobin", "melanin", and when the
 * rig has them "albedo", "geometric_haemoglobin", "geometric_albedo") by the core's CPU interpreter of the
 * graph — the reference a host's shading network is compared with. Weights are the graph's raw inputs
 * (negatives count as 0, then Eq 5.1), and state names among them their raw intensities (clamped to
 * 0 ... 1 as a host's graph does); names not given are 0; a name the rig lacks is an error.
 * divergence: a width x height x 1 texel map of the "perfuse_divergence" attribute for the geometric
 * outputs (NULL otherwise). The result is width x height x 1, or x 3 (R, G, B) for the albedo outputs. */
PERFUSE_API PerfuseError perfuse_rig_evaluate_output(PerfuseRig rig, const char* output,
                                                     const char* const* names, const double* weights,
                                                     int count, PerfuseMap divergence, PerfuseMap* out_map);
/* A copy of one of the rig's own maps: "neutral_haemoglobin", "neutral_melanin", "h0" (W x H x 1), "beta"
 * (the fitted coefficient of the geometric model, when the rig has one) or "albedo_lut" (R, G, B, when the
 * rig has one). */
PERFUSE_API PerfuseError perfuse_rig_map(PerfuseRig rig, const char* name, PerfuseMap* out_map);
/* A wheel position (x, y) in the unit disc -> normalised weights over the rig's wheel expressions:
 * *out_neutral, and out_weights[i] for expression i (perfuse_rig_expression_count entries; 0 for extra
 * states, which are not on the wheel). */
PERFUSE_API PerfuseError perfuse_rig_wheel_weights(PerfuseRig rig, double x, double y, double* out_neutral,
                                                   double* out_weights);

/* ---- surface divergence (docs/science.md §5, §6; docs/geometry.md) ---- */
/* Precomputes the divergence operator of a rest (neutral) mesh: rest_xyz holds vertex_count x 3 floats;
 * face_sizes[f] corners per face (>= 3), face_vertices the faces' vertex indices one after another. */
PERFUSE_API PerfuseError perfuse_divergence_create(const float* rest_xyz, int vertex_count,
                                                   const int* face_sizes, int face_count,
                                                   const int* face_vertices,
                                                   PerfuseDivergence* out_divergence);
PERFUSE_API void perfuse_divergence_release(PerfuseDivergence divergence);
/* Per-vertex surface divergence of a deformed frame (vertex_count x 3 floats, the rest's topology)
 * relative to the rest mesh, into out_per_vertex (vertex_count floats). */
PERFUSE_API PerfuseError perfuse_divergence_per_vertex(PerfuseDivergence divergence, const float* xyz,
                                                       int vertex_count, float* out_per_vertex);
/* Gives the rest mesh its UV layout for per-texel bakes: uvs holds uv_count x 2 floats (u right, v up),
 * corner_uvs one UV index per face corner in face order (corner_count = the sum of face_sizes; -1: no
 * UV), rasterised at width x height texels with `padding` texels of gutter around each UV chart. */
PERFUSE_API PerfuseError perfuse_divergence_set_uv_layout(PerfuseDivergence divergence, const float* uvs,
                                                          int uv_count, const int* corner_uvs,
                                                          int corner_count, int width, int height,
                                                          int padding);
/* Per-texel surface divergence of a deformed frame: the per-vertex values interpolated over the UV
 * layout (as `perfuse geo divergence --per texel --method mesh`), a width x height x 1 map named
 * "divergence" (unit "1"); NaN outside the charts and their gutter. */
PERFUSE_API PerfuseError perfuse_divergence_per_texel(PerfuseDivergence divergence, const float* xyz,
                                                      int vertex_count, PerfuseMap* out_map);

/* The geometric model per texel: H = neutral + beta x divergence, where beta and the divergence are
 * finite (the neutral value elsewhere). Three W x H x 1 maps of one size; the result is W x H x 1
 * "haemoglobin" with the neutral's tags (as `perfuse geo eval`). */
PERFUSE_API PerfuseError perfuse_geometric_haemoglobin(PerfuseMap neutral, PerfuseMap beta,
                                                       PerfuseMap divergence, PerfuseMap* out_map);

#ifdef __cplusplus
}
#endif

#endif /* PERFUSE_H */
