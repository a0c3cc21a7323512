/*
 * clpt — a physically based path tracer for glTF 2.0 scenes, on OpenCL devices.
 *
 * The public C API. Every client (the `clpt` CLI, the viewer, the benchmarks, the tests) goes through
 * it. All state lives in opaque handles; the library has no global state. Each function returns a
 * clpt_status; on failure the handle it was called on (the context, for functions that create a
 * handle) holds a one-line message, read with clpt_*_last_error(), that names what failed and why.
 *
 * Threading: a handle may be used from one thread at a time. Different handles may be used from
 * different threads, except that a renderer and the context it came from must not be used at the
 * same time from different threads — with one exception, clpt_renderer_cancel(), which may be called
 * from any thread (or a signal handler) at any time.
 *
 * Minimal use:
 *
 *   clpt_context ctx;  clpt_context_create(NULL, &ctx);
 *   clpt_scene scene;  clpt_scene_load_file(ctx, "model.glb", &scene);
 *   clpt_renderer_settings rs;  clpt_renderer_settings_default(&rs);
 *   clpt_renderer r;   clpt_renderer_create(ctx, scene, -1, &rs, &r);
 *   clpt_renderer_render(r, 64);
 *   clpt_renderer_save(r, "out.png", NULL);
 *   clpt_renderer_release(r); clpt_scene_release(scene); clpt_context_release(ctx);
 */
#ifndef CLPT_CLPT_H
#define CLPT_CLPT_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#define CLPT_API __declspec(dllexport)
#else
#define CLPT_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---- Status codes ---- */
typedef enum clpt_status {
  CLPT_OK = 0,
  CLPT_ERROR_INVALID_ARGUMENT = 1, /* a NULL handle, bad size, unknown option value */
  CLPT_ERROR_IO = 2,               /* a file could not be opened, read or written */
  CLPT_ERROR_PARSE = 3,            /* a scene or image file is malformed or truncated */
  CLPT_ERROR_UNSUPPORTED = 4,      /* valid input that clpt does not support (e.g. extensionsRequired) */
  CLPT_ERROR_INVALID_SCENE = 5,    /* scene data that cannot be rendered (NaN/Inf, absurd sizes) */
  CLPT_ERROR_NO_DEVICE = 6,        /* no OpenCL platform/device, or none matches the request */
  CLPT_ERROR_DEVICE = 7,           /* an OpenCL call failed */
  CLPT_ERROR_BUILD = 8,            /* the kernels failed to build for the device */
  CLPT_ERROR_OUT_OF_MEMORY = 9,    /* host or device memory exhausted */
  CLPT_ERROR_CANCELLED = 10,       /* clpt_renderer_cancel() stopped the call */
  CLPT_ERROR_INTERNAL = 11         /* a bug in clpt */
} clpt_status;

/* A static English name for a status ("CLPT_ERROR_PARSE"). Never NULL. */
CLPT_API const char* clpt_status_name(clpt_status status);

/* The library version, "MAJOR.MINOR.PATCH". */
CLPT_API const char* clpt_version(void);

/* ---- Opaque handles ---- */
typedef struct clpt_context_t* clpt_context;   /* OpenCL platforms/devices, kernel cache settings */
typedef struct clpt_scene_t* clpt_scene;       /* a loaded, validated, BVH-built scene (host side) */
typedef struct clpt_renderer_t* clpt_renderer; /* a scene on one device with its film */

/* ---- Context ---- */
typedef struct clpt_context_options {
  /* Directory for the on-disk kernel binary cache. NULL: $XDG_CACHE_HOME/clpt or ~/.cache/clpt.
   * "" (empty): no cache. */
  const char* cache_dir;
  /* Developer option: load kernel sources from this directory (the repository's kernels/) instead of
   * the copies embedded in the binary. NULL: $CLPT_KERNEL_DIR if set, else the embedded copies. */
  const char* kernel_dir;
  /* Treat kernel compiler warnings as errors (-Werror). Also enabled by $CLPT_KERNEL_WERROR=1. */
  int kernel_werror;
  /* Let scenes read external buffers and images outside their own folder ("../..", absolute
   * URIs). Default 0: such a URI fails the load with CLPT_ERROR_IO naming the field. */
  int allow_outside_uris;
} clpt_context_options;

/* Fills *options with the defaults (all NULL / 0). */
CLPT_API void clpt_context_options_default(clpt_context_options* options);

