/* perfuse.h — the stable C ABI of the Perfuse core.
 *
 * Conventions (as in Embree's API):
 * - Objects are opaque handles with create/retain/release; a handle is reference counted and freed
 *   when its count drops to zero. Releasing NULL is a no-op.
 * - Every function that can fail returns a PerfuseError (PERFUSE_OK = 0) and, on failure, sets a
 *   thread-local last error (code and a one-line message naming the file, channel or parameter) that
 *   perfuse_last_error_message() returns, and calls the error callback if one is set.
 * - No C++ exception ever crosses this boundary.
 * - Strings are UTF-8, NUL-terminated. Returned strings and arrays are owned by the library: a handle's
 *   live as long as the handle, others until the next call on the same thread.
 * - Maps are planar float32: channel c, row y, column x is data[(c * height + y) * width + x].
 *
 * Two libraries export this ABI. libperfuse.so is the whole core (image I/O through OpenImageIO, colour
 * through OpenColorIO, oneTBB threads), for pipeline scripts and the farm. libperfuse_runtime.so is what a
 * host (Blender, Maya, Houdini) loads into its own process: everything here except the colour functions,
 * needing only the C library, libm and the loader (OpenEXR files through a compiled-in reader and writer,
 * std::thread workers, libstdc++ linked in), so it never meets the host's own OpenImageIO, OpenColorIO or
 * oneTBB. docs/host_runtime.md says what each holds.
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
 * layout (geometry::texel_divergence, as `perfuse geo divergence --per texel --method mesh`), a
 * width x height x 1 map named "divergence" (unit "1"); NaN outside the charts and their gutter. */
PERFUSE_API PerfuseError perfuse_divergence_per_texel(PerfuseDivergence divergence, const float* xyz,
                                                      int vertex_count, PerfuseMap* out_map);

/* The geometric model per texel: H = neutral + beta x divergence, where beta and the divergence are
 * finite (the neutral value elsewhere). Three W x H x 1 maps of one size; the result is W x H x 1
 * "haemoglobin" with the neutral's tags (as `perfuse geo eval`). */
PERFUSE_API PerfuseError perfuse_geometric_haemoglobin(PerfuseMap neutral, PerfuseMap beta,
                                                       PerfuseMap divergence, PerfuseMap* out_map);

/* ---- frame sequences (perfuse/base/frame_list.h, perfuse/base/sequence.h; docs/host_runtime.md) ----
 * The conventions every per-frame tool shares, one meaning each, so that a host's bake, the farm and the
 * CLI read a frame list, a frame-path pattern and a rerun alike. `option` is the option or parameter named
 * in error messages (NULL: "--frames" for a frame list, "path" for a pattern). */

/* The frames of a frame list, in the order written (a frame listed twice is there twice): "7", "1-150",
 * "1-150x2" (every second frame; also "1-150:2"), "1,3,5-9"; white space allowed around each item.
 * Negative frames ("-5--1") only where allow_negative is non-zero. *out_frames points at *out_count frames
 * (valid until the next call on this thread). An item that is not N, A-B or A-BxSTEP, an empty range, a step
 * below 1, a negative frame where not allowed, an empty list or more than 10,000,000 frames is
 * INVALID_ARGUMENT naming the option, the whole text and the item at fault. */
PERFUSE_API PerfuseError perfuse_frame_list(const char* text, const char* option, int allow_negative,
                                            const int** out_frames, int* out_count);
/* The frame tokens of a path: %d, %0Nd (zero-padded to N = 1 ... 9 digits), a run of N '#' (zero-padded to N;
 * a single # as %d), $F and $FN (Houdini; "$F" before a letter is not a token); %% is a literal %.
 * *out_tokens: how many (0: the path is one file, used as written); *out_digits: the first token's zero
 * padding (0: none). Either may be NULL. A token Perfuse does not read (%4d, %00d, $F0, $F12) is
 * INVALID_ARGUMENT naming the option, the path and what to write instead. */
PERFUSE_API PerfuseError perfuse_frame_pattern(const char* pattern, const char* option, int* out_tokens,
                                               int* out_digits);
/* The path of `frame`: every token of `pattern` replaced by the frame with that token's padding, the sign
 * before the zeros (-7 with %04d: "-007"); a path without a token as written. *out_path is valid until the
 * next call on this thread. Errors as perfuse_frame_pattern. */
PERFUSE_API PerfuseError perfuse_frame_path(const char* pattern, int frame, const char* option,
                                            const char** out_path);
/* `frame` with at least `digits` (0 ... 9) digits, zero-padded, the sign first (-7, 4: "-007"; 0: as it is),
 * for names a tool builds itself ("frame_0007.exr"); *out_text valid until the next call on this thread. */
PERFUSE_API PerfuseError perfuse_padded_frame(int frame, int digits, const char** out_text);

typedef enum PerfuseExistingOutput {
  PERFUSE_EXISTING_REFUSE = 0,    /* an output that exists is an error (nothing is replaced unasked) */
  PERFUSE_EXISTING_OVERWRITE = 1, /* replaced (atomically, by the writer) */
  PERFUSE_EXISTING_SKIP = 2       /* a frame whose outputs all exist is left as it is */
} PerfuseExistingOutput;

typedef enum PerfuseFrameAction { PERFUSE_FRAME_WRITE = 0, PERFUSE_FRAME_SKIP = 1 } PerfuseFrameAction;

/* What to do with each frame of a batch, decided before anything is written: frame i (frames[i], i <
 * frame_count) writes output_counts[i] files, whose paths follow one another in `outputs` (the sum of
 * output_counts entries). Into out_actions (frame_count PerfuseFrameAction values, the caller's array):
 *   REFUSE     an output of any frame that exists is FILE_WRITE "PATH already exists (and N more outputs of
 *              this run): pass OVERWRITE to replace it[ or SKIP to keep it]", naming the first;
 *   OVERWRITE  every frame is WRITE;
 *   SKIP       a frame whose outputs all exist is SKIP; one with only some (an interrupted run) is WRITE,
 *              whole; a frame with no outputs is WRITE.
 * Every output of a frame to write must go into a folder that exists (FILE_WRITE naming both otherwise).
 * overwrite_hint and skip_hint are how the refusal names the ways out: NULL for the CLI's "--overwrite",
 * and for no skip offered. `existing` is a PerfuseExistingOutput passed as int, so that any other value a
 * caller (ctypes, a host) sends is INVALID_ARGUMENT rather than an out-of-range enum. */
PERFUSE_API PerfuseError perfuse_sequence_plan(const int* frames, int frame_count, const int* output_counts,
                                               const char* const* outputs, int existing,
                                               const char* overwrite_hint, const char* skip_hint,
                                               int* out_actions);

#ifdef __cplusplus
}
#endif

#endif /* PERFUSE_H */
