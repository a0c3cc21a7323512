#!/usr/bin/env python3
"""Generates the small test scenes of tests/data/scenes/ (glTF 2.0, self-contained: buffers and PNG
textures as data: URIs; one synthetic equirect HDRI as EXR) and, with --references, their Mitsuba 3
references in tests/data/references/ (tests/reference/mitsuba_reference.py, one at a time).

Everything is procedural and deterministic: rerunning the script rewrites the same files. Licence:
the project's own (generated here).

  python3 tests/reference/make_test_scenes.py                 # scenes only (numpy)
  python3 tests/reference/make_test_scenes.py --references    # + references (Mitsuba 3, minutes)
  python3 tests/reference/make_test_scenes.py --references --only sun_only
"""
import argparse
import base64
import json
import math
import os
import struct
import subprocess
import sys
import zlib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.normpath(os.path.join(HERE, "..", "data"))
SCENES = os.path.join(DATA, "scenes")
REFS = os.path.join(DATA, "references")

# The references: scene file (relative to tests/data), render settings. tests/unit/test_references.cpp
# reads the same settings back from each reference's meta.json.
REFERENCES = {
    "cornell_box": dict(scene="cornell_box.glb", spp=16384, passes=16, max_depth=16),
    "mr_spheres": dict(scene="scenes/mr_spheres.gltf", spp=16384, passes=16, max_depth=16),
    "textured_normal": dict(scene="scenes/textured_normal.gltf", spp=8192, passes=16, max_depth=16,
                            background="0.25,0.3,0.4"),
    "sun_only": dict(scene="scenes/sun_only.gltf", spp=8192, passes=16, max_depth=16),
    "hdri_only": dict(scene="scenes/hdri_only.gltf", spp=8192, passes=16, max_depth=16,
                      hdri="scenes/hdri_spot.exr"),
    "transparent": dict(scene="scenes/transparent.gltf", spp=8192, passes=16, max_depth=16,
                        background="0.3,0.4,0.5", transparent=True),
}
SIZE = 64  # references are SIZE x SIZE


# ---- PNG and EXR writers (no dependencies) ----

def png_bytes(img):
    """8-bit RGB or RGBA PNG of an (h, w, c) uint8 array."""
    h, w, c = img.shape
    color_type = {3: 2, 4: 6}[c]
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, color_type, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def exr_bytes(img):
    """Uncompressed scanline OpenEXR, float32 channels B, G, R (alphabetical, as OpenEXR wants)."""
    h, w, _ = img.shape

    def attr(name, typ, data):
        return name.encode() + b"\0" + typ.encode() + b"\0" + struct.pack("<i", len(data)) + data
    chl = b"".join(ch.encode() + b"\0" + struct.pack("<iBBBBii", 2, 0, 0, 0, 0, 1, 1) for ch in "BGR") + b"\0"
    header = (struct.pack("<ii", 20000630, 2) + attr("channels", "chlist", chl) +
              attr("compression", "compression", b"\0") +
              attr("dataWindow", "box2i", struct.pack("<iiii", 0, 0, w - 1, h - 1)) +
              attr("displayWindow", "box2i", struct.pack("<iiii", 0, 0, w - 1, h - 1)) +
              attr("lineOrder", "lineOrder", b"\0") + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0)) +
              attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0)) +
              attr("screenWindowWidth", "float", struct.pack("<f", 1.0)) + b"\0")
    line_bytes = w * 3 * 4
    table_end = len(header) + 8 * h
    offsets = b"".join(struct.pack("<Q", table_end + y * (8 + line_bytes)) for y in range(h))
    f = img.astype("<f4")
    lines = b"".join(struct.pack("<ii", y, line_bytes) + f[y, :, 2].tobytes() + f[y, :, 1].tobytes() +
                     f[y, :, 0].tobytes() for y in range(h))
    return header + offsets + lines


# ---- glTF document builder ----