/* Creates a context and enumerates the OpenCL platforms and devices. options may be NULL.
 * Succeeds even when no device exists (clpt_device_count() is then 0); on failure *out is NULL. */
CLPT_API clpt_status clpt_context_create(const clpt_context_options* options, clpt_context* out);

/* Releases a context. Scenes and renderers made from it must be released first. NULL is a no-op. */
CLPT_API void clpt_context_release(clpt_context ctx);

/* The message of the last failed call on ctx ("" if none). Valid until the next call on ctx. */
CLPT_API const char* clpt_context_last_error(clpt_context ctx);

/* ---- Devices ---- */
typedef enum clpt_device_type {
  CLPT_DEVICE_CPU = 1,
  CLPT_DEVICE_GPU = 2,
  CLPT_DEVICE_OTHER = 3
} clpt_device_type;

typedef struct clpt_device_info {
  char name[256];             /* CL_DEVICE_NAME */
  char vendor[256];           /* CL_DEVICE_VENDOR */
  char platform[256];         /* CL_PLATFORM_NAME */
  char platform_version[256]; /* CL_PLATFORM_VERSION */
  char driver_version[256];   /* CL_DRIVER_VERSION */
  char opencl_c_version[256]; /* CL_DEVICE_OPENCL_C_VERSION */
  clpt_device_type type;
  uint32_t compute_units;        /* CL_DEVICE_MAX_COMPUTE_UNITS */
  uint64_t global_memory_bytes;  /* CL_DEVICE_GLOBAL_MEM_SIZE */
  uint64_t max_allocation_bytes; /* CL_DEVICE_MAX_MEM_ALLOC_SIZE */
  uint32_t platform_index;       /* index of the platform in the ICD loader's list */
} clpt_device_info;

/* Number of devices over all platforms, in platform then device order. */
CLPT_API clpt_status clpt_device_count(clpt_context ctx, uint32_t* count);

/* Properties of device `index` (0 … count−1). */
CLPT_API clpt_status clpt_device_get_info(clpt_context ctx, uint32_t index, clpt_device_info* info);

/* Picks a device by a user's words: NULL or "" or "default" = the first GPU, else the first CPU;
 * "gpu" / "cpu" = the first device of that kind; a decimal number = that index; anything else = the
 * first device whose name (or platform name) contains the text, case-insensitively.
 * Fails with CLPT_ERROR_NO_DEVICE and a message listing the devices when nothing matches. */
CLPT_API clpt_status clpt_device_select(clpt_context ctx, const char* spec, uint32_t* index);

/* ---- Scenes ---- */
typedef struct clpt_scene_info {
  uint64_t triangle_count;          /* after flattening the node graph and dropping degenerates */
  uint64_t degenerate_triangles;    /* zero-area triangles dropped */
  uint64_t vertex_count;            /* shading vertices */
  uint32_t material_count;
  uint32_t emissive_triangle_count;
  uint32_t has_camera;              /* 1 if the scene file provided the camera in use */
  uint32_t has_sun;                 /* 1 if a KHR_lights_punctual directional light is the sun */
  uint32_t bvh_node_count;          /* binary BVH */
  uint32_t bvh_depth;               /* levels below the root, so the traversal stack size */
  double bvh_build_seconds;         /* wall time of the BVH build (and of the wide collapse) */
  double bvh_sah_cost;              /* SAH cost of the binary tree (traversal cost 1, triangle cost 1) */
  float bounds_min[3], bounds_max[3];
  uint32_t wide_bvh_node_count;     /* the compressed 8-wide BVH (0 when not built: CLPT_BVH=binary) */
  uint32_t wide_bvh_depth;
  uint32_t bvh_layout;              /* what renderers traverse: 0 by device (the wide BVH on CPUs, the
                                       binary one on GPUs; CLPT_BVH unset), 2 binary, 8 wide */
} clpt_scene_info;

/* What the scene uses, each a kernel feature (the kernel is specialised: features a scene lacks are
 * compiled out): "emissive", "sun", "textures", "normal_maps", "alpha_mask", … Index 0…count−1. */
CLPT_API uint32_t clpt_scene_feature_count(clpt_scene scene);
CLPT_API const char* clpt_scene_feature(clpt_scene scene, uint32_t index);

