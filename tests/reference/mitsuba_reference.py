#!/usr/bin/env python3
"""Reference renders of glTF 2.0 scenes by Mitsuba 3, independent of clpt.

The script reads the glTF file itself (JSON, buffers, accessors, node graph, camera, materials,
textures, KHR_lights_punctual, KHR_materials_emissive_strength), builds Mitsuba meshes from numpy
arrays and shades them with the glTF 2.0 metallic-roughness BRDF of the specification (Appendix B),
written here as a Mitsuba BSDF in Python. The material model is the only thing this and clpt share:
no clpt code, no clpt loader, no clpt sampler.

Output for `--out STEM`: STEM.exr (mean image, linear RGBA, alpha = coverage), STEM.var.exr (per pixel
and channel the variance of that mean, estimated from K independent passes with different seeds) and
STEM.meta.json (renderer version, spp, seeds, size, scene, command).

Conventions (the ones clpt documents):
- `--max-depth D` is clpt's: the number of scattering events whose lighting is computed (0 = emitters
  seen directly, 1 = direct lighting); Mitsuba's path integrator gets max_depth = D + 1.
- Box pixel filter one pixel wide; first camera of the scene in node pre-order; yfov vertical.
- Emission = emissiveFactor x KHR_materials_emissive_strength x emissiveTexture (sRGB), front side.
- Directional light: irradiance = intensity x colour on a surface facing it, travelling along the
  node's -Z.
- HDRI: for a world direction (x, y, z), u = 0.5 + atan2(z, x) / (2 pi), v = 0.5 + asin(y) / pi, image
  row from the top = (1 - v) * height, bilinear between texel centres, u wrapping, v clamped.
- Single-scattering BRDF (clpt's --no-energy-compensation). Surfaces reflect on both sides (the
  shading side is the side the ray arrives from), as in clpt.

Run `python3 mitsuba_reference.py selftest` to check the HDRI orientation and the BSDF (white furnace,
reciprocity, sampling against eval). See README.md beside this file.
"""
import argparse
import base64
import datetime
import glob
import json
import math
import os
import struct
import sys
import tempfile
import time

import numpy as np


def _find_libllvm():
    """Mitsuba's llvm variants need libLLVM >= 16 (Debian 12: libllvm19)."""
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return
    for pattern in ("/usr/lib/x86_64-linux-gnu/libLLVM.so.1[6-9]*", "/usr/lib/x86_64-linux-gnu/libLLVM-1[6-9].so*",
                    "/usr/lib/*/libLLVM.so.[2-9][0-9]*", "/usr/lib/llvm-*/lib/libLLVM.so*"):
        hits = sorted(glob.glob(pattern))
        if hits:
            os.environ["DRJIT_LIBLLVM_PATH"] = hits[-1]
            return


_find_libllvm()
import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402

# The variant must be set before the BSDF class below is defined (mi.BSDF depends on it).
VARIANT = os.environ.get("CLPT_MITSUBA_VARIANT", "llvm_ad_rgb")
mi.set_variant(VARIANT)


class GltfError(Exception):
    """A glTF file this script cannot read: the message names the file and the field."""


# ---------------------------------------------------------------------------------------------
# ---- glTF reading: JSON, buffers, accessors ----
# ---------------------------------------------------------------------------------------------

_COMPONENT = {5120: (np.int8, 127.0), 5121: (np.uint8, 255.0), 5122: (np.int16, 32767.0),
              5123: (np.uint16, 65535.0), 5125: (np.uint32, None), 5126: (np.float32, None)}
_TYPE_SIZE = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


