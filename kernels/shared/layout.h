/*
 * kernels/shared/layout.h — the one definition of everything that crosses the host/device boundary.
 *
 * Included by the C++ host (host/…) and by the OpenCL C kernels (kernels/…). Rules (DESIGN.md):
 *  - only fixed-size 32-bit scalars and 16-byte vectors (CLPT_FLOAT4 / CLPT_UINT4); never float3,
 *    whose size differs between the two sides;
 *  - explicit padding fields, every struct a multiple of 16 bytes;
 *  - buffers refer to each other by uint index, never by pointer;
 *  - after each struct the host static_asserts sizeof and offsetof; tests/unit/test_layout.cpp runs
 *    a kernel (kernels/tests/layout_query.cl) that writes the device's view back for comparison.
 */
#ifndef CLPT_SHARED_LAYOUT_H
#define CLPT_SHARED_LAYOUT_H

#ifdef __OPENCL_C_VERSION__
/* ---- OpenCL C side ---- */
typedef float4 clpt_float4;
typedef uint4 clpt_uint4;
typedef uint clpt_uint;
typedef int clpt_int;
typedef float clpt_float;
#define CLPT_LAYOUT_ASSERT(cond, msg)
#else
/* ---- C++ host side ---- */
#include <cstddef>
#include <cstdint>
struct alignas(16) clpt_float4 {
  float x, y, z, w;
};
struct alignas(16) clpt_uint4 {
  uint32_t x, y, z, w;
};
typedef uint32_t clpt_uint;
typedef int32_t clpt_int;
typedef float clpt_float;
#define CLPT_LAYOUT_ASSERT(cond, msg) static_assert(cond, msg)
#endif