/* Device memory the scene's buffers take, in bytes (before the film). */
typedef struct clpt_scene_memory {
  uint64_t bvh;        /* BVH nodes */
  uint64_t geometry;   /* triangle positions */
  uint64_t shading;    /* per-triangle and per-vertex shading data, materials, emitters, lights */
  uint64_t textures;   /* texels of every mip level and texture descriptors */
  uint32_t texture_count, image_count, camera_count, pad0;
} clpt_scene_memory;
CLPT_API clpt_status clpt_scene_get_memory(clpt_scene scene, clpt_scene_memory* memory);

/* Loads a .gltf or .glb file (the kind is told by its content). Textures are resolved relative to
 * the file. Errors name the file and the field. */
CLPT_API clpt_status clpt_scene_load_file(clpt_context ctx, const char* path, clpt_scene* out);

/* Loads a glTF (JSON) or GLB document from memory. base_dir resolves relative URIs (may be NULL,
 * then only data: URIs and GLB buffers work). name is used in messages (may be NULL). */
CLPT_API clpt_status clpt_scene_load_memory(clpt_context ctx, const void* data, size_t size,
                                            const char* base_dir, const char* name, clpt_scene* out);

/* Loads the built-in default scene: the Cornell box with an emissive ceiling light. */
CLPT_API clpt_status clpt_scene_load_default(clpt_context ctx, clpt_scene* out);

CLPT_API clpt_status clpt_scene_get_info(clpt_scene scene, clpt_scene_info* info);

/* Things the loader skipped or could not honour (one line each, e.g. point primitives, unapplied
 * textures). Returns the number of warnings; clpt_scene_warning(scene, i) is warning i (NULL when i
 * is out of range), valid while the scene lives. */
CLPT_API uint32_t clpt_scene_warning_count(clpt_scene scene);
CLPT_API const char* clpt_scene_warning(clpt_scene scene, uint32_t index);
CLPT_API void clpt_scene_release(clpt_scene scene);

/* ---- Renderers ---- */
typedef struct clpt_renderer_settings {
  uint32_t width, height;     /* film size in pixels (default 512 × 512) */
  uint32_t max_depth;         /* maximum surface interactions per path (default 16) */
  uint32_t seed;              /* decorrelates images; the same seed gives the same image (default 0) */
  float background[3];        /* constant environment radiance, linear RGB (default 0) */
  uint32_t samples_per_launch;/* upper bound on samples per pixel per kernel launch; 0 = automatic
                                 (launches kept to tens of milliseconds on GPUs) */
  uint32_t flags;             /* CLPT_RENDER_* (default CLPT_RENDER_ENERGY_COMPENSATION) */
} clpt_renderer_settings;

/* clpt_renderer_settings.flags */
#define CLPT_RENDER_ENERGY_COMPENSATION 0x1u /* multiple-scattering compensation of the GGX lobes
                                                (off: the single-scattering BRDF of the glTF spec) */
#define CLPT_RENDER_TRANSPARENT 0x2u         /* camera rays that escape add no radiance and alpha 0;
                                                the environment still lights the scene */
#define CLPT_RENDER_INDEPENDENT_SAMPLER 0x4u /* independent random numbers instead of the
                                                low-discrepancy sequence (for comparisons) */
#define CLPT_RENDER_SUN 0x8u                 /* give a scene without a directional light a sun:
                                                the kernel gets sun code, the sun starts dark
                                                (irradiance 0) and clpt_renderer_set_sun lights it */

CLPT_API void clpt_renderer_settings_default(clpt_renderer_settings* settings);

/* Uploads scene to device `device_index` (−1: clpt_device_select(ctx, NULL)), builds (or loads from
 * the cache) the kernel specialised for the scene's features, and allocates a cleared film. */
CLPT_API clpt_status clpt_renderer_create(clpt_context ctx, clpt_scene scene, int32_t device_index,
                                          const clpt_renderer_settings* settings, clpt_renderer* out);
CLPT_API void clpt_renderer_release(clpt_renderer renderer);
CLPT_API const char* clpt_renderer_last_error(clpt_renderer renderer);

/* Renders `samples` more samples per pixel (sample indices continue from the samples already in
 * the film), blocking until done. Returns CLPT_ERROR_CANCELLED if clpt_renderer_cancel() was called:
 * the film then holds every launch that finished (whole sample passes over the image only). */
