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

/* Feature bits (SceneFeatures): each turns into a -D CLPT_HAS_… option for the kernel build, so a scene
 * that needs nothing of a feature gets a kernel without that code. */
#define CLPT_FEATURE_EMISSIVE_TRIANGLES 0x1u
#define CLPT_FEATURE_SUN 0x2u
#define CLPT_FEATURE_VERTEX_NORMALS 0x4u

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
  clpt_uint i0, i1, i2; /* 12 bytes: vertex indices into the normal/uv arrays */
  clpt_uint material;   /* 4 bytes: index into the material array */
} TriangleShade;        /* total: 16 bytes */
CLPT_CHECK_SIZE(TriangleShade, 16);
CLPT_CHECK_OFFSET(TriangleShade, material, 12);

/* Per-vertex shading attributes (world space). Normal w is unused. */
typedef struct Vertex {
  clpt_float4 normal; /* 16 bytes: unit shading normal (xyz) */
} Vertex;             /* total: 16 bytes */
CLPT_CHECK_SIZE(Vertex, 16);

/* glTF metallic-roughness material (factors; textures come later). */
typedef struct Material {
  clpt_float4 base_color; /* 16 bytes: linear RGBA baseColorFactor */
  clpt_float4 emission;   /* 16 bytes: emissiveFactor × emissive_strength (rgb), w: luminance */
  clpt_float metallic;    /* 4 bytes */
  clpt_float roughness;   /* 4 bytes: perceptual; alpha = roughness² */
  clpt_uint flags;        /* 4 bytes: CLPT_MATERIAL_* */
  clpt_uint pad0;         /* 4 bytes */
} Material;               /* total: 48 bytes */
CLPT_CHECK_SIZE(Material, 48);
CLPT_CHECK_OFFSET(Material, emission, 16);
CLPT_CHECK_OFFSET(Material, metallic, 32);
CLPT_CHECK_OFFSET(Material, flags, 40);

/* One entry of the emissive-triangle alias table (Walker/Vose), power-weighted. Selecting entry i
 * (uniform) then keeping it with probability `threshold` or taking `alias` gives pmf(i) ∝ power. */
typedef struct EmissiveTriangle {
  clpt_uint triangle;  /* 4 bytes: index into the triangle arrays (leaf order) */
  clpt_float threshold;/* 4 bytes: alias-table keep probability */
  clpt_uint alias;     /* 4 bytes: alias-table other entry */
  clpt_float pmf;      /* 4 bytes: probability of choosing this triangle */
} EmissiveTriangle;    /* total: 16 bytes */
CLPT_CHECK_SIZE(EmissiveTriangle, 16);

/* Pinhole (or orthographic) camera. Directions are unit vectors in world space. */
typedef struct Camera {
  clpt_float4 position; /* 16 bytes */
  clpt_float4 forward;  /* 16 bytes */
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
  clpt_uint pad0, pad1;        /* 8 bytes */
} RenderParams;                /* total: 176 bytes */
CLPT_CHECK_SIZE(RenderParams, 176);
CLPT_CHECK_OFFSET(RenderParams, sun_direction, 80);
CLPT_CHECK_OFFSET(RenderParams, background, 112);
CLPT_CHECK_OFFSET(RenderParams, width, 128);
CLPT_CHECK_OFFSET(RenderParams, sample_begin, 136);
CLPT_CHECK_OFFSET(RenderParams, max_depth, 148);
CLPT_CHECK_OFFSET(RenderParams, emissive_total_power, 160);
CLPT_CHECK_OFFSET(RenderParams, row_begin, 164);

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