class Gltf:
    def __init__(self, path):
        self.path = path
        self.base_dir = os.path.dirname(os.path.abspath(path))
        with open(path, "rb") as f:
            data = f.read()
        self.glb_bin = None
        if data[:4] == b"glTF":
            if len(data) < 20:
                raise GltfError(f"{path}: GLB header truncated")
            _, _, length = struct.unpack_from("<III", data, 0)
            if length > len(data):
                raise GltfError(f"{path}: GLB length {length} > file size {len(data)}")
            off, js = 12, None
            while off + 8 <= length:
                clen, ctype = struct.unpack_from("<II", data, off)
                chunk = data[off + 8:off + 8 + clen]
                if ctype == 0x4E4F534A:
                    js = chunk
                elif ctype == 0x004E4942 and self.glb_bin is None:
                    self.glb_bin = chunk
                off += 8 + clen
            if js is None:
                raise GltfError(f"{path}: GLB has no JSON chunk")
            data = js
        try:
            self.j = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise GltfError(f"{path}: not valid glTF JSON: {e}")
        if not str(self.j.get("asset", {}).get("version", "")).startswith("2"):
            raise GltfError(f"{path}: asset.version is not 2.x")
        supported = {"KHR_materials_emissive_strength", "KHR_lights_punctual"}
        for ext in self.j.get("extensionsRequired", []):
            if ext not in supported:
                raise GltfError(f"{path}: extensionsRequired '{ext}' is not supported by this script")
        self._buffers = {}
        self.warnings = []

    def field(self, name, index):
        arr = self.j.get(name, [])
        if not isinstance(index, int) or index < 0 or index >= len(arr):
            raise GltfError(f"{self.path}: {name}[{index}] does not exist ({len(arr)} present)")
        return arr[index]

    def _read_uri(self, uri, what):
        if uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            if ";base64" not in head:
                raise GltfError(f"{self.path}: {what}.uri: only base64 data URIs are supported")
            return base64.b64decode(payload)
        from urllib.parse import unquote
        p = os.path.join(self.base_dir, unquote(uri))
        try:
            with open(p, "rb") as f:
                return f.read()
        except OSError as e:
            raise GltfError(f"{self.path}: {what}.uri '{uri}': {e.strerror}")

    def buffer(self, i):
        if i not in self._buffers:
            b = self.field("buffers", i)
            if "uri" in b:
                data = self._read_uri(b["uri"], f"buffers[{i}]")
            elif self.glb_bin is not None and i == 0:
                data = self.glb_bin
            else:
                raise GltfError(f"{self.path}: buffers[{i}] has no uri and no GLB binary chunk")
            if len(data) < b.get("byteLength", 0):
                raise GltfError(f"{self.path}: buffers[{i}].byteLength {b['byteLength']} > data {len(data)}")
            self._buffers[i] = data
        return self._buffers[i]

    def buffer_view(self, i):
        bv = self.field("bufferViews", i)
        data = self.buffer(bv["buffer"])
        off, n = bv.get("byteOffset", 0), bv["byteLength"]
        if off + n > len(data):
            raise GltfError(f"{self.path}: bufferViews[{i}] runs past the end of buffers[{bv['buffer']}]")
        return data[off:off + n], bv.get("byteStride")

    def _read_elements(self, data, stride, offset, count, ctype, ncomp, what):
        dtype, _ = _COMPONENT[ctype]
        esize = np.dtype(dtype).itemsize * ncomp
        stride = stride or esize
        if count == 0:
            return np.zeros((0, ncomp), dtype)
        need = offset + stride * (count - 1) + esize
        if need > len(data):
            raise GltfError(f"{self.path}: {what}: needs {need} bytes, the buffer view has {len(data)}")
        if stride == esize:
            return np.frombuffer(data, dtype, count * ncomp, offset).reshape(count, ncomp).copy()
        rows = np.lib.stride_tricks.as_strided(
            np.frombuffer(data, np.uint8, len(data) - offset, offset), (count, esize), (stride, 1))
        return rows.copy().view(dtype).reshape(count, ncomp)

    def accessor(self, i):
        """Accessor i as a float64 (or integer, for indices) array of shape (count, components)."""
        a = self.field("accessors", i)
        what = f"accessors[{i}]"
        ctype, atype, count = a.get("componentType"), a.get("type"), a.get("count", 0)
        if ctype not in _COMPONENT:
            raise GltfError(f"{self.path}: {what}.componentType {ctype} is not valid")
        if atype not in _TYPE_SIZE:
            raise GltfError(f"{self.path}: {what}.type '{atype}' is not valid")
        ncomp = _TYPE_SIZE[atype]
        dtype, norm = _COMPONENT[ctype]
        if "bufferView" in a:
            data, stride = self.buffer_view(a["bufferView"])
            out = self._read_elements(data, stride, a.get("byteOffset", 0), count, ctype, ncomp, what)
        else:
            out = np.zeros((count, ncomp), dtype)
        if "sparse" in a:
            sp = a["sparse"]
            n = sp["count"]
            idata, _ = self.buffer_view(sp["indices"]["bufferView"])
            idx = self._read_elements(idata, None, sp["indices"].get("byteOffset", 0), n,
                                      sp["indices"]["componentType"], 1, what + ".sparse.indices")[:, 0]
            vdata, _ = self.buffer_view(sp["values"]["bufferView"])
            vals = self._read_elements(vdata, None, sp["values"].get("byteOffset", 0), n, ctype, ncomp,
                                       what + ".sparse.values")
            if n and int(idx.max()) >= count:
                raise GltfError(f"{self.path}: {what}.sparse.indices: index {int(idx.max())} >= count {count}")
            out = out.copy()
            out[idx.astype(np.int64)] = vals
        if ctype == 5126:
            return out.astype(np.float64)
        if a.get("normalized", False):
            if norm is None:
                raise GltfError(f"{self.path}: {what}.normalized with componentType {ctype}")
            return np.maximum(out.astype(np.float64) / norm, -1.0)
        return out

    def image_bytes(self, i):
        img = self.field("images", i)
        if "uri" in img:
            return self._read_uri(img["uri"], f"images[{i}]"), img["uri"]
        if "bufferView" in img:
            data, _ = self.buffer_view(img["bufferView"])
            return data, f"images[{i}].bufferView"
        raise GltfError(f"{self.path}: images[{i}] has neither uri nor bufferView")


# ---------------------------------------------------------------------------------------------
# ---- Node graph: world transforms, meshes, camera, lights ----
# ---------------------------------------------------------------------------------------------