CLPT_API clpt_status clpt_renderer_render(clpt_renderer renderer, uint32_t samples);

/* Asks a running clpt_renderer_render() to stop after the launch in flight. Async-signal-safe.
 * The request is cleared when the next clpt_renderer_render() starts. */
CLPT_API void clpt_renderer_cancel(clpt_renderer renderer);

/* Clears the film (sample count back to 0). */
CLPT_API clpt_status clpt_renderer_reset(clpt_renderer renderer);

/* Samples per pixel accumulated so far. */
CLPT_API clpt_status clpt_renderer_sample_count(clpt_renderer renderer, uint32_t* samples);

typedef struct clpt_render_stats {
  double kernel_build_seconds;   /* wall time to obtain the program (compile or cache load) */
  int kernel_from_cache;         /* 1 if the program binary came from the on-disk cache */
  double upload_seconds;         /* host-to-device upload of the scene */
  double render_seconds;         /* device time of all clpt_renderer_render() calls so far */
  uint64_t device_bytes_bvh;     /* BVH nodes */
  uint64_t device_bytes_geometry;/* triangle positions */
  uint64_t device_bytes_shading; /* triangle indices, vertices, materials, lights */
  uint64_t device_bytes_film;
  char build_options[1024];      /* the -D options the kernel was built with */
  uint64_t nonfinite_samples;    /* samples whose radiance was NaN or Inf, dropped (as black) since
                                    the film was last cleared; 0 in a healthy render */
  uint64_t device_bytes_textures;/* texture records, mip levels and texels */
  uint64_t launches;             /* kernel launches (passes or row bands of passes) so far */
  double max_launch_seconds;     /* the longest of them after the first pass: adaptive launches
                                    keep it near 0.03 s on GPUs (display watchdogs), 0.25 s on CPUs */
} clpt_render_stats;

CLPT_API clpt_status clpt_renderer_get_stats(clpt_renderer renderer, clpt_render_stats* stats);

/* ---- Cameras ---- */
typedef enum clpt_projection {
  CLPT_PROJECTION_PERSPECTIVE = 0,
  CLPT_PROJECTION_ORTHOGRAPHIC = 1
} clpt_projection;

typedef struct clpt_camera {
  float position[3];          /* world space */
  float forward[3];           /* view direction (normalised when set) */
  float up[3];                /* roughly up: re-orthogonalised against forward when set */
  clpt_projection projection;
  float yfov;                 /* vertical field of view, radians, in (0, pi) (perspective) */
  float ymag;                 /* half the height of the view volume, > 0 (orthographic) */
  float lens_radius;          /* thin lens (perspective): aperture radius in scene units; 0 = pinhole */
  float focus_distance;       /* thin lens: distance of the plane in focus along forward, > 0 */
} clpt_camera;                /* the film's aspect ratio is always the film's width / height (a
                                 glTF aspectRatio is not used: the image size decides) */

/* The scene's cameras: every camera node of the glTF file in scene-graph pre-order (children in
 * file order), or, when the file has none, one camera clpt made to frame the scene. Camera 0 is the
 * one a new renderer starts with. */
CLPT_API uint32_t clpt_scene_camera_count(clpt_scene scene);
CLPT_API clpt_status clpt_scene_get_camera(clpt_scene scene, uint32_t index, clpt_camera* camera);
/* The glTF name of camera `index` (the camera's, else its node's; "" when neither has one). */
CLPT_API const char* clpt_scene_camera_name(clpt_scene scene, uint32_t index);

/* ---- Interactive changes ----
 * The functions below change what a renderer renders without rebuilding its kernel: they are launch
 * parameters, uploaded with each launch, so a change costs microseconds plus the next launch. Every
 * setter clears the film (sample count back to 0) on success; on failure nothing changes. */

/* The camera in use (camera 0 of the scene until clpt_renderer_set_camera). */
CLPT_API clpt_status clpt_renderer_get_camera(clpt_renderer renderer, clpt_camera* camera);

/* Fails with CLPT_ERROR_INVALID_ARGUMENT for non-finite values, a zero forward vector, an up
 * vector parallel to forward, yfov outside (0, pi) or ymag <= 0. */
CLPT_API clpt_status clpt_renderer_set_camera(clpt_renderer renderer, const clpt_camera* camera);

/* The film size in pixels. */
CLPT_API clpt_status clpt_renderer_get_size(clpt_renderer renderer, uint32_t* width, uint32_t* height);