#define CLPT_CHECK_SIZE(T, n) CLPT_LAYOUT_ASSERT(sizeof(T) == (n), #T " must be " #n " bytes")
#define CLPT_CHECK_OFFSET(T, f, n) \
  CLPT_LAYOUT_ASSERT(offsetof(T, f) == (n), #T "." #f " must be at offset " #n)

/* ---- constants ---- */
#define CLPT_INVALID_INDEX 0xffffffffu

/* Material flags (Material.flags). */
#define CLPT_MATERIAL_DOUBLE_SIDED 0x1u
#define CLPT_MATERIAL_EMISSIVE 0x2u
#define CLPT_MATERIAL_ALPHA_MASK 0x4u  /* alphaMode MASK: visible where alpha >= alpha_cutoff */
#define CLPT_MATERIAL_ALPHA_BLEND 0x8u /* alphaMode BLEND: a hit is kept with probability alpha */

/* Feature bits (SceneFeatures): each turns into a -D CLPT_HAS_… option for the kernel build, so a scene
 * that needs nothing of a feature gets a kernel without that code (host/scene/pack.cpp,
 * feature_defines). */
#define CLPT_FEATURE_EMISSIVE_TRIANGLES 0x1u
#define CLPT_FEATURE_SUN 0x2u
#define CLPT_FEATURE_VERTEX_NORMALS 0x4u
#define CLPT_FEATURE_TEXTURES 0x8u       /* some material samples a texture (TEXCOORD_0 present) */
#define CLPT_FEATURE_NORMAL_MAPS 0x10u   /* some material has a normalTexture (tangents present) */
#define CLPT_FEATURE_VERTEX_COLORS 0x20u /* COLOR_0 present */
#define CLPT_FEATURE_ALPHA_MASK 0x40u    /* some material is alphaMode MASK */
#define CLPT_FEATURE_ALPHA_BLEND 0x80u   /* some material is alphaMode BLEND */
#define CLPT_FEATURE_SINGLE_SIDED 0x100u /* some material is single-sided (back faces invisible) */
#define CLPT_FEATURE_TEXCOORD_1 0x200u   /* some texture reads TEXCOORD_1 */
#define CLPT_FEATURE_ENVIRONMENT 0x400u  /* an HDRI environment map (set on the renderer) */
#define CLPT_FEATURE_PUNCTUAL 0x800u     /* KHR_lights_punctual point / spot lights */
#define CLPT_FEATURE_SPECULAR 0x1000u    /* some material's dielectric layer is not the default
                                            F0 = 0.04, F90 = 1 (KHR_materials_ior / _specular) */
#define CLPT_FEATURE_SPECULAR_TEXTURES 0x2000u /* some material has a KHR_materials_specular texture */
#define CLPT_FEATURE_ALL 0x3fffu

/* Texture.flags: texel format, wrap mode per axis, filters (glTF sampler). */
#define CLPT_TEXTURE_RGBA16 0x1u            /* 2 uints a texel (R|G<<16, B|A<<16); else RGBA8 in 1 uint */
#define CLPT_TEXTURE_WRAP_S_SHIFT 1u        /* 2 bits: CLPT_WRAP_* for u */
#define CLPT_TEXTURE_WRAP_T_SHIFT 3u        /* 2 bits: CLPT_WRAP_* for v */
#define CLPT_TEXTURE_MAG_NEAREST 0x20u      /* magFilter NEAREST (else LINEAR) */
#define CLPT_TEXTURE_MIN_NEAREST 0x40u      /* minFilter takes the nearest texel of a level (else bilinear) */
#define CLPT_TEXTURE_MIP_SHIFT 7u           /* 2 bits: CLPT_MIP_* between levels */
#define CLPT_WRAP_REPEAT 0u
#define CLPT_WRAP_CLAMP 1u
#define CLPT_WRAP_MIRROR 2u
#define CLPT_MIP_NONE 0u    /* minFilter NEAREST / LINEAR: level 0 only */
#define CLPT_MIP_NEAREST 1u /* *_MIPMAP_NEAREST: the nearest level */
#define CLPT_MIP_LINEAR 2u  /* *_MIPMAP_LINEAR (and no minFilter given): blend of two levels */

/* Render settings (RenderParams.flags); the same bits as clpt_renderer_settings.flags (clpt.h). */
#define CLPT_RENDER_ENERGY_COMPENSATION 0x1u /* multiple-scattering compensation of the GGX lobes */
#define CLPT_RENDER_TRANSPARENT 0x2u         /* camera rays that escape add no radiance (alpha 0) */
#define CLPT_RENDER_INDEPENDENT_SAMPLER 0x4u /* independent random numbers instead of the
                                                low-discrepancy sequence (for comparisons) */
#define CLPT_RENDER_SUN 0x8u                 /* compile the sun in although the scene has none */

/* Environment sampling strategies (RenderParams.env_sampling). */
#define CLPT_ENV_SAMPLING_IMPORTANCE 0u /* piecewise-constant over texels, luminance × sin θ */
#define CLPT_ENV_SAMPLING_UNIFORM 1u    /* uniform over the sphere (the baseline for comparisons) */

/* Camera projections (Camera.projection). */
#define CLPT_CAMERA_PERSPECTIVE 0u
#define CLPT_CAMERA_ORTHOGRAPHIC 1u

/* A BVH of binary nodes, each holding the boxes of both children so one fetch decides the order of the
 * visit (nearest child first). A child with count > 0 is a leaf whose triangles are
 * [index, index + count) of the triangle arrays (which are stored in leaf order); count == 0 means
 * index is the node of that child, and index == CLPT_INVALID_INDEX is an empty child (scenes with
 * fewer than two leaves). Node 0 is the root. */
typedef struct BvhChild {
  clpt_float min_x, min_y, min_z; /* 12 bytes: box min */
  clpt_uint index;                /* 4 bytes: first triangle (leaf) or node index (inner) */
  clpt_float max_x, max_y, max_z; /* 12 bytes: box max */
  clpt_uint count;                /* 4 bytes: triangle count; 0 = inner node */
} BvhChild;                       /* total: 32 bytes */
CLPT_CHECK_SIZE(BvhChild, 32);
CLPT_CHECK_OFFSET(BvhChild, index, 12);
CLPT_CHECK_OFFSET(BvhChild, count, 28);

typedef struct BvhNode {
  BvhChild child[2]; /* 64 bytes */
} BvhNode;           /* total: 64 bytes */
CLPT_CHECK_SIZE(BvhNode, 64);

/* A compressed 8-wide BVH (Ylitie, Karras & Laine 2017, "Efficient incoherent ray traversal on GPUs
 * through compressed wide BVHs"), built from the binary one (host/bvh/wide_bvh.cpp) and traversed by
 * kernels/intersect.cl when the program is built with -DCLPT_BVH_WIDE. 80 bytes hold 8 child boxes,
 * each quantized to 8 bits per plane on a per-node grid: child i spans, on axis a,
 *   [p_a + qlo_a[i]·2^(e_a − 127), p_a + qhi_a[i]·2^(e_a − 127)]
 * (the product is exact, the sum rounds once; the build makes that float box contain the child's
 * real box). meta[i] (byte i of meta_lo / meta_hi) says what child i is:
 *   0                      empty slot;
 *   0b001_00000 | (24 + i) an inner node: node child_base + popcount(imask & ((1 << i) − 1));
 *   0bccc_ooooo, ooooo<24   a leaf of 1–3 triangles, ccc their count in unary (001, 011, 111), at
 *                           triangle_base + ooooo … (the node's leaf triangles are contiguous).
 * imask bit i = 1 when child i is an inner node. Slots are ordered by direction octant: a ray whose
 * direction has the sign mask m (bit 2: x < 0, bit 1: y < 0, bit 0: z < 0) visits the inner children
 * it hits in decreasing order of i ^ m, and the build puts in slot i the child nearest to the origin
 * side for directions with signs (bit 2 of i ? + : −, bit 1 ? + : −, bit 0 ? + : −).
 * Node 0 is no node but the scene box, exact (the far-origin step needs the binary root's box bit for
 * bit): min in px, py, pz, the max's float bits in child_base, triangle_base, meta_lo (min > max for
 * an empty scene). Node 1 is the root. */
typedef struct WideBvhNode {
  clpt_float px, py, pz;   /* 12 bytes: grid origin */
  clpt_uint exps_imask;    /* 4 bytes: e_x | e_y << 8 | e_z << 16 | imask << 24 */
  clpt_uint child_base;    /* 4 bytes: first child node (inner children are consecutive) */
  clpt_uint triangle_base; /* 4 bytes: first triangle of the node's leaves */
  clpt_uint meta_lo, meta_hi; /* 8 bytes: meta[0..3], meta[4..7] */
  clpt_uint qlo_x[2], qlo_y[2], qlo_z[2]; /* 24 bytes: 8 quantized minima per axis */
  clpt_uint qhi_x[2], qhi_y[2], qhi_z[2]; /* 24 bytes: 8 quantized maxima per axis */
} WideBvhNode;                            /* total: 80 bytes */
CLPT_CHECK_SIZE(WideBvhNode, 80);
CLPT_CHECK_OFFSET(WideBvhNode, child_base, 16);
CLPT_CHECK_OFFSET(WideBvhNode, qlo_x, 32);
CLPT_CHECK_OFFSET(WideBvhNode, qhi_x, 56);

/* Triangle positions for intersection, world space, in BVH leaf order. v0.w carries nothing; the
 * three points are kept as vertices (not edges) because the watertight test needs them. */
typedef struct TriangleGeom {
  clpt_float4 v0; /* 16 bytes */
  clpt_float4 v1; /* 16 bytes */
  clpt_float4 v2; /* 16 bytes */
} TriangleGeom;   /* total: 48 bytes */
CLPT_CHECK_SIZE(TriangleGeom, 48);
CLPT_CHECK_OFFSET(TriangleGeom, v1, 16);
CLPT_CHECK_OFFSET(TriangleGeom, v2, 32);

/* Triangle shading data, in the same (leaf) order: indices into the vertex arrays and the material. */
typedef struct TriangleShade {
  clpt_uint i0, i1, i2; /* 12 bytes: vertex indices into the per-vertex arrays (below) */
  clpt_uint material;   /* 4 bytes: index into the material array */
} TriangleShade;        /* total: 16 bytes */
CLPT_CHECK_SIZE(TriangleShade, 16);
CLPT_CHECK_OFFSET(TriangleShade, material, 12);

/* Per-vertex shading attributes are separate arrays indexed by TriangleShade.i0..i2, each present
 * only when the scene needs it (an absent one is a 16-byte placeholder the kernel never reads):
 *   normals   uint    world-space unit normal, octahedral (x: low 16 bits, y: high 16, snorm)
 *   tangents  uint    world-space unit tangent, octahedral (x: bits 0-15 snorm16, y: bits 16-30
 *                     snorm15), bit 31 set when the bitangent sign w is −1   (normal maps only)
 *   uv0, uv1  float2  TEXCOORD_0 / TEXCOORD_1                               (textures only)
 *   colors    uint2   COLOR_0 linear RGBA, unorm16 (R | G << 16, B | A << 16) (COLOR_0 only)
 * 4 bytes a normal instead of 16 keeps textured scenes inside the memory budget (DESIGN.md). */

/* One glTF texture reference of a material (textureInfo): which texture, which UV set, and the
 * KHR_texture_transform matrix applied to the UV (identity without the extension):
 *   u' = m00·u + m01·v + m02,  v' = m10·u + m11·v + m12. */
typedef struct TextureRef {
  clpt_float m00, m01, m02; /* 12 bytes: first row of the UV transform */
  clpt_uint texture;        /* 4 bytes: index into the Texture array, CLPT_INVALID_INDEX = none */
  clpt_float m10, m11, m12; /* 12 bytes: second row */
  clpt_uint texcoord;       /* 4 bytes: UV set, 0 or 1 */
} TextureRef;               /* total: 32 bytes */
CLPT_CHECK_SIZE(TextureRef, 32);
CLPT_CHECK_OFFSET(TextureRef, texture, 12);
CLPT_CHECK_OFFSET(TextureRef, m10, 16);
CLPT_CHECK_OFFSET(TextureRef, texcoord, 28);

/* glTF metallic-roughness material: factors and texture references. The kernel multiplies each
 * factor by its texture (baseColor, emissive and specularColor decoded from sRGB, the others
 * linear). The dielectric layer (KHR_materials_ior, KHR_materials_specular; kernels/bsdf_gltf.cl)
 * has F0 = min(specular.rgb × specularColorTexture, 1) × specular.w × specularTexture.a and
 * F90 = specular.w × specularTexture.a; the kernel reads it only with CLPT_HAS_SPECULAR. */
typedef struct Material {
  clpt_float4 base_color; /* 16 bytes: linear RGBA baseColorFactor */
  clpt_float4 emission;   /* 16 bytes: emissiveFactor × emissive_strength (rgb); w: the luminance
                             that weights this emitter's sampling (× mean emissive texture) */
  clpt_float metallic;    /* 4 bytes */
  clpt_float roughness;   /* 4 bytes: perceptual; alpha = roughness² */
  clpt_uint flags;        /* 4 bytes: CLPT_MATERIAL_* */
  clpt_float alpha_cutoff;/* 4 bytes: alphaMode MASK threshold (glTF default 0.5) */
  clpt_float normal_scale;/* 4 bytes: normalTexture.scale */
  clpt_uint pad0, pad1, pad2;      /* 12 bytes */
  TextureRef base_color_texture;   /* 32 bytes: sRGB */
  TextureRef metallic_roughness_texture; /* 32 bytes: linear; B = metallic, G = roughness */
  TextureRef normal_texture;       /* 32 bytes: linear, tangent space */
  TextureRef emissive_texture;     /* 32 bytes: sRGB */
  clpt_float4 specular;   /* 16 bytes: rgb: ((ior − 1)/(ior + 1))² × specularColorFactor (ior 0:
                             1 × specularColorFactor), not yet clamped to 1; w: specularFactor.
                             Defaults: (0.04, 0.04, 0.04, 1) */
  TextureRef specular_texture;       /* 32 bytes: linear; A = specular */
  TextureRef specular_color_texture; /* 32 bytes: sRGB; RGB = specular colour */
} Material;               /* total: 272 bytes */
CLPT_CHECK_SIZE(Material, 272);
CLPT_CHECK_OFFSET(Material, emission, 16);
CLPT_CHECK_OFFSET(Material, metallic, 32);
CLPT_CHECK_OFFSET(Material, flags, 40);
CLPT_CHECK_OFFSET(Material, alpha_cutoff, 44);
CLPT_CHECK_OFFSET(Material, normal_scale, 48);
CLPT_CHECK_OFFSET(Material, base_color_texture, 64);
CLPT_CHECK_OFFSET(Material, metallic_roughness_texture, 96);
CLPT_CHECK_OFFSET(Material, normal_texture, 128);
CLPT_CHECK_OFFSET(Material, emissive_texture, 160);
CLPT_CHECK_OFFSET(Material, specular, 192);
CLPT_CHECK_OFFSET(Material, specular_texture, 208);
CLPT_CHECK_OFFSET(Material, specular_color_texture, 240);

/* A glTF texture on the device: an image's mip chain (levels [first_level, first_level +
 * level_count) of the TextureLevel array, level 0 the full image) and its sampler. Texels are the
 * file's 8- or 16-bit values, undecoded: the kernel decodes sRGB or linear by the role of the
 * reference, so one image can serve both. */
typedef struct Texture {
  clpt_uint first_level; /* 4 bytes: index into the TextureLevel array */
  clpt_uint level_count; /* 4 bytes: ≥ 1 */
  clpt_uint flags;       /* 4 bytes: CLPT_TEXTURE_* (format, wrap, filters) */
  clpt_float lod_bias;   /* 4 bytes: 0.5·log2(width·height) of level 0, for the ray-cone LOD */
} Texture;               /* total: 16 bytes */
CLPT_CHECK_SIZE(Texture, 16);
CLPT_CHECK_OFFSET(Texture, flags, 8);
CLPT_CHECK_OFFSET(Texture, lod_bias, 12);

/* One mip level: row-major texels, top row (v = 0) first, starting at uint `offset` of the texel
 * buffer. */
typedef struct TextureLevel {
  clpt_uint offset;        /* 4 bytes: first uint of the level in the texel buffer */
  clpt_uint width, height; /* 8 bytes */
  clpt_uint pad0;          /* 4 bytes */
} TextureLevel;            /* total: 16 bytes */
CLPT_CHECK_SIZE(TextureLevel, 16);
CLPT_CHECK_OFFSET(TextureLevel, width, 4);
CLPT_CHECK_OFFSET(TextureLevel, height, 8);

/* One entry of the emissive-triangle alias table (Walker/Vose), power-weighted. Selecting entry i
 * (uniform) then keeping it with probability `threshold` or taking `alias` gives pmf(i) ∝ power. */
typedef struct EmissiveTriangle {
  clpt_uint triangle;  /* 4 bytes: index into the triangle arrays (leaf order) */
  clpt_float threshold;/* 4 bytes: alias-table keep probability */
  clpt_uint alias;     /* 4 bytes: alias-table other entry */
  clpt_float pmf;      /* 4 bytes: probability of choosing this triangle */
} EmissiveTriangle;    /* total: 16 bytes */
CLPT_CHECK_SIZE(EmissiveTriangle, 16);

/* A KHR_lights_punctual point or spot light (W/sr: the glTF intensity in candela used as-is, times
 * the colour), with its alias-table entry for the power-weighted choice among the lights. Spot
 * falloff as the extension recommends: s = clamp(cos·angle_scale + angle_offset, 0, 1)², where
 * cos is the angle to the axis; a point light has angle_scale 0, angle_offset 1. Range window:
 * clamp(1 − (d / range)⁴, 0, 1), none when range is 0. */
typedef struct PunctualLight {
  clpt_float4 position;    /* 16 bytes: xyz world position; w: range (0 = infinite) */
  clpt_float4 direction;   /* 16 bytes: xyz unit spot axis, the direction light travels; w: 0 */
  clpt_float4 intensity;   /* 16 bytes: rgb radiant intensity (W/sr); w: pmf of choosing it */
  clpt_float angle_scale;  /* 4 bytes: 1 / max(1e-3, cos inner − cos outer); point: 0 */
  clpt_float angle_offset; /* 4 bytes: −cos outer · angle_scale; point: 1 */
  clpt_float threshold;    /* 4 bytes: alias-table keep probability */
  clpt_uint alias;         /* 4 bytes: alias-table other entry */
} PunctualLight;           /* total: 64 bytes */
CLPT_CHECK_SIZE(PunctualLight, 64);
CLPT_CHECK_OFFSET(PunctualLight, direction, 16);
CLPT_CHECK_OFFSET(PunctualLight, intensity, 32);
CLPT_CHECK_OFFSET(PunctualLight, angle_scale, 48);
CLPT_CHECK_OFFSET(PunctualLight, alias, 60);

/* The environment map on the device: env_width × env_height float4 texels, top row first (rgb:
 * linear radiance; w: the sampling density per unit (u, v) area of that texel, piecewise constant),
 * and one float array holding the marginal CDF over rows (env_height + 1 values) followed by one
 * conditional CDF per row (env_width + 1 values each). */

/* Pinhole, thin-lens or orthographic camera. Directions are unit vectors in world space. */
typedef struct Camera {
  clpt_float4 position; /* 16 bytes: w: thin-lens radius (0 = pinhole) */
  clpt_float4 forward;  /* 16 bytes: w: distance of the plane in focus along forward (thin lens) */
  clpt_float4 right;    /* 16 bytes */
  clpt_float4 up;       /* 16 bytes */
  clpt_float tan_half_fov_y; /* 4 bytes: perspective: tan(yfov/2); orthographic: ymag */
  clpt_float aspect;         /* 4 bytes: width / height of the image plane */
  clpt_uint projection;      /* 4 bytes: CLPT_CAMERA_* */
  clpt_uint pad0;            /* 4 bytes */
} Camera;                    /* total: 80 bytes */
CLPT_CHECK_SIZE(Camera, 80);
CLPT_CHECK_OFFSET(Camera, tan_half_fov_y, 64);
CLPT_CHECK_OFFSET(Camera, projection, 72);

/* Everything a launch needs that is not a buffer: camera, lights, settings. Settings users change
 * interactively live here (a __constant buffer rewritten on change), never in -D options. */
typedef struct RenderParams {
  Camera camera;               /* 80 bytes */
  clpt_float4 sun_direction;   /* 16 bytes: unit vector towards the sun (xyz) */
  clpt_float4 sun_radiance;    /* 16 bytes: irradiance on a surface facing the sun (rgb) */
  clpt_float4 background;      /* 16 bytes: constant environment radiance (rgb) */
  clpt_uint width, height;     /* 8 bytes: film size in pixels */
  clpt_uint sample_begin;      /* 4 bytes: first sample index of this launch */
  clpt_uint sample_count;      /* 4 bytes: samples per pixel in this launch */
  clpt_uint seed;              /* 4 bytes: decorrelates whole images */
  clpt_uint max_depth;         /* 4 bytes: maximum number of surface interactions */
  clpt_uint triangle_count;    /* 4 bytes */
  clpt_uint emissive_count;    /* 4 bytes: entries of the emissive alias table */
  clpt_float emissive_total_power; /* 4 bytes: sum of luminance × area (× sides) of emitters */
  clpt_uint row_begin;         /* 4 bytes: first film row of this launch (launches are tiled) */
  clpt_uint flags;             /* 4 bytes: CLPT_RENDER_* */
  clpt_uint row_count;         /* 4 bytes: film rows of this launch */
  /* ---- Lights (issue #5): environment map, sun cone, punctual lights ---- */
  clpt_float env_cos_rotation; /* 4 bytes: the map is turned by this angle about +Y (see light_env.cl) */
  clpt_float env_sin_rotation; /* 4 bytes */
  clpt_float env_strength;     /* 4 bytes: radiance multiplier of the map */
  clpt_uint env_sampling;      /* 4 bytes: CLPT_ENV_SAMPLING_* */
  clpt_uint env_width, env_height; /* 8 bytes: texels of the map (0 = no map: `background`) */
  clpt_float sun_one_minus_cos;/* 4 bytes: 1 − cos(angular radius), 0 = a delta sun */
  clpt_uint punctual_count;    /* 4 bytes: entries of the punctual light array */
} RenderParams;                /* total: 208 bytes */
CLPT_CHECK_SIZE(RenderParams, 208);
CLPT_CHECK_OFFSET(RenderParams, env_cos_rotation, 176);
CLPT_CHECK_OFFSET(RenderParams, env_sampling, 188);
CLPT_CHECK_OFFSET(RenderParams, env_width, 192);
CLPT_CHECK_OFFSET(RenderParams, sun_one_minus_cos, 200);
CLPT_CHECK_OFFSET(RenderParams, punctual_count, 204);
CLPT_CHECK_OFFSET(RenderParams, sun_direction, 80);
CLPT_CHECK_OFFSET(RenderParams, background, 112);
CLPT_CHECK_OFFSET(RenderParams, width, 128);
CLPT_CHECK_OFFSET(RenderParams, sample_begin, 136);
CLPT_CHECK_OFFSET(RenderParams, max_depth, 148);
CLPT_CHECK_OFFSET(RenderParams, emissive_total_power, 160);
CLPT_CHECK_OFFSET(RenderParams, row_begin, 164);
CLPT_CHECK_OFFSET(RenderParams, flags, 168);

/* The film holds sums, so launches, devices and machines merge by adding: per pixel one float4
 * (radiance sum rgb, alpha sum) and one uint sample count. */

/* Ray and hit records used by the traversal-only test/benchmark kernels. */
typedef struct RayRecord {
  clpt_float4 origin;    /* 16 bytes: xyz origin, w: tmin */
  clpt_float4 direction; /* 16 bytes: xyz direction (not necessarily unit), w: tmax */
} RayRecord;             /* total: 32 bytes */
CLPT_CHECK_SIZE(RayRecord, 32);

typedef struct HitRecord {
  clpt_float t;          /* 4 bytes: hit distance (tmax of the ray when no hit) */
  clpt_float u, v;       /* 8 bytes: barycentrics of v1 and v2 */
  clpt_uint triangle;    /* 4 bytes: triangle index or CLPT_INVALID_INDEX */
} HitRecord;             /* total: 16 bytes */
CLPT_CHECK_SIZE(HitRecord, 16);

#endif /* CLPT_SHARED_LAYOUT_H */