def _quat_to_mat(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def node_matrix(node):
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major in glTF
    m = np.eye(4)
    t = node.get("translation", [0, 0, 0])
    r = node.get("rotation", [0, 0, 0, 1])
    s = node.get("scale", [1, 1, 1])
    m[:3, :3] = _quat_to_mat(np.array(r, dtype=np.float64)) @ np.diag(s)
    m[:3, 3] = t
    return m


def walk_nodes(g):
    """(node index, world matrix) in pre-order of the default scene (children in file order)."""
    scenes = g.j.get("scenes", [])
    if scenes:
        roots = g.field("scenes", g.j.get("scene", 0)).get("nodes", [])
    else:
        children = {c for n in g.j.get("nodes", []) for c in n.get("children", [])}
        roots = [i for i in range(len(g.j.get("nodes", []))) if i not in children]
    out, stack, seen = [], [(r, np.eye(4)) for r in reversed(roots)], set()
    while stack:
        i, parent = stack.pop()
        if i in seen:
            raise GltfError(f"{g.path}: nodes[{i}] is reached twice (a cycle or a shared child)")
        seen.add(i)
        node = g.field("nodes", i)
        m = parent @ node_matrix(node)
        out.append((i, m))
        for c in reversed(node.get("children", [])):
            stack.append((c, m))
    return out


def generate_tangents(pos, nrm, uv, idx):
    """Per-vertex tangents from UV derivatives (accumulated per triangle, Gram-Schmidt against the
    normal, handedness from the bitangent), for normal maps on meshes without TANGENT."""
    t_acc = np.zeros_like(pos)
    b_acc = np.zeros_like(pos)
    tri = idx.reshape(-1, 3)
    p0, p1, p2 = pos[tri[:, 0]], pos[tri[:, 1]], pos[tri[:, 2]]
    w0, w1, w2 = uv[tri[:, 0]], uv[tri[:, 1]], uv[tri[:, 2]]
    e1, e2 = p1 - p0, p2 - p0
    d1, d2 = w1 - w0, w2 - w0
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    r = np.where(np.abs(det) > 1e-20, 1.0 / np.where(det == 0, 1, det), 0.0)[:, None]
    sdir = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r
    tdir = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r
    for k in range(3):
        np.add.at(t_acc, tri[:, k], sdir)
        np.add.at(b_acc, tri[:, k], tdir)
    t = t_acc - nrm * np.sum(nrm * t_acc, axis=1, keepdims=True)
    ln = np.linalg.norm(t, axis=1, keepdims=True)
    t = np.where(ln > 0, t / np.where(ln == 0, 1, ln), 0.0)
    # glTF: bitangent = cross(normal, tangent.xyz) * w
    w = np.where(np.sum(np.cross(nrm, t) * b_acc, axis=1) < 0.0, -1.0, 1.0)
    return t, w


class Primitive:
    pass


def flatten(g):
    """Every triangle primitive of the default scene in world space, the first camera, the sun."""
    prims, camera, sun = [], None, None
    lights = g.j.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    for ni, m in walk_nodes(g):
        node = g.field("nodes", ni)
        if "camera" in node and camera is None:
            cam = g.field("cameras", node["camera"])
            if cam.get("type") != "perspective":
                raise GltfError(f"{g.path}: cameras[{node['camera']}].type '{cam.get('type')}': only "
                                "perspective cameras are supported")
            camera = {"yfov": float(cam["perspective"]["yfov"]), "matrix": m, "node": ni}
        lp = node.get("extensions", {}).get("KHR_lights_punctual")
        if lp is not None:
            li = lp.get("light")
            if not isinstance(li, int) or li < 0 or li >= len(lights):
                raise GltfError(f"{g.path}: nodes[{ni}].extensions.KHR_lights_punctual.light {li} does not exist")
            light = lights[li]
            if light.get("type") == "directional":
                if sun is None:
                    d = m[:3, :3] @ np.array([0.0, 0.0, -1.0])
                    col = np.array(light.get("color", [1, 1, 1]), dtype=np.float64)
                    sun = {"direction": d / np.linalg.norm(d), "irradiance": col * float(light.get("intensity", 1.0))}
                else:
                    g.warnings.append(f"nodes[{ni}]: a second directional light is ignored (clpt has one sun)")
            else:
                g.warnings.append(f"nodes[{ni}]: KHR_lights_punctual '{light.get('type')}' light ignored")
        if "mesh" not in node:
            continue
        mesh = g.field("meshes", node["mesh"])
        nmat = np.linalg.inv(m[:3, :3]).T
        flip = np.linalg.det(m[:3, :3]) < 0.0
        for pi, p in enumerate(mesh.get("primitives", [])):
            what = f"meshes[{node['mesh']}].primitives[{pi}]"
            if p.get("mode", 4) != 4:
                g.warnings.append(f"{what}: mode {p.get('mode')} (not triangles) skipped")
                continue
            at = p.get("attributes", {})
            if "POSITION" not in at:
                raise GltfError(f"{g.path}: {what}.attributes has no POSITION")
            pos = g.accessor(at["POSITION"])
            n = len(pos)
            idx = g.accessor(p["indices"])[:, 0].astype(np.int64) if "indices" in p else np.arange(n)
            if len(idx) % 3:
                raise GltfError(f"{g.path}: {what}.indices: count {len(idx)} is not a multiple of 3")
            if len(idx) and (idx.max() >= n or idx.min() < 0):
                raise GltfError(f"{g.path}: {what}.indices: index {int(idx.max())} >= vertex count {n}")
            pr = Primitive()
            pr.name = f"{mesh.get('name', 'mesh')}_{node['mesh']}_{pi}_n{ni}"
            pr.material = p.get("material")
            pr.positions = pos @ m[:3, :3].T + m[:3, 3]
            pr.normals = None
            if "NORMAL" in at:
                nn = g.accessor(at["NORMAL"]) @ nmat.T
                ln = np.linalg.norm(nn, axis=1, keepdims=True)
                pr.normals = nn / np.where(ln > 0, ln, 1)
            pr.uv = g.accessor(at["TEXCOORD_0"])[:, :2] if "TEXCOORD_0" in at else None
            pr.tangents = pr.tangent_w = None
            if "TANGENT" in at:
                t4 = g.accessor(at["TANGENT"])
                t = t4[:, :3] @ m[:3, :3].T
                pr.tangents = t
                pr.tangent_w = np.where(t4[:, 3] < 0, -1.0, 1.0) * (-1.0 if flip else 1.0)
            tri = idx.reshape(-1, 3)
            if flip:  # a mirroring transform turns the winding around (glTF 3.7.4)
                tri = tri[:, [0, 2, 1]]
            # degenerate (zero-area) triangles are dropped, as clpt does
            a = pr.positions[tri[:, 1]] - pr.positions[tri[:, 0]]
            b = pr.positions[tri[:, 2]] - pr.positions[tri[:, 0]]
            keep = np.linalg.norm(np.cross(a, b), axis=1) > 0.0
            pr.indices = tri[keep].reshape(-1)
            if len(pr.indices):
                prims.append(pr)
    return prims, camera, sun


# ---------------------------------------------------------------------------------------------
# ---- Textures ----
# ---------------------------------------------------------------------------------------------

def srgb_to_linear(c):
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


_WRAP = {10497: "repeat", 33071: "clamp", 33648: "mirror"}


class TextureCache:
    """glTF textures as Mitsuba bitmap textures: texels decoded to linear floats first (sRGB for
    colour), then bilinear (or nearest) filtering of those, no mip maps."""

    def __init__(self, g):
        self.g = g
        self.images = {}
        self.cache = {}

    def _decode(self, image_index):
        if image_index not in self.images:
            data, name = self.g.image_bytes(image_index)
            suffix = ".png" if data[:4] == b"\x89PNG" else ".jpg"
            with tempfile.NamedTemporaryFile(suffix=suffix, delete=False) as f:
                f.write(data)
                tmp = f.name
            try:
                bmp = mi.Bitmap(tmp)
            except Exception as e:  # Mitsuba raises RuntimeError for undecodable images
                raise GltfError(f"{self.g.path}: images[{image_index}] '{name}': cannot decode: {e}")
            finally:
                os.unlink(tmp)
            arr = np.array(bmp)
            if arr.ndim == 2:
                arr = arr[:, :, None]
            if arr.dtype == np.uint8:
                scale = 255.0
            elif arr.dtype == np.uint16:
                scale = 65535.0
            else:
                raise GltfError(f"{self.g.path}: images[{image_index}]: unsupported texel type {arr.dtype}")
            v = arr.astype(np.float64) / scale
            ch = v.shape[2]
            if ch in (1, 2):  # grey (+ alpha): replicate grey into RGB
                v = np.concatenate([v[:, :, :1]] * 3 + ([v[:, :, 1:2]] if ch == 2 else []), axis=2)
            self.images[image_index] = v
        return self.images[image_index]

    def get(self, tex_info, srgb, what, scale=None, alpha=False):
        """A Mitsuba texture for a textureInfo (None when absent); `scale` multiplies RGB. With
        `alpha`, the texture's A channel (1 where the image has none) in all three channels."""
        if tex_info is None:
            return None
        if tex_info.get("texCoord", 0) != 0:
            raise GltfError(f"{self.g.path}: {what}.texCoord {tex_info['texCoord']}: only TEXCOORD_0 is supported")
        if "KHR_texture_transform" in tex_info.get("extensions", {}):
            raise GltfError(f"{self.g.path}: {what}: KHR_texture_transform is not supported by this script")
        tex = self.g.field("textures", tex_info["index"])
        if "source" not in tex:
            raise GltfError(f"{self.g.path}: textures[{tex_info['index']}] has no source")
        sampler = self.g.field("samplers", tex["sampler"]) if "sampler" in tex else {}
        ws, wt = sampler.get("wrapS", 10497), sampler.get("wrapT", 10497)
        if ws != wt:
            self.g.warnings.append(f"{what}: wrapS != wrapT; Mitsuba uses wrapS for both")
        if sampler.get("minFilter", 9987) not in (9728, 9729):
            self.g.warnings.append(f"{what}: minFilter with mip maps: rendered without mip maps")
        nearest = sampler.get("magFilter", 9729) == 9728
        key = (tex["source"], srgb, ws, nearest, None if scale is None else tuple(scale), alpha)
        if key not in self.cache:
            v = self._decode(tex["source"])
            rgb = v[:, :, :3]
            if alpha:
                a = v[:, :, 3:4] if v.shape[2] == 4 else np.ones_like(v[:, :, :1])
                rgb = np.concatenate([a] * 3, axis=2)
            if srgb:
                rgb = srgb_to_linear(rgb)
            if scale is not None:
                rgb = rgb * np.asarray(scale, dtype=np.float64)[None, None, :]
            bmp = mi.Bitmap(np.ascontiguousarray(rgb.astype(np.float32)), mi.Bitmap.PixelFormat.RGB)
            self.cache[key] = mi.load_dict({
                "type": "bitmap", "bitmap": bmp, "raw": True,
                "filter_type": "nearest" if nearest else "bilinear",
                "wrap_mode": _WRAP.get(ws, "repeat")})
        return self.cache[key]


# ---------------------------------------------------------------------------------------------
# ---- The glTF 2.0 metallic-roughness BRDF (specification, Appendix B) ----
# ---------------------------------------------------------------------------------------------
#
#   f = (1 - metallic) (1 - F_d(V.H)) baseColor / pi  +  F(V.H) Vis D
#   F   = F0 + (1 - F0) (1 - |V.H|)^5,   F0 = mix(0.04, baseColor, metallic)
#   F_d = the same Fresnel with F0 = 0.04 (the dielectric layer over the diffuse base)
#   D   = a^2 / (pi ((N.H)^2 (a^2 - 1) + 1)^2),   a = roughness^2
#   Vis = 1 / (2 (N.L sqrt(N.V^2 (1 - a^2) + a^2) + N.V sqrt(N.L^2 (1 - a^2) + a^2)))
#
# KHR_materials_ior and KHR_materials_specular change the dielectric layer as clpt does
# (kernels/bsdf_gltf.cl): F_d = s (F0d + (1 - F0d)(1 - |V.H|)^5), F0d = min(((ior - 1)/(ior + 1))^2
# specularColor, 1) (ior 0: 1 specularColor), s = specular; the metal's F stays Schlick of the
# base colour, and the diffuse base gets 1 - max(F_d) = 1 - s Schlick(max(F0d)). Without the
# extensions F0d = 0.04, s = 1: the formulas above.
#
# Mitsuba's contract: eval returns f * cos(theta_light); sample returns f * cos / pdf.
# Sampling: GGX visible normals (Mitsuba's MicrofacetDistribution) or cosine-weighted, chosen per
# sample with a probability from the Fresnel-weighted lobe albedos; pdf = the mixture's.

MIN_ALPHA = 1e-3  # keeps a^2 representable for roughness 0


class GltfBSDF(mi.BSDF):
    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        self.base_factor = mi.Color3f(1.0)
        self.metallic_factor = 1.0
        self.roughness_factor = 1.0
        self.base_tex = None
        self.mr_tex = None
        self.normal_tex = None
        self.normal_scale = 1.0
        self.spec_f0 = mi.Color3f(0.04)  # ((ior - 1)/(ior + 1))^2 x specularColorFactor
        self.spec_factor = 1.0           # specularFactor
        self.spec_tex = None             # specularTexture (A, in all channels)
        self.spec_color_tex = None       # specularColorTexture (sRGB)
        self.lambert = False
        flags = (mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide |
                 mi.BSDFFlags.BackSide | mi.BSDFFlags.SpatiallyVarying)
        self.m_components = [mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide,
                             mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide]
        self.m_flags = flags

    # ---- material values and the shading frame at a hit ----
    def _surface(self, si, active):
        base = mi.Color3f(self.base_factor)
        if self.base_tex is not None:
            base *= self.base_tex.eval(si, active)
        metallic = mi.Float(self.metallic_factor)
        roughness = mi.Float(self.roughness_factor)
        if self.mr_tex is not None:
            mr = self.mr_tex.eval(si, active)
            metallic *= mr.z
            roughness *= mr.y
        if self.lambert:
            metallic = mi.Float(0.0)
        f0d = mi.Color3f(self.spec_f0)
        if self.spec_color_tex is not None:
            f0d *= self.spec_color_tex.eval(si, active)
        f0d = dr.minimum(f0d, 1.0)
        spec = mi.Float(self.spec_factor)
        if self.spec_tex is not None:
            spec *= self.spec_tex.eval(si, active).x
        alpha = dr.maximum(roughness * roughness, MIN_ALPHA)
        ng = mi.Vector3f(si.n)
        ns = mi.Vector3f(si.sh_frame.n)
        ns = dr.select(dr.dot(ns, ng) < 0.0, -ns, ns)
        if self.normal_tex is not None:
            c = mi.Vector3f(self.normal_tex.eval(si, active))
            mm = (2.0 * c - 1.0) * mi.Vector3f(self.normal_scale, self.normal_scale, 1.0)
            t = mi.Vector3f(si.shape.eval_attribute_3("vertex_tangent", si, active))
            w = si.shape.eval_attribute_1("vertex_tangent_w", si, active)
            t = t - ns * dr.dot(ns, t)
            t_len = dr.norm(t)
            ok = t_len > 0.0
            t = t / dr.select(ok, t_len, 1.0)
            b = dr.select(w < 0.0, -1.0, 1.0) * dr.cross(ns, t)
            mapped = mm.x * t + mm.y * b + mm.z * ns
            m_len = dr.norm(mapped)
            ok &= m_len > 0.0
            ns = dr.select(ok, mapped / dr.select(ok, m_len, 1.0), ns)
        # shade on the side the ray came from
        wo = si.to_world(si.wi)
        back = dr.dot(ng, wo) < 0.0
        ng = dr.select(back, -ng, ng)
        ns = dr.select(back, -ns, ns)
        ns = dr.select(dr.dot(ns, wo) <= 0.0, ng, ns)
        return (base, f0d, spec, metallic), alpha, ng, ns, wo

    @staticmethod
    def _spec_probability(layers, n_dot_v, lambert):
        if lambert:
            return mi.Float(0.0)
        base, f0d, spec, metallic = layers
        f0 = dr.lerp(spec * f0d, base, metallic)
        f90 = dr.lerp(spec, 1.0, metallic)
        fw = dr.power(dr.clip(1.0 - n_dot_v, 0.0, 1.0), 5.0)
        ws = mi.luminance(f0 + (f90 - f0) * fw)
        f0m = dr.maximum(f0d.x, dr.maximum(f0d.y, f0d.z))
        wd = (1.0 - metallic) * mi.luminance(base) * (1.0 - spec * (f0m + (1.0 - f0m) * fw))
        return dr.select(wd <= 0.0, 1.0, dr.select(ws <= 0.0, 0.0, dr.clip(ws / (ws + wd), 0.1, 0.9)))

    def _eval_world(self, layers, alpha, ng, ns, wo, wi):
        """f * cos and the sampling pdf for light direction wi (world)."""
        n_dot_v = dr.dot(ns, wo)
        n_dot_l = dr.dot(ns, wi)
        valid = (n_dot_v > 0.0) & (n_dot_l > 0.0) & (dr.dot(ng, wi) > 0.0)
        base, f0d, spec, metallic = layers
        if self.lambert:
            value = base * dr.inv_pi * n_dot_l
            pdf = n_dot_l * dr.inv_pi
            return dr.select(valid, value, 0.0), dr.select(valid, pdf, 0.0)
        h = dr.normalize(wo + wi)
        n_dot_h = dr.clip(dr.dot(ns, h), 0.0, 1.0)
        v_dot_h = dr.clip(dr.dot(wo, h), 0.0, 1.0)
        a2 = alpha * alpha
        f0 = dr.lerp(spec * f0d, base, metallic)
        f90 = dr.lerp(spec, 1.0, metallic)
        fw = dr.power(1.0 - v_dot_h, 5.0)
        fresnel = f0 + (f90 - f0) * fw
        dd = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0
        d = a2 / (dr.pi * dd * dd)
        nv = dr.maximum(n_dot_v, 0.0)
        nl = dr.maximum(n_dot_l, 0.0)
        vis = 0.5 / (nl * dr.sqrt(nv * nv * (1.0 - a2) + a2) + nv * dr.sqrt(nl * nl * (1.0 - a2) + a2))
        specular = fresnel * (vis * d)
        f0m = dr.maximum(f0d.x, dr.maximum(f0d.y, f0d.z))
        diffuse = base * ((1.0 - metallic) * (1.0 - spec * (f0m + (1.0 - f0m) * fw)) * dr.inv_pi)
        value = (specular + diffuse) * n_dot_l
        g1 = 2.0 * nv / (nv + dr.sqrt(a2 + (1.0 - a2) * nv * nv))
        p_spec = self._spec_probability(layers, n_dot_v, False)
        pdf = p_spec * d * g1 / (4.0 * nv) + (1.0 - p_spec) * nl * dr.inv_pi
        return dr.select(valid, value, 0.0), dr.select(valid, pdf, 0.0)

    def eval_pdf(self, ctx, si, wo, active=True):
        layers, alpha, ng, ns, v = self._surface(si, active)
        value, pdf = self._eval_world(layers, alpha, ng, ns, v, si.to_world(wo))
        return dr.select(active, value, 0.0), dr.select(active, pdf, 0.0)

    def eval(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[0]

    def pdf(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[1]

    def sample(self, ctx, si, sample1, sample2, active=True):
        layers, alpha, ng, ns, v = self._surface(si, active)
        frame = mi.Frame3f(ns)
        v_local = frame.to_local(v)
        p_spec = self._spec_probability(layers, v_local.z, self.lambert)
        pick_spec = sample1 < p_spec
        distr = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)
        m, _ = distr.sample(v_local, sample2)
        l_spec = mi.reflect(v_local, m)
        l_diff = mi.warp.square_to_cosine_hemisphere(sample2)
        l_local = dr.select(pick_spec, l_spec, l_diff)
        wi = dr.normalize(frame.to_world(l_local))
        value, pdf = self._eval_world(layers, alpha, ng, ns, v, wi)
        ok = active & (pdf > 0.0) & (v_local.z > 0.0)
        bs = dr.zeros(mi.BSDFSample3f)
        bs.wo = si.to_local(wi)
        bs.pdf = dr.select(ok, pdf, 0.0)
        bs.eta = 1.0
        bs.sampled_type = dr.select(pick_spec, mi.UInt32(+mi.BSDFFlags.GlossyReflection),
                                    mi.UInt32(+mi.BSDFFlags.DiffuseReflection))
        bs.sampled_component = dr.select(pick_spec, mi.UInt32(1), mi.UInt32(0))
        weight = dr.select(ok, value / dr.select(ok, pdf, 1.0), 0.0)
        return bs, weight

    def traverse(self, callback):
        pass

    def parameters_changed(self, keys):
        pass

    def to_string(self):
        return "GltfBSDF[]"


mi.register_bsdf("gltf_mr", lambda props: GltfBSDF(props))


def make_bsdf(g, textures, mat_index, lambert):
    bsdf = GltfBSDF(mi.Properties())
    bsdf.lambert = lambert
    if mat_index is None:  # glTF default material: white, metallic 1, roughness 1
        bsdf.base_factor = mi.Color3f(1.0)
        return bsdf, None
    mat = g.field("materials", mat_index)
    what = f"materials[{mat_index}]"
    if mat.get("alphaMode", "OPAQUE") != "OPAQUE":
        g.warnings.append(f"{what}.alphaMode {mat['alphaMode']}: rendered opaque by this script")
    if not mat.get("doubleSided", False):
        g.warnings.append(f"{what}: single-sided; this script renders every surface two-sided "
                          "(clpt hides the back: avoid seeing back faces in reference scenes)")
    pbr = mat.get("pbrMetallicRoughness", {})
    bc = pbr.get("baseColorFactor", [1, 1, 1, 1])
    bsdf.base_factor = mi.Color3f(float(bc[0]), float(bc[1]), float(bc[2]))
    bsdf.metallic_factor = float(pbr.get("metallicFactor", 1.0))
    bsdf.roughness_factor = float(pbr.get("roughnessFactor", 1.0))
    bsdf.base_tex = textures.get(pbr.get("baseColorTexture"), True, what + ".pbrMetallicRoughness.baseColorTexture")
    bsdf.mr_tex = textures.get(pbr.get("metallicRoughnessTexture"), False,
                               what + ".pbrMetallicRoughness.metallicRoughnessTexture")
    if "normalTexture" in mat:
        bsdf.normal_tex = textures.get(mat["normalTexture"], False, what + ".normalTexture")
        bsdf.normal_scale = float(mat["normalTexture"].get("scale", 1.0))
    # KHR_materials_ior / KHR_materials_specular: the dielectric layer
    exts = mat.get("extensions", {})
    ior = float(exts.get("KHR_materials_ior", {}).get("ior", 1.5))
    if not (ior == 0.0 or ior >= 1.0):
        raise GltfError(f"{g.path}: {what}.extensions.KHR_materials_ior.ior {ior} is neither 0 nor >= 1")
    r = 1.0 if ior == 0.0 else (ior - 1.0) / (ior + 1.0)
    spec = exts.get("KHR_materials_specular", {})
    sc = [float(x) for x in spec.get("specularColorFactor", [1, 1, 1])]
    bsdf.spec_f0 = mi.Color3f(r * r * sc[0], r * r * sc[1], r * r * sc[2])
    bsdf.spec_factor = float(spec.get("specularFactor", 1.0))
    sw = what + ".extensions.KHR_materials_specular"
    bsdf.spec_tex = textures.get(spec.get("specularTexture"), False, sw + ".specularTexture", alpha=True)
    bsdf.spec_color_tex = textures.get(spec.get("specularColorTexture"), True, sw + ".specularColorTexture")
    # emission
    ef = np.array(mat.get("emissiveFactor", [0, 0, 0]), dtype=np.float64)
    strength = float(mat.get("extensions", {}).get("KHR_materials_emissive_strength", {})
                     .get("emissiveStrength", 1.0))
    emission = None
    if np.any(ef * strength > 0):
        if mat.get("doubleSided", False):
            g.warnings.append(f"{what}: double-sided emission; Mitsuba's area lights emit from the front only")
        if "emissiveTexture" in mat:
            emission = textures.get(mat["emissiveTexture"], True, what + ".emissiveTexture", scale=ef * strength)
        else:
            emission = {"type": "rgb", "value": [float(x) for x in ef * strength]}
    return bsdf, emission


# ---------------------------------------------------------------------------------------------
# ---- Mitsuba scene ----
# ---------------------------------------------------------------------------------------------

def hdri_to_mitsuba(img, rotation_deg=0.0):
    """An equirect map in the glTF/clpt convention (texel centres at ((i + 0.5) / W, (j + 0.5) / H),
    bilinear, u wraps, v clamps) as a Mitsuba envmap. Mitsuba 3.9's envmap puts texel columns at the
    same u but rows at v = j / (H' - 1) (corners aligned): with H' = 2H + 1 rows its rows fall on the
    map's texel centres (odd j) and midway between them (even j), so its bilinear interpolation
    reproduces the map's exactly (both are linear between those points, constant outside the
    centres). The to_world rotation maps Mitsuba's direction_to_uv onto u = 0.5 + atan2(z, x)/2pi."""
    h, w = img.shape[:2]
    rows = np.empty((2 * h + 1, w, 3), dtype=np.float64)
    rows[1::2] = img[:, :, :3]
    rows[2:-1:2] = 0.5 * (img[:-1, :, :3] + img[1:, :, :3])
    rows[0] = img[0, :, :3]
    rows[-1] = img[-1, :, :3]
    r = math.radians(rotation_deg)
    # local (x', y', z') = (-z, y, x): atan2(x', -z') = atan2(-z, -x) = atan2(z, x) + pi
    base = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    rot = np.array([[math.cos(r), 0.0, math.sin(r), 0.0], [0.0, 1.0, 0.0, 0.0],
                    [-math.sin(r), 0.0, math.cos(r), 0.0], [0.0, 0.0, 0.0, 1.0]])
    return mi.Bitmap(np.ascontiguousarray(rows.astype(np.float32)), mi.Bitmap.PixelFormat.RGB), rot @ base


def load_hdri(path):
    bmp = mi.Bitmap(path)
    bmp = bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False)
    return np.array(bmp).astype(np.float64)


def build_scene(args):
    g = Gltf(args.scene)
    prims, camera, sun = flatten(g)
    if camera is None:
        raise GltfError(f"{args.scene}: the scene has no camera node (this script renders the first camera)")
    textures = TextureCache(g)
    mats = {}
    d = {"type": "scene"}
    m = camera["matrix"]
    origin = m[:3, 3]
    fwd = m[:3, :3] @ np.array([0.0, 0.0, -1.0])
    up = m[:3, :3] @ np.array([0.0, 1.0, 0.0])
    d["sensor"] = {
        "type": "perspective", "fov_axis": "y", "fov": math.degrees(camera["yfov"]),
        "near_clip": 1e-4, "far_clip": 1e7,
        "to_world": mi.ScalarTransform4f().look_at(origin=[float(x) for x in origin],
                                                   target=[float(x) for x in origin + fwd],
                                                   up=[float(x) for x in up]),
        "film": {"type": "hdrfilm", "width": args.width, "height": args.height, "pixel_format": "rgba",
                 "component_format": "float32", "rfilter": {"type": "box"}},
        "sampler": {"type": "independent", "sample_count": 1},
    }
    d["integrator"] = {"type": "path", "max_depth": args.max_depth + 1, "hide_emitters": bool(args.transparent)}
    for k, pr in enumerate(prims):
        key = pr.material
        if key not in mats:
            mats[key] = make_bsdf(g, textures, key, args.lambert)
        bsdf, emission = mats[key]
        props = mi.Properties()
        props["bsdf"] = bsdf
        if emission is not None:
            props["emitter"] = mi.load_dict({"type": "area", "radiance": emission})
        nv, nf = len(pr.positions), len(pr.indices) // 3
        has_uv = pr.uv is not None
        mesh = mi.Mesh(pr.name, nv, nf, props, has_vertex_normals=pr.normals is not None,
                       has_vertex_texcoords=has_uv)
        p = mi.traverse(mesh)
        p["vertex_positions"] = mi.Float(pr.positions.astype(np.float32).reshape(-1))
        p["faces"] = mi.UInt32(pr.indices.astype(np.uint32))
        if pr.normals is not None:
            p["vertex_normals"] = mi.Float(pr.normals.astype(np.float32).reshape(-1))
        if has_uv:
            p["vertex_texcoords"] = mi.Float(pr.uv.astype(np.float32).reshape(-1))
        p.update()
        if bsdf.normal_tex is not None:
            if not has_uv:
                raise GltfError(f"{args.scene}: {pr.name}: normalTexture without TEXCOORD_0")
            if pr.tangents is None:
                nrm = pr.normals if pr.normals is not None else None
                if nrm is None:
                    raise GltfError(f"{args.scene}: {pr.name}: normal map without NORMAL is not supported")
                pr.tangents, pr.tangent_w = generate_tangents(pr.positions, nrm, pr.uv, pr.indices)
            mesh.add_attribute("vertex_tangent", 3, mi.Float(pr.tangents.astype(np.float32).reshape(-1)))
            mesh.add_attribute("vertex_tangent_w", 1, mi.Float(pr.tangent_w.astype(np.float32)))
        d[f"shape_{k}"] = mesh
    if sun is not None and not args.no_sun:
        d["sun"] = {"type": "directional", "direction": [float(x) for x in sun["direction"]],
                    "irradiance": {"type": "rgb", "value": [float(x) for x in sun["irradiance"]]}}
    if args.hdri:
        bmp, to_world = hdri_to_mitsuba(load_hdri(args.hdri), args.hdri_rotation)
        d["env"] = {"type": "envmap", "bitmap": bmp, "scale": float(args.hdri_strength),
                    "to_world": mi.ScalarTransform4f(to_world.tolist())}
    elif any(c > 0 for c in args.background):
        d["env"] = {"type": "constant", "radiance": {"type": "rgb", "value": list(args.background)}}
    return mi.load_dict(d), g


def render(args):
    t0 = time.time()
    scene, g = build_scene(args)
    k = args.passes
    if args.spp % k:
        raise SystemExit(f"--spp {args.spp} is not a multiple of --passes {k}")
    per_pass = args.spp // k
    chunk = min(per_pass, args.spp_per_call)
    while per_pass % chunk:
        chunk -= 1
    total = np.zeros((args.height, args.width, 4))
    total2 = np.zeros_like(total)
    seeds = []
    for b in range(k):
        acc = np.zeros_like(total)
        for c in range(per_pass // chunk):
            seed = args.seed * 1000003 + b * 1009 + c
            seeds.append(seed)
            img = np.array(mi.render(scene, spp=chunk, seed=seed), dtype=np.float64)
            acc += img
        acc /= per_pass // chunk
        total += acc
        total2 += acc * acc
        if not args.quiet:
            print(f"pass {b + 1}/{k} done, {time.time() - t0:.1f} s", file=sys.stderr)
    mean = total / k
    var_of_mean = np.maximum(total2 / k - mean * mean, 0.0) * k / (k - 1) / k
    wall = time.time() - t0
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    for name, arr in ((args.out + ".exr", mean), (args.out + ".var.exr", var_of_mean)):
        mi.Bitmap(np.ascontiguousarray(arr.astype(np.float32)), mi.Bitmap.PixelFormat.RGBA).write(name)
    meta = {
        "image": os.path.basename(args.out) + ".exr",
        "variance": os.path.basename(args.out) + ".var.exr",
        "format": "OpenEXR float32 RGBA, linear radiance, row 0 = top; alpha: with --transparent the coverage "
                  "(fraction of camera rays that hit geometry), else Mitsuba's (1 wherever an environment is "
                  "seen); .var.exr = per pixel and channel the variance of the mean, sample variance of the "
                  "`passes` pass means / passes",
        "renderer": "Mitsuba 3 (path integrator, " + mi.variant() + "), glTF metallic-roughness BRDF in Python "
                    "(tests/reference/mitsuba_reference.py)" + (" in pure-Lambert mode" if args.lambert else ""),
        "renderer_version": mi.__version__, "drjit_version": dr.__version__,
        "scene": os.path.relpath(os.path.abspath(args.scene), os.path.dirname(os.path.abspath(args.out))),
        "width": args.width, "height": args.height, "spp": args.spp, "passes": k, "spp_per_pass": per_pass,
        "seed": args.seed, "mitsuba_seeds": seeds,
        "clpt_max_depth": args.max_depth, "mitsuba_max_depth": args.max_depth + 1,
        "background": list(args.background), "transparent": bool(args.transparent),
        "hdri": os.path.basename(args.hdri) if args.hdri else None,
        "hdri_strength": args.hdri_strength, "hdri_rotation_deg": args.hdri_rotation,
        "sun": not args.no_sun, "lambert": bool(args.lambert),
        "energy_compensation": False,
        "pixel_filter": "box, 1 pixel wide", "sampler": "independent",
        "mean_rgba": [float(x) for x in mean.reshape(-1, 4).mean(axis=0)],
        "render_wall_s": round(wall, 2),
        "command": "python3 tests/reference/mitsuba_reference.py render " + " ".join(args.argv_tail),
        "warnings": g.warnings,
        "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
    with open(args.out + ".meta.json", "w") as f:
        json.dump(meta, f, indent=1)
        f.write("\n")
    if not args.quiet:
        print(f"wrote {args.out}.exr/.var.exr/.meta.json ({wall:.1f} s); mean RGBA {meta['mean_rgba']}",
              file=sys.stderr)
        for w in g.warnings:
            print("warning:", w, file=sys.stderr)


# ---------------------------------------------------------------------------------------------
# ---- Self-test: HDRI orientation, BSDF furnace / reciprocity / sampling ----
# ---------------------------------------------------------------------------------------------

def _bilinear_gltf(img, d):
    """The map's value in the glTF convention for world direction d (numpy, reference)."""
    h, w = img.shape[:2]
    u = 0.5 + math.atan2(d[2], d[0]) / (2 * math.pi)
    v = 0.5 + math.asin(max(-1.0, min(1.0, d[1]))) / math.pi
    x, y = u * w - 0.5, (1 - v) * h - 0.5
    x0, y0 = math.floor(x), math.floor(y)
    fx, fy = x - x0, y - y0
    def tex(i, j):
        return img[min(max(j, 0), h - 1), i % w]
    return ((1 - fx) * (1 - fy) * tex(x0, y0) + fx * (1 - fy) * tex(x0 + 1, y0) +
            (1 - fx) * fy * tex(x0, y0 + 1) + fx * fy * tex(x0 + 1, y0 + 1))


def selftest(_args):
    ok = True
    rng = np.random.default_rng(1)
    # HDRI: a smooth random map, Mitsuba envmap vs the convention, in many directions
    img = rng.random((8, 16, 3)) + 0.1
    bmp, to_world = hdri_to_mitsuba(img)
    env = mi.load_dict({"type": "envmap", "bitmap": bmp, "to_world": mi.ScalarTransform4f(to_world.tolist())})
    dirs = rng.normal(size=(2000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    # (not the poles themselves: there u is undefined, each renderer picks its own)
    dirs = np.concatenate([dirs, [[1, 0, 0], [0, 0, 1], [-1, 0, 0], [0, 0, -1]]])
    si = dr.zeros(mi.SurfaceInteraction3f, len(dirs))
    si.wi = -mi.Vector3f(*[mi.Float(dirs[:, c].astype(np.float32)) for c in range(3)])
    got = np.array(env.eval(si)).T
    want = np.array([_bilinear_gltf(img, dd) for dd in dirs])
    err = np.abs(got - want).max()
    print(f"HDRI orientation: max |Mitsuba - convention| over {len(dirs)} directions = {err:.2e}")
    ok &= err < 1e-3
    # Rendered check: an image centre looking along +X shows the map's centre, +Z shows u = 0.75.
    marker = np.zeros((32, 64, 3)) + 0.01
    marker[14:18, 30:34] = [10, 0, 0]   # centre: +X
    marker[14:18, 46:50] = [0, 10, 0]   # u = 0.75: +Z
    marker[0:2, :] = [0, 0, 10]         # top rows: +Y
    bmp, to_world = hdri_to_mitsuba(marker)
    for look, want_c in (([1, 0, 0], 0), ([0, 0, 1], 1)):
        sc = mi.load_dict({"type": "scene", "integrator": {"type": "path"}, "sensor": {
            "type": "perspective", "fov": 5.0,
            "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 0], target=look, up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": 8, "height": 8, "rfilter": {"type": "box"}}},
            "env": {"type": "envmap", "bitmap": bmp, "to_world": mi.ScalarTransform4f(to_world.tolist())}})
        im = np.array(mi.render(sc, spp=16))
        c = im[4, 4, :3]
        good = c[want_c] > 5 and c.sum() - c[want_c] < 1
        print(f"HDRI render looking along {look}: centre pixel {np.round(c, 3)} ({'ok' if good else 'WRONG'})")
        ok &= bool(good)
    # BSDF: white furnace (metal, white base: albedo <= 1), reciprocity, sampling weight vs eval/pdf
    # (with KHR_materials_ior / _specular layers: ior 2.5 tinted and weakened, and specular 0 — a
    # white Lambertian base, albedo 1)
    for metallic, rough, f0d, spec in ((1.0, 0.2, 0.04, 1.0), (1.0, 1.0, 0.04, 1.0), (0.0, 0.5, 0.04, 1.0),
                                       (0.0, 1.0, 0.04, 1.0), (0.0, 0.4, (3 / 7) ** 2, 0.7), (0.0, 0.3, 0.04, 0.0)):
        bsdf = GltfBSDF(mi.Properties())
        bsdf.base_factor = mi.Color3f(1.0)
        bsdf.metallic_factor, bsdf.roughness_factor = metallic, rough
        bsdf.spec_f0, bsdf.spec_factor = mi.Color3f(f0d, 0.5 * f0d, 0.1 * f0d) if spec < 1.0 else mi.Color3f(f0d), spec
        n = 200000
        si = dr.zeros(mi.SurfaceInteraction3f, n)
        si.n = mi.Normal3f(0, 0, 1)
        si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
        ct = 0.6
        si.wi = mi.Vector3f(math.sqrt(1 - ct * ct), 0, ct)
        s1 = mi.Float(rng.random(n).astype(np.float32))
        s2 = mi.Point2f(mi.Float(rng.random(n).astype(np.float32)), mi.Float(rng.random(n).astype(np.float32)))
        ctx = mi.BSDFContext()
        bs, w = bsdf.sample(ctx, si, s1, s2, True)
        albedo = float(np.array(w)[0].mean())  # channel R (white base: all equal)
        # importance check: E_sample[f cos / pdf] (sampling) vs quadrature of eval over the hemisphere
        u = mi.warp.square_to_uniform_hemisphere(s2)
        val, pdf = bsdf.eval_pdf(ctx, si, u, True)
        quad = float(np.array(val)[0].mean()) * 2 * math.pi
        pdf_int = float(np.array(pdf).mean()) * 2 * math.pi
        print(f"BSDF metallic {metallic} roughness {rough} F0d {f0d:.4f} specular {spec}: albedo by sampling "
              f"{albedo:.4f}, by quadrature "
              f"{quad:.4f}, pdf integral {pdf_int:.4f}")
        # (the pdf integrates to < 1 where reflected microfacet samples fall below the horizon)
        ok &= abs(albedo - quad) < 0.03 and albedo <= 1.01 and 0.5 < pdf_int < 1.03
    print("selftest", "passed" if ok else "FAILED")
    return 0 if ok else 1


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("render", help="render a reference: STEM.exr, STEM.var.exr, STEM.meta.json")
    r.add_argument("scene")
    r.add_argument("--out", required=True, help="output stem")
    r.add_argument("--width", type=int, default=128)
    r.add_argument("--height", type=int, default=128)
    r.add_argument("--spp", type=int, default=4096)
    r.add_argument("--passes", type=int, default=16, help="independent passes for the variance (K)")
    r.add_argument("--spp-per-call", type=int, default=256, help="samples per mi.render call (memory)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--max-depth", type=int, default=16, help="clpt's max depth (Mitsuba gets +1)")
    r.add_argument("--background", type=lambda s: [float(x) for x in s.split(",")], default=[0.0, 0.0, 0.0])
    r.add_argument("--hdri", default=None, help="equirect .exr/.hdr environment (replaces --background)")
    r.add_argument("--hdri-strength", type=float, default=1.0)
    r.add_argument("--hdri-rotation", type=float, default=0.0, help="degrees about +Y")
    r.add_argument("--no-sun", action="store_true", help="ignore the scene's directional light")
    r.add_argument("--transparent", action="store_true",
                   help="escaped camera rays add nothing (alpha 0); the environment still lights")
    r.add_argument("--lambert", action="store_true", help="pure Lambert (baseColor / pi) instead of the glTF BRDF")
    r.add_argument("--quiet", action="store_true")
    s = sub.add_parser("selftest", help="check the HDRI orientation and the BSDF")
    args = ap.parse_args(argv)
    if args.cmd == "selftest":
        return selftest(args)
    args.argv_tail = argv[1:]
    if len(args.background) != 3:
        raise SystemExit("--background needs R,G,B")
    try:
        render(args)
    except GltfError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