/* Replaces the film by a cleared one of width × height (1 … 32768 a side); the camera keeps its
 * field of view and takes the new aspect ratio. The new film is allocated before the old one is
 * released, so on failure (CLPT_ERROR_OUT_OF_MEMORY, CLPT_ERROR_DEVICE) the old film, size and
 * samples are kept. The scene stays on the device and the kernel is not rebuilt. */
CLPT_API clpt_status clpt_renderer_resize(clpt_renderer renderer, uint32_t width, uint32_t height);

/* Maximum surface interactions per path (as clpt_renderer_settings.max_depth), 0 … 1024. */
CLPT_API clpt_status clpt_renderer_set_max_depth(clpt_renderer renderer, uint32_t max_depth);

/* Constant environment radiance, linear RGB, each finite and >= 0. */
CLPT_API clpt_status clpt_renderer_set_background(clpt_renderer renderer, const float rgb[3]);

typedef struct clpt_sun {
  float direction[3];         /* towards the sun (opposite to the light's travel); normalised when set */
  float irradiance[3];        /* linear RGB irradiance on a surface facing the sun (lux-like units) */
} clpt_sun;

/* The sun: a KHR_lights_punctual directional light of the scene. A scene without one gets a kernel
 * without sun code, so for its renderers both functions fail with CLPT_ERROR_UNSUPPORTED (load a
 * scene with a directional light to have a sun to edit). set: direction non-zero and finite,
 * irradiance finite and >= 0 (0 switches the sun off without rebuilding). */
CLPT_API clpt_status clpt_renderer_get_sun(clpt_renderer renderer, clpt_sun* sun);
CLPT_API clpt_status clpt_renderer_set_sun(clpt_renderer renderer, const clpt_sun* sun);

/* ---- Reading and saving the image ---- */
typedef enum clpt_tonemap {
  CLPT_TONEMAP_CLAMP = 0,    /* "linear": linear, clipped to [0,1] */
  CLPT_TONEMAP_REINHARD = 1, /* x / (1 + x) per channel */
  CLPT_TONEMAP_ACES = 2,     /* Narkowicz's 2015 fit of the ACES filmic curve (RRT + ODT), per channel */
  CLPT_TONEMAP_AGX = 3       /* Troy Sobotka's AgX, base look: inset matrix, log2 encoding from −10 to
                                +6.5 EV around 0.18, sigmoid, outset (host/film/film.cpp) */
} clpt_tonemap;

typedef struct clpt_image_settings {
  float exposure_ev;        /* linear values are scaled by 2^exposure_ev before the curve (default 0) */
  clpt_tonemap tonemap;     /* default CLPT_TONEMAP_CLAMP */
  int transparent;          /* 1: alpha = coverage of geometry; 0: alpha = 1 (default) */
  int premultiplied;        /* 8-bit / PNG only, with transparent: 0 (default) straight alpha, as PNG
                               defines it: colour = the tonemapped, sRGB-encoded unpremultiplied colour
                               (film colour / alpha); 1: that encoded colour × alpha. EXR is always
                               premultiplied (linear colour and alpha = coverage, OpenEXR's rule). */
} clpt_image_settings;

CLPT_API void clpt_image_settings_default(clpt_image_settings* settings);

/* Tonemaps a named curve; parses "linear" (or "clamp"), "reinhard", "aces", "agx". */
CLPT_API clpt_status clpt_tonemap_from_name(const char* name, clpt_tonemap* out);

/* Linear RGBA, the mean over the samples so far, width × height × 4 floats, row 0 at the top. Alpha
 * is the fraction of camera rays that hit geometry. `count` is the number of floats at rgba. */
CLPT_API clpt_status clpt_renderer_read_linear(clpt_renderer renderer, float* rgba, size_t count);

/* The raw film: per pixel radiance sum (rgb), alpha sum and sample count, for merging partial
 * renders. sums: width × height × 4 floats; counts: width × height uint32 (either may be NULL). */
CLPT_API clpt_status clpt_renderer_read_sums(clpt_renderer renderer, float* sums, uint32_t* counts,
                                             size_t pixel_count);

/* Tonemapped 8-bit RGBA: exposure, the curve, then the exact sRGB transfer function. settings may be
 * NULL (defaults). `size` is the number of bytes at rgba (≥ width × height × 4). */