class Doc:
    def __init__(self, generator):
        self.j = {"asset": {"version": "2.0", "generator": generator}, "scene": 0,
                  "scenes": [{"nodes": []}], "nodes": [], "meshes": [], "materials": [],
                  "accessors": [], "bufferViews": [], "buffers": []}
        self.bin = bytearray()

    def _view(self, data, target=None):
        while len(self.bin) % 4:
            self.bin += b"\0"
        bv = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if target:
            bv["target"] = target
        self.bin += data
        self.j["bufferViews"].append(bv)
        return len(self.j["bufferViews"]) - 1

    def accessor(self, arr, typ, ctype=5126, target=34962, minmax=False):
        arr = np.ascontiguousarray(arr)
        dt = {5126: "<f4", 5125: "<u4", 5123: "<u2"}[ctype]
        a = {"bufferView": self._view(arr.astype(dt).tobytes(), target), "componentType": ctype,
             "count": int(arr.shape[0]), "type": typ}
        if minmax:
            a["min"] = [float(x) for x in arr.min(axis=0)]
            a["max"] = [float(x) for x in arr.max(axis=0)]
        self.j["accessors"].append(a)
        return len(self.j["accessors"]) - 1

    def geometry(self, pos, nrm, idx, uv=None, tan=None):
        at = {"POSITION": self.accessor(pos, "VEC3", minmax=True), "NORMAL": self.accessor(nrm, "VEC3")}
        if uv is not None:
            at["TEXCOORD_0"] = self.accessor(uv, "VEC2")
        if tan is not None:
            at["TANGENT"] = self.accessor(tan, "VEC4")
        return at, self.accessor(idx.reshape(-1), "SCALAR", 5125, 34963)

    def mesh(self, geom, material, name):
        at, ind = geom
        self.j["meshes"].append({"name": name, "primitives": [{"attributes": at, "indices": ind,
                                                                "material": material, "mode": 4}]})
        return len(self.j["meshes"]) - 1

    def material(self, name, base, metallic, roughness, double_sided=True, emissive=None, strength=None, **extra):
        m = {"name": name, "doubleSided": double_sided,
             "pbrMetallicRoughness": {"baseColorFactor": list(base) + [1.0], "metallicFactor": metallic,
                                      "roughnessFactor": roughness}}
        if emissive is not None:
            m["emissiveFactor"] = list(emissive)
            if strength is not None:
                m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": strength}}
                self.use("KHR_materials_emissive_strength")
        for k, v in extra.items():
            if k in ("baseColorTexture", "metallicRoughnessTexture"):
                m["pbrMetallicRoughness"][k] = v
            else:
                m[k] = v
        self.j["materials"].append(m)
        return len(self.j["materials"]) - 1

    def use(self, ext):
        self.j.setdefault("extensionsUsed", [])
        if ext not in self.j["extensionsUsed"]:
            self.j["extensionsUsed"].append(ext)

    def texture(self, img):
        self.j.setdefault("images", []).append(
            {"uri": "data:image/png;base64," + base64.b64encode(png_bytes(img)).decode()})
        # LINEAR min filter without mip maps: both renderers filter level 0 bilinearly
        self.j.setdefault("samplers", [{"magFilter": 9729, "minFilter": 9729, "wrapS": 10497, "wrapT": 10497}])
        self.j.setdefault("textures", []).append({"sampler": 0, "source": len(self.j["images"]) - 1})
        return len(self.j["textures"]) - 1

    def node(self, **kw):
        self.j["nodes"].append(kw)
        self.j["scenes"][0]["nodes"].append(len(self.j["nodes"]) - 1)
        return len(self.j["nodes"]) - 1

    def camera(self, eye, target, yfov_deg=40.0):
        self.j["cameras"] = [{"type": "perspective", "perspective": {"yfov": math.radians(yfov_deg),
                                                                    "aspectRatio": 1.0, "znear": 0.01}}]
        self.node(name="camera", camera=0, rotation=look_rotation(eye, target), translation=list(eye))

    def sun(self, travel, intensity, color=(1.0, 1.0, 1.0)):
        self.use("KHR_lights_punctual")
        self.j["extensions"] = {"KHR_lights_punctual": {"lights": [
            {"type": "directional", "color": list(color), "intensity": intensity}]}}
        self.node(name="sun", rotation=look_rotation((0, 0, 0), travel), extensions={"KHR_lights_punctual": {"light": 0}})

    def write(self, path):
        self.j["buffers"] = [{"byteLength": len(self.bin),
                              "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(self.bin)).decode()}]
        with open(path, "w") as f:
            json.dump(self.j, f, separators=(",", ":"))
            f.write("\n")


def look_rotation(eye, target, up=(0.0, 1.0, 0.0)):
    """Quaternion (x, y, z, w) turning -Z towards target - eye with +Y as close to up as possible."""
    f = np.asarray(target, float) - np.asarray(eye, float)
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    if np.linalg.norm(r) < 1e-9:
        r = np.cross(f, (1.0, 0.0, 0.0))
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.stack([r, u, -f], axis=1)  # columns: local x, y, z in world
    t = np.trace(m)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    return [float(x) for x in q]


# ---- geometry ----

def uv_sphere(radius=1.0, rings=24, segments=48):
    """Positions, normals, UVs (u around, v from the top), tangents (along +u) and indices."""
    th = np.linspace(0.0, math.pi, rings + 1)
    ph = np.linspace(0.0, 2 * math.pi, segments + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(P), np.cos(T), -np.sin(T) * np.sin(P)], axis=-1).reshape(-1, 3)
    uv = np.stack([P / (2 * math.pi), T / math.pi], axis=-1).reshape(-1, 2)
    tan = np.stack([-np.sin(P), np.zeros_like(P), -np.cos(P), np.ones_like(P)], axis=-1).reshape(-1, 4)
    idx = []
    for i in range(rings):
        for j in range(segments):
            a, b = i * (segments + 1) + j, (i + 1) * (segments + 1) + j
            if i > 0:
                idx.append([a, b, a + 1])
            if i < rings - 1:
                idx.append([a + 1, b, b + 1])
    return n * radius, n, uv, tan, np.array(idx, np.uint32)


def quad(center, ex, ey, uv_scale=1.0):
    """A rectangle center ± ex ± ey, normal ex × ey, UV (0,0) at center - ex + ey (top-left)."""
    c, ex, ey = (np.asarray(v, float) for v in (center, ex, ey))
    pos = np.array([c - ex + ey, c + ex + ey, c + ex - ey, c - ex - ey])
    nrm = np.cross(ex, ey)
    nrm /= np.linalg.norm(nrm)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * uv_scale
    t = ex / np.linalg.norm(ex)
    # glTF bitangent = cross(N, T) * w points to the image's up (decreasing v: +ey here)
    w = 1.0 if np.dot(np.cross(nrm, t), ey) > 0 else -1.0
    tan = np.tile(np.append(t, w), (4, 1))
    idx = np.array([[0, 3, 2], [0, 2, 1]], np.uint32)  # counter-clockwise seen from +normal
    return pos, np.tile(nrm, (4, 1)), uv, tan, idx


def box(center, half):
    """An axis-aligned box, 6 flat faces with outward normals."""
    c, h = np.asarray(center, float), np.asarray(half, float)
    parts = []
    for axis in range(3):
        for s in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = s
            a, b = (axis + 1) % 3, (axis + 2) % 3
            ex, ey = np.zeros(3), np.zeros(3)
            ex[a], ey[b] = h[a], h[b]
            if s < 0:
                ex = -ex
            parts.append(quad(c + n * h, ex, ey))
    pos = np.concatenate([p[0] for p in parts])
    nrm = np.concatenate([p[1] for p in parts])
    idx = np.concatenate([p[4] + 4 * k for k, p in enumerate(parts)])
    return pos, nrm, idx


# ---- scenes ----

def mr_spheres():
    """2 x 3 spheres: metallic 0 (top row) / 1 (bottom) x roughness 0.2 / 0.5 / 1, on a grey floor,
    lit by one emissive quad (front-facing downwards) and nothing else."""
    d = Doc("clpt tests/reference/make_test_scenes.py: mr_spheres")
    pos, nrm, uv, tan, idx = uv_sphere(0.4, 24, 48)
    sphere = d.geometry(pos, nrm, idx)
    colours = [(0.8, 0.2, 0.15), (0.2, 0.6, 0.25), (0.25, 0.35, 0.85)]
    metals = [(0.95, 0.75, 0.35), (0.9, 0.9, 0.92), (0.95, 0.6, 0.5)]
    for row, metallic in enumerate((0.0, 1.0)):
        for col, rough in enumerate((0.2, 0.5, 1.0)):
            base = colours[col] if metallic == 0.0 else metals[col]
            m = d.material(f"m{metallic:.0f}_r{rough}", base, metallic, rough)
            mesh = d.mesh(sphere, m, f"sphere_m{metallic:.0f}_r{rough}")
            d.node(mesh=mesh, translation=[(col - 1) * 1.0, 0.4 + row * 0.0, (row - 0.5) * 1.1])
    floor = d.material("floor", (0.5, 0.5, 0.5), 0.0, 0.8)
    fp, fn, _, _, fi = quad((0, 0, 0), (3, 0, 0), (0, 0, -3))
    d.node(mesh=d.mesh(d.geometry(fp, fn, fi), floor, "floor"))
    lamp = d.material("lamp", (0, 0, 0), 0.0, 1.0, double_sided=False, emissive=(1.0, 0.95, 0.85), strength=12.0)
    lp, ln, _, _, li = quad((0.0, 2.2, 1.2), (0.6, 0, 0), (0, 0, 0.4))
    if ln[0][1] > 0:  # face down
        lp, ln, _, _, li = quad((0.0, 2.2, 1.2), (0.6, 0, 0), (0, 0, -0.4))
    d.node(mesh=d.mesh(d.geometry(lp, ln, li), lamp, "lamp"))
    d.camera((0.0, 2.2, 3.6), (0.0, 0.35, 0.0), 38.0)
    return d


def textures_for_tile(n_base=32, n_mr=16, n_nrm=64):
    """Checker base colour (sRGB), metallic/roughness blocks, and a normal map of round bumps."""
    y, x = np.mgrid[0:n_base, 0:n_base]
    check = ((x // 8 + y // 8) % 2).astype(bool)
    base = np.where(check[..., None], [230, 200, 120], [60, 110, 200]).astype(np.uint8)
    base[:4, :4] = [255, 30, 30]  # marks the top-left texel block (orientation)
    y, x = np.mgrid[0:n_mr, 0:n_mr]
    mr = np.zeros((n_mr, n_mr, 3), np.uint8)
    mr[..., 1] = np.clip(60 + 190 * (x / (n_mr - 1)), 0, 255).astype(np.uint8)  # roughness across u
    mr[..., 2] = np.where(y < n_mr // 2, 0, 255).astype(np.uint8)                # metal in the lower half
    # bumps: a height field of 3 x 3 spherical caps, normals from its gradient (tangent space,
    # +X along u, +Y along -v = the image's up, as glTF's bitangent convention has it)
    v, u = (np.mgrid[0:n_nrm, 0:n_nrm] + 0.5) / n_nrm
    cu, cv = (u * 3) % 1.0 - 0.5, (v * 3) % 1.0 - 0.5
    r2 = cu * cu + cv * cv
    inside = r2 < 0.16
    k = 2.5  # slope scale
    dhdu = np.where(inside, -k * cu, 0.0)
    dhdv = np.where(inside, -k * cv, 0.0)
    nx, ny, nz = -dhdu, dhdv, np.ones_like(u)  # d/d(-v) = -d/dv for +Y
    ln = np.sqrt(nx * nx + ny * ny + nz * nz)
    nrm = np.stack([nx / ln, ny / ln, nz / ln], axis=-1)
    nrm8 = np.clip(np.round((nrm * 0.5 + 0.5) * 255), 0, 255).astype(np.uint8)
    return base, mr, nrm8


def textured_normal():
    """A tilted tile with base colour, metallic/roughness and normal-map textures (TANGENT in the
    file), and a second tile turned 90 degrees in its plane with mirrored UVs (the tangent frame's
    handedness matters), lit by the sun and a constant sky."""
    d = Doc("clpt tests/reference/make_test_scenes.py: textured_normal")
    base, mr, nrm = textures_for_tile()
    tb, tm, tn = d.texture(base), d.texture(mr), d.texture(nrm)
    mat = d.material("tile", (1, 1, 1), 1.0, 1.0, baseColorTexture={"index": tb},
                     metallicRoughnessTexture={"index": tm}, normalTexture={"index": tn, "scale": 1.0})
    p, n, uv, t, i = quad((-0.55, 0, 0), (0.5, 0, 0), (0, 0, -0.5))
    d.node(mesh=d.mesh(d.geometry(p, n, i, uv, t), mat, "tile_a"))
    # second tile: turned 90 degrees in its plane (u runs along +Z) and v mirrored, so the tangent
    # frame is left-handed (TANGENT w = -1)
    p2, n2, uv2, _, i2 = quad((0.55, 0, 0), (0, 0, 0.5), (0.5, 0, 0))  # normal (0, 1, 0)
    uv2 = uv2 * [1, -1] + [0, 1]  # v = 1 at rows 0-1 (the +ey side), 0 at rows 2-3
    tt = (p2[1] - p2[0]) / np.linalg.norm(p2[1] - p2[0])  # +u
    up = (p2[3] - p2[0]) / np.linalg.norm(p2[3] - p2[0])  # towards decreasing v: the image's up
    w = 1.0 if np.dot(np.cross(n2[0], tt), up) > 0 else -1.0
    t2 = np.tile(np.append(tt, w), (4, 1))
    d.node(mesh=d.mesh(d.geometry(p2, n2, i2, uv2, t2), mat, "tile_b"))
    ground = d.material("ground", (0.4, 0.4, 0.4), 0.0, 1.0)
    gp, gn, _, _, gi = quad((0, -0.05, 0), (3, 0, 0), (0, 0, -3))
    d.node(mesh=d.mesh(d.geometry(gp, gn, gi), ground, "ground"))
    d.camera((0.0, 1.6, 1.4), (0.0, 0.0, 0.0), 45.0)
    d.sun((-0.5, -1.0, -0.3), 2.5)
    return d


def sun_only():
    """A diffuse box, a rough metal sphere and a glossy plastic sphere on a floor; only the sun."""
    d = Doc("clpt tests/reference/make_test_scenes.py: sun_only")
    pos, nrm, _, _, idx = uv_sphere(0.45, 24, 48)
    sph = d.geometry(pos, nrm, idx)
    metal = d.material("metal", (0.9, 0.7, 0.5), 1.0, 0.45)
    plastic = d.material("plastic", (0.2, 0.4, 0.8), 0.0, 0.3)
    d.node(mesh=d.mesh(sph, metal, "metal_sphere"), translation=[-0.7, 0.45, 0.2])
    d.node(mesh=d.mesh(sph, plastic, "plastic_sphere"), translation=[0.75, 0.45, 0.4])
    bp, bn, bi = box((0.0, 0.35, -0.8), (0.35, 0.35, 0.35))
    d.node(mesh=d.mesh(d.geometry(bp, bn, bi), d.material("box", (0.75, 0.7, 0.6), 0.0, 1.0), "box"))
    fp, fn, _, _, fi = quad((0, 0, 0), (4, 0, 0), (0, 0, -4))
    d.node(mesh=d.mesh(d.geometry(fp, fn, fi), d.material("floor", (0.6, 0.6, 0.6), 0.0, 1.0), "floor"))
    d.camera((0.3, 1.8, 3.2), (0.0, 0.3, 0.0), 42.0)
    d.sun((-0.4, -1.0, -0.6), 3.0)
    return d


def hdri_map(w=64, h=32):
    """Sky gradient, darker ground and one bright smooth spot (azimuth u = 0.6, 35 degrees up)."""
    g = np.mgrid[0:h, 0:w] + 0.5
    v, u = g[0] / h, g[1] / w
    v = 1.0 - v  # v = 0.5 + asin(y) / pi, rows from the top
    el = (v - 0.5) * math.pi
    ph = (u - 0.5) * 2 * math.pi  # atan2(z, x)
    dirs = np.stack([np.cos(el) * np.cos(ph), np.sin(el), np.cos(el) * np.sin(ph)], axis=-1)
    sky = np.where(el[..., None] > 0, [0.35, 0.5, 0.8], [0.25, 0.18, 0.12]) * (0.6 + 0.4 * np.abs(np.sin(el)))[..., None]
    sel, sph = math.radians(35.0), (0.6 - 0.5) * 2 * math.pi
    sd = np.array([math.cos(sel) * math.cos(sph), math.sin(sel), math.cos(sel) * math.sin(sph)])
    cosang = np.clip(dirs @ sd, -1, 1)
    spot = 40.0 * np.exp((cosang - 1.0) / 0.01)  # ~8 degrees wide
    img = sky + spot[..., None] * np.array([1.0, 0.9, 0.75])
    return img.astype(np.float32)


def hdri_only():
    """Three spheres (white diffuse, rough gold, glossy dark plastic) on a floor, lit only by
    tests/data/scenes/hdri_spot.exr; the map is seen directly above the horizon."""
    d = Doc("clpt tests/reference/make_test_scenes.py: hdri_only")
    pos, nrm, _, _, idx = uv_sphere(0.4, 24, 48)
    sph = d.geometry(pos, nrm, idx)
    for x, (name, base, m, r) in zip((-0.9, 0.0, 0.9), (("white", (0.8, 0.8, 0.8), 0.0, 1.0),
                                                       ("gold", (1.0, 0.78, 0.35), 1.0, 0.35),
                                                       ("plastic", (0.05, 0.05, 0.06), 0.0, 0.25))):
        d.node(mesh=d.mesh(sph, d.material(name, base, m, r), name), translation=[x, 0.4, 0.0])
    fp, fn, _, _, fi = quad((0, 0, 0), (2.5, 0, 0), (0, 0, -2.5))
    d.node(mesh=d.mesh(d.geometry(fp, fn, fi), d.material("floor", (0.5, 0.5, 0.5), 0.0, 0.9), "floor"))
    d.camera((0.0, 0.9, 3.0), (0.0, 0.5, 0.0), 45.0)
    return d


def transparent():
    """A sphere and a box floating in nothing, lit by the sun and the (hidden) constant sky; the
    film is transparent: alpha = coverage, no background where camera rays escape."""
    d = Doc("clpt tests/reference/make_test_scenes.py: transparent")
    pos, nrm, _, _, idx = uv_sphere(0.5, 24, 48)
    d.node(mesh=d.mesh(d.geometry(pos, nrm, idx), d.material("sphere", (0.85, 0.3, 0.2), 0.0, 0.4), "sphere"),
           translation=[-0.45, 0.0, 0.0])
    bp, bn, bi = box((0.0, 0.0, 0.0), (0.3, 0.3, 0.3))
    d.node(mesh=d.mesh(d.geometry(bp, bn, bi), d.material("box", (0.8, 0.8, 0.85), 1.0, 0.5), "box"),
           translation=[0.55, 0.1, 0.1], rotation=[0.0, 0.3826834, 0.0, 0.9238795])
    d.camera((0.0, 0.6, 2.6), (0.05, 0.0, 0.0), 42.0)
    d.sun((-0.3, -0.8, -0.5), 2.0)
    return d


BUILDERS = {"mr_spheres": mr_spheres, "textured_normal": textured_normal, "sun_only": sun_only,
            "hdri_only": hdri_only, "transparent": transparent}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--references", action="store_true", help="also render the Mitsuba references")
    ap.add_argument("--only", nargs="*", help="reference names (default: all)")
    args = ap.parse_args()
    os.makedirs(SCENES, exist_ok=True)
    for name, build in BUILDERS.items():
        build().write(os.path.join(SCENES, name + ".gltf"))
    with open(os.path.join(SCENES, "hdri_spot.exr"), "wb") as f:
        f.write(exr_bytes(hdri_map()))
    print("scenes written to", SCENES)
    if not args.references:
        return 0
    os.makedirs(REFS, exist_ok=True)
    for name, r in REFERENCES.items():
        if args.only and name not in args.only:
            continue
        cmd = [sys.executable, os.path.join(HERE, "mitsuba_reference.py"), "render",
               os.path.relpath(os.path.join(DATA, r["scene"])), "--out", os.path.relpath(os.path.join(REFS, name)),
               "--width", str(SIZE), "--height", str(SIZE), "--spp", str(r["spp"]), "--passes", str(r["passes"]),
               "--max-depth", str(r["max_depth"]), "--seed", "1", "--quiet"]
        if "background" in r:
            cmd += ["--background", r["background"]]
        if "hdri" in r:
            cmd += ["--hdri", os.path.relpath(os.path.join(DATA, r["hdri"]))]
        if r.get("transparent"):
            cmd += ["--transparent"]
        print(" ".join(cmd), flush=True)
        subprocess.run(["nice", "-n", "10"] + cmd, check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
