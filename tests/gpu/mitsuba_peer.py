#!/usr/bin/env python3
"""Mitsuba 3 as clpt's peer on the GPU machine (issue #3): samples per second on the same scene.

Renders a glTF scene with Mitsuba 3's own BSDFs (not the Python glTF BSDF of
tests/reference/mitsuba_reference.py, which would slow Mitsuba down): `diffuse` for materials that
are dielectric with roughness 1 (the Cornell box), `principled` (base colour, metallic, roughness
factors) otherwise. Textures and normal maps are ignored: for DamagedHelmetGrid this is the
"untextured" scene the issue quotes Mitsuba's speed for. The glTF reading (mesh flattening, camera,
sun, emission) is mitsuba_reference.py's.

Timing: one untimed render (JIT compilation, scene upload), then --calls timed calls of mi.render
with --spp each (seeds differ), each followed by a device synchronisation. Prints one JSON line:
{"renderer", "variant", "scene", "width", "height", "max_depth", "spp", "seconds", "samples_per_s",
"first_call_s"}. max_depth follows clpt's convention (scattering events); Mitsuba gets +1.

    CLPT_MITSUBA_VARIANT=cuda_ad_rgb python3 tests/gpu/mitsuba_peer.py SCENE.gltf --width 1920 \
        --height 1080 --max-depth 65 --spp 16 --calls 8 [--hdri FILE]
"""
import argparse
import json
import math
import os
import sys
import time

os.environ.setdefault("CLPT_MITSUBA_VARIANT", "cuda_ad_rgb")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))
import numpy as np  # noqa: E402
import mitsuba_reference as mr  # noqa: E402

mi = mr.mi
dr = mr.dr


def native_bsdf(g, mat_index):
    if mat_index is None:
        return {"type": "principled", "base_color": {"type": "rgb", "value": [1.0, 1.0, 1.0]},
                "metallic": 1.0, "roughness": 1.0}
    pbr = g.field("materials", mat_index).get("pbrMetallicRoughness", {})
    bc = [float(x) for x in pbr.get("baseColorFactor", [1, 1, 1, 1])[:3]]
    metallic = float(pbr.get("metallicFactor", 1.0))
    roughness = float(pbr.get("roughnessFactor", 1.0))
    if metallic == 0.0 and roughness == 1.0:
        bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": bc}}
    else:
        bsdf = {"type": "principled", "base_color": {"type": "rgb", "value": bc},
                "metallic": metallic, "roughness": roughness}
    return {"type": "twosided", "bsdf": bsdf}


def build(args):
    g = mr.Gltf(args.scene)
    prims, camera, sun = mr.flatten(g)
    if camera is None:
        raise SystemExit(f"{args.scene}: no camera")
    textures = mr.TextureCache(g)
    m = camera["matrix"]
    origin = m[:3, 3]
    fwd = m[:3, :3] @ np.array([0.0, 0.0, -1.0])
    up = m[:3, :3] @ np.array([0.0, 1.0, 0.0])
    d = {"type": "scene"}
    d["sensor"] = {
        "type": "perspective", "fov_axis": "y", "fov": math.degrees(camera["yfov"]),
        "near_clip": 1e-4, "far_clip": 1e7,
        "to_world": mi.ScalarTransform4f().look_at(origin=[float(x) for x in origin],
                                                   target=[float(x) for x in origin + fwd],
                                                   up=[float(x) for x in up]),
        "film": {"type": "hdrfilm", "width": args.width, "height": args.height,
                 "rfilter": {"type": "box"}},
        "sampler": {"type": "independent", "sample_count": 1},
    }
    d["integrator"] = {"type": "path", "max_depth": args.max_depth + 1}
    bsdfs, triangles = {}, 0
    for k, pr in enumerate(prims):
        if pr.material not in bsdfs:
            _, emission = mr.make_bsdf(g, textures, pr.material, False)
            bsdfs[pr.material] = (mi.load_dict(native_bsdf(g, pr.material)), emission)
        bsdf, emission = bsdfs[pr.material]
        props = mi.Properties()
        props["bsdf"] = bsdf
        if emission is not None:
            props["emitter"] = mi.load_dict({"type": "area", "radiance": emission})
        nv, nf = len(pr.positions), len(pr.indices) // 3
        triangles += nf
        mesh = mi.Mesh(pr.name, nv, nf, props, has_vertex_normals=pr.normals is not None,
                       has_vertex_texcoords=pr.uv is not None)
        p = mi.traverse(mesh)
        p["vertex_positions"] = mi.Float(pr.positions.astype(np.float32).reshape(-1))
        p["faces"] = mi.UInt32(pr.indices.astype(np.uint32))
        if pr.normals is not None:
            p["vertex_normals"] = mi.Float(pr.normals.astype(np.float32).reshape(-1))
        if pr.uv is not None:  # textured emission (DamagedHelmet) needs them
            p["vertex_texcoords"] = mi.Float(pr.uv.astype(np.float32).reshape(-1))
        p.update()
        d[f"shape_{k}"] = mesh
    if sun is not None:
        d["sun"] = {"type": "directional", "direction": [float(x) for x in sun["direction"]],
                    "irradiance": {"type": "rgb", "value": [float(x) for x in sun["irradiance"]]}}
    if args.hdri:
        bmp, to_world = mr.hdri_to_mitsuba(mr.load_hdri(args.hdri), 0.0)
        d["env"] = {"type": "envmap", "bitmap": bmp, "to_world": mi.ScalarTransform4f(to_world.tolist())}
    return mi.load_dict(d), triangles


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--max-depth", type=int, default=65)
    ap.add_argument("--spp", type=int, default=16, help="samples per pixel per mi.render call")
    ap.add_argument("--calls", type=int, default=8, help="timed calls")
    ap.add_argument("--hdri", default=None)
    ap.add_argument("--out", default=None, help="write the last call's image (EXR)")
    args = ap.parse_args()
    scene, triangles = build(args)
    t0 = time.perf_counter()
    img = mi.render(scene, spp=args.spp, seed=0)
    dr.eval(img)
    dr.sync_thread()
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    for c in range(args.calls):
        img = mi.render(scene, spp=args.spp, seed=c + 1)
        dr.eval(img)
        dr.sync_thread()
    seconds = time.perf_counter() - t0
    if args.out:
        mi.util.write_bitmap(args.out, img)
    samples = args.width * args.height * args.spp * args.calls
    print(json.dumps({"renderer": f"mitsuba {mi.__version__}", "variant": mi.variant(),
                      "scene": os.path.basename(args.scene), "triangles": triangles,
                      "width": args.width, "height": args.height, "max_depth": args.max_depth,
                      "spp": args.spp * args.calls, "seconds": round(seconds, 4),
                      "samples_per_s": round(samples / seconds), "first_call_s": round(first, 3)}))


if __name__ == "__main__":
    main()