CLPT_API clpt_status clpt_renderer_read_rgba8(clpt_renderer renderer,
                                              const clpt_image_settings* settings, uint8_t* rgba,
                                              size_t size);

/* Saves the image; the format follows the extension: .png (tonemapped 8-bit RGBA, sRGB; alpha as
 * settings->premultiplied says), .exr (linear float RGBA, premultiplied: RGB = radiance sums / n,
 * A = coverage with settings->transparent, else 1), .pfm (linear float RGB, bottom row first as the
 * format defines). */
CLPT_API clpt_status clpt_renderer_save(clpt_renderer renderer, const char* path,
                                        const clpt_image_settings* settings);

/* ---- Environment map (HDRI) and the sun's size ----
 * An equirectangular map lights the scene from every direction and is what escaped rays see
 * (camera rays included); without one they see the constant `background`. Orientation (the one of
 * the project's scenes/INDEX.md, matching Cycles): a world direction (x, y, z) at rotation 0 looks
 * up u = 0.5 + atan2(z, x) / 2π, v = 0.5 + asin(y) / π, image row from the top (1 − v) · height:
 * the image centre is seen along +X, u = 0.75 along +Z, the top row along +Y. Texels are
 * bilinearly filtered; the map is importance-sampled (luminance × sin θ) and combined with BSDF
 * sampling by MIS. */
typedef struct clpt_environment {
  float strength;       /* radiance multiplier, finite and >= 0 (default 1) */
  float rotation_deg;   /* turn of the map about +Y in degrees, right-handed (counter-clockwise
                           seen from above): what is seen along +X at 0 is then seen along
                           (cos R, 0, −sin R) (default 0) */
  int uniform_sampling; /* 1: sample the sphere uniformly instead of by importance (for
                           comparisons; default 0) */
} clpt_environment;

CLPT_API void clpt_environment_default(clpt_environment* env);

/* Loads `path` (a Radiance .hdr or OpenEXR .exr file, told apart by its content) as the
 * environment map; NULL or "" removes the map. Errors name the file: CLPT_ERROR_IO (missing,
 * unreadable), CLPT_ERROR_PARSE (not an HDR/EXR file, corrupt), CLPT_ERROR_INVALID_SCENE (a side of
 * 0 or over 32768 texels, over 2^27 texels). NaN, infinite and negative texel values are set to
 * black with a warning (clpt_renderer_environment_warnings). The first map (or removing the last)
 * rebuilds the kernel; a further map only replaces the buffers. Strength, rotation and sampling
 * stay as set. Clears the film; on failure nothing changes. */
CLPT_API clpt_status clpt_renderer_set_environment_map(clpt_renderer renderer, const char* path);

/* Strength, rotation and sampling of the map (launch parameters: no rebuild). Fails with
 * CLPT_ERROR_INVALID_ARGUMENT for a negative or non-finite strength or a non-finite rotation. */
CLPT_API clpt_status clpt_renderer_set_environment(clpt_renderer renderer, const clpt_environment* env);

/* The settings as last set; *has_map (may be NULL) is 1 while a map is loaded. */
CLPT_API clpt_status clpt_renderer_get_environment(clpt_renderer renderer, clpt_environment* env,
                                                   int* has_map);

/* Warnings of the loaded map, one line each separated by '\n' ("" if none or no map). Valid
 * until the next call on renderer. */
CLPT_API const char* clpt_renderer_environment_warnings(clpt_renderer renderer);

/* Angular DIAMETER of the sun disc in degrees, [0, 90) (Blender's "Angle" of a sun lamp; the real
 * sun is about 0.53). 0 (default, what a KHR_lights_punctual directional light means) is a delta
 * light. Above 0 the sun is a disc of uniform radiance, sampled over its cone and by BSDF rays
 * with MIS, whose irradiance on a surface facing it stays the light's intensity. A launch
 * parameter (no rebuild). Fails with CLPT_ERROR_UNSUPPORTED when the scene has no sun. */
CLPT_API clpt_status clpt_renderer_set_sun_angle(clpt_renderer renderer, float diameter_deg);
CLPT_API clpt_status clpt_renderer_get_sun_angle(clpt_renderer renderer, float* diameter_deg);

/* ---- AOVs and the error estimate (host/api/api_film.cpp) ---- */

/* First-hit AOVs, the inputs a denoiser wants: of the first surface each camera ray sees (through
 * alpha-masked / blended surfaces as the path tracer sees them, with the same sub-pixel jitter):
 *   albedo  3 floats a pixel: Open Image Denoise's albedo for the glTF BRDF, the layers blended:
 *           mix(0.04 + 0.96·base, base, metallic), base = base colour × texture × COLOR_0
 *   normal  3 floats a pixel: the world-space shading normal (normal map applied), turned towards
 *           the camera
 *   depth   1 float a pixel: distance along the camera ray (from the eye, or from the image plane
 *           of an orthographic camera), scene units
 * averaged over the AOV samples of the pixel; a camera ray that hits nothing adds 0 to albedo and
 * normal (so they are weighted by coverage, like a premultiplied colour) and nothing to depth (the
 * mean over the hits; 0 where none hit). */
typedef enum clpt_aov {
  CLPT_AOV_ALBEDO = 0,
  CLPT_AOV_NORMAL = 1,
  CLPT_AOV_DEPTH = 2
} clpt_aov;
#define CLPT_AOV_BIT(aov) (1u << (aov)) /* for the `aovs` masks below */

/* Makes the renderer's AOVs hold at least `samples` samples per pixel of the current camera and
 * film (a changed camera or film size starts them over; samples already there are kept). The
 * first call builds the AOV kernel (cached like the render kernel). Does not touch the film. */
CLPT_API clpt_status clpt_renderer_render_aovs(clpt_renderer renderer, uint32_t samples);

/* Reads one AOV (after clpt_renderer_render_aovs): width × height × 3 floats for albedo and normal,
 * × 1 for depth, row 0 at the top; `count` is the number of floats at out. */
CLPT_API clpt_status clpt_renderer_read_aov(clpt_renderer renderer, clpt_aov aov, float* out,
                                            size_t count);

/* clpt_renderer_save and, for each AOV in the mask `aovs` (rendered with `aov_samples` samples as
 * by clpt_renderer_render_aovs): .exr — extra layers of the same file, channels albedo.R/G/B,
 * normal.X/Y/Z, depth.Z (float32); .png — separate files beside it, NAME.albedo.png (sRGB),
 * NAME.normal.png (n · 0.5 + 0.5, linear), NAME.depth.png (depth / the largest depth, linear;
 * 0 = none); .pfm — NAME.albedo.pfm, NAME.normal.pfm, NAME.depth.pfm (linear floats). */
CLPT_API clpt_status clpt_renderer_save_with_aovs(clpt_renderer renderer, const char* path,
                                                  const clpt_image_settings* settings,
                                                  uint32_t aovs, uint32_t aov_samples);

/* The estimated relative MSE of the image so far (noise only), from two half-films: each call folds
 * the samples rendered since the previous call into the half with fewer samples, so call it between
 * clpt_renderer_render calls (as `clpt render --target-error` does after each batch). With half
 * means a, b (n_a, n_b samples) and full mean m per pixel and channel:
 *   relMSE ≈ mean of ((a − b)² · n_a·n_b / (n_a + n_b)²) / (m² + 0.01)   ((a − b)²/4 for equal halves)
 * *relmse is +inf until both halves have samples. A film that was reset or resized starts the
 * halves over. Biases: host/film/error_estimate.h. */
CLPT_API clpt_status clpt_renderer_estimate_error(clpt_renderer renderer, double* relmse);

/* ---- Several devices and partial renders (host/api/api_multi.cpp) ----
 * A sample is a pure function of (pixel, sample index, dimension) and the film holds sums, so
 * sample ranges rendered on different devices or machines add up to the image of all of them.
 * README.md, "Render farms and several devices", says what is bit-identical. */

/* A renderer over several devices: one context, queue, program, scene copy and film per entry of
 * device_indices (count >= 1; an index may repeat: the same device in two contexts), one host
 * thread per device while rendering. Each render call deals its sample indices in batches of one
 * launch, sized per device (launches of tens of ms on GPUs, ~0.25 s on CPUs, capped at the device's
 * share of what is left) so fast and slow devices finish together; with settings->samples_per_launch
 * set, every batch is that size. The handle works as one from clpt_renderer_create: render,
 * cancel, reset, read, save (AOVs come from the first device), the error estimate, and the
 * interactive setters (applied to every device; a failure on a later device leaves them
 * disagreeing, and rendering fails with CLPT_ERROR_DEVICE until the change is made again).
 * A device whose launch fails (CLPT_ERROR_DEVICE, ...) is dropped: its batch goes to the others, no
 * sample is lost, and clpt_renderer_get_device_stats reports the message (naming the device);
 * clpt_renderer_render fails only when every device has failed. Creation fails when any device
 * fails to build or upload, the message naming it. */
CLPT_API clpt_status clpt_renderer_create_multi(clpt_context ctx, clpt_scene scene,
                                                const uint32_t* device_indices, uint32_t count,
                                                const clpt_renderer_settings* settings,
                                                clpt_renderer* out);

typedef struct clpt_device_stats {
  uint32_t device_index;      /* in the context's device list (0 for clpt_renderer_create's) */
  int failed;                 /* 1: a launch failed; the device takes no more batches */
  uint64_t samples;           /* samples per pixel in the film that this device rendered */
  uint64_t samples_rendered;  /* samples per pixel it finished since the renderer was made */
  uint64_t batches;           /* launches since the renderer was made */
  double busy_seconds;        /* time in those launches; samples_rendered / busy_seconds is its rate */
  char name[256];             /* "device 1 (NAME)", as in messages */
  char error[1024];           /* the failure ("" if none), starting with name */
} clpt_device_stats;

/* Devices of a renderer: 1 for one from clpt_renderer_create, whose stats are its whole film. */
CLPT_API clpt_status clpt_renderer_device_count(clpt_renderer renderer, uint32_t* count);
CLPT_API clpt_status clpt_renderer_get_device_stats(clpt_renderer renderer, uint32_t device,
                                                    clpt_device_stats* stats);

/* The sample index the next clpt_renderer_render starts at (0 for a cleared film; each render
 * advances it by its samples). Setting it keeps the film, so clpt_renderer_set_next_sample(r, I)
 * then clpt_renderer_render(r, J - I) renders exactly the sample indices [I, J). Every setter that
 * clears the film sets it back to 0. */
CLPT_API clpt_status clpt_renderer_set_next_sample(clpt_renderer renderer, uint32_t index);
CLPT_API clpt_status clpt_renderer_get_next_sample(clpt_renderer renderer, uint32_t* index);

/* Writes the film as a partial render (host/film/partial.h: an EXR with float sums R, G, B, A, a
 * uint32 "count" channel and string attributes naming the image: scene hash, settings hash, seed,
 * depth, flags, sample range, samples per launch, device, clpt version). The sample range is
 * [first, next sample) of the renders since the film was last cleared or the next sample set.
 * scene: the scene the renderer was made from (its content hash goes into the file); scene_name:
 * informational, e.g. the path (may be NULL). */
CLPT_API clpt_status clpt_renderer_save_partial(clpt_renderer renderer, clpt_scene scene,
                                                const char* scene_name, const char* path);

typedef struct clpt_merge_result {
  uint32_t width, height;
  uint64_t samples;           /* samples per pixel of the merged image */
  uint32_t sample_begin;      /* the smallest and one past the largest index in any part */
  uint32_t sample_end;
  uint32_t warning_count;     /* gaps (indices in no part) and differently named scenes */
  uint32_t pad0;
  char warnings[2048];        /* the warnings, one a line */
} clpt_merge_result;

/* Reads partial renders paths[0 … count−1], checks that they are parts of one image (same size,
 * seed, depth, flags, scene and settings hashes, else CLPT_ERROR_INVALID_ARGUMENT naming the two
 * files and the field) with disjoint sample ranges (an overlap is CLPT_ERROR_INVALID_ARGUMENT
 * naming both files and the indices; a gap only a warning), adds them in the order of their first
 * sample index and writes `output`: a name ending in ".part.exr" gets the merged partial render
 * (merge further later); else .png / .exr / .pfm as clpt_renderer_save, settings->transparent
 * replaced by the parts' CLPT_RENDER_TRANSPARENT flag. settings and result may be NULL. Errors
 * go to clpt_context_last_error(ctx). */
CLPT_API clpt_status clpt_partials_merge(clpt_context ctx, const char* const* paths, uint32_t count,
                                         const char* output, const clpt_image_settings* settings,
                                         clpt_merge_result* result);

#ifdef __cplusplus
}
#endif

#endif /* CLPT_CLPT_H */
