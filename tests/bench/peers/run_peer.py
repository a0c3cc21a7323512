#!/usr/bin/env python3
"""Renders a glTF scene with a peer renderer (Mitsuba 3 or Blender Cycles) at increasing time
budgets, for `clpt bench`: the same scene, camera, resolution, path length, environment and
pixel filter as clpt.

    run_peer.py {mitsuba,cycles} SCENE --out-dir DIR --budgets 0.5,1,2 --width W --height H
                [--max-depth D] [--hdri MAP --hdri-strength S --hdri-rotation R] [--lambert]
                [--seed N]

`run_peer.py {mitsuba,cycles} --check` exits 0 when the renderer's module can be imported.

Output: for each budget an EXR DIR/<renderer>_<k>.exr (linear RGBA, row 0 at the top), and on stdout
one line per image, `image SPP SECONDS PATH`, plus `load_seconds X` (scene import and build) and
`warmup_seconds X` (first render: Mitsuba's JIT compile, Cycles' BVH/kernel set-up), which are not in
SECONDS. Timed: the render calls and the read-back of the image only.

Mitsuba 3 (tests/reference/mitsuba_reference.py builds the scene: the glTF BRDF as a Python BSDF, or
Lambert with --lambert; llvm_ad_rgb unless CLPT_MITSUBA_VARIANT says otherwise), path integrator,
independent sampler, box filter: progressive, as clpt renders. Chunks of 4 samples a call
until the first budget is passed, 16 after it (each chunk size JIT-compiled once, in the warm-up); a
budget's image is the mean of the chunks so far; SECONDS the render time so far.

Blender Cycles (bpy): the glTF through bpy.ops.import_scene.gltf (lights "RAW": intensities as-is,
as the shared references), CPU, every bounce limit = max depth - 1 (clpt's max depth counts surface
interactions, Cycles' max_bounces the bounces after the first), no denoising, no adaptive sampling,
no clamping, filter glossy 0, light threshold 0, caustics on, light tree on, persistent data (the BVH is
built once, in the warm-up), pixel filter BOX 1 px (Cycles' box filter of width 1: each pixel
averages radiance over exactly its own square, clpt's filter), Standard view transform. Cycles
cannot add samples to a finished render, so each budget is its own render with spp = the rate
measured so far x the budget; SECONDS is that render's wall time (which includes Cycles' per-render
scene sync, small with persistent data, and the EXR write of a few ms).
"""
import argparse
import json
import math
import os
import struct
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def parse_budgets(s):
    b = [float(x) for x in s.split(",") if x]
    if not b or any(x <= 0 for x in b) or b != sorted(b):
        raise SystemExit("--budgets needs increasing positive seconds")
    return b


def gltf_json(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] == b"glTF":
        n = struct.unpack_from("<I", data, 12)[0]
        return json.loads(data[20:20 + n])
    return json.loads(data)


def first_camera_node(g):
    """The first camera node in scene-graph pre-order (clpt's camera 0)."""
    nodes = g.get("nodes", [])
    scene = g.get("scenes", [{}])[g.get("scene", 0)] if g.get("scenes") else {"nodes": list(range(len(nodes)))}
    stack = list(reversed(scene.get("nodes", [])))
    while stack:
        i = stack.pop()
        if "camera" in nodes[i]:
            return nodes[i], g["cameras"][nodes[i]["camera"]]
        stack.extend(reversed(nodes[i].get("children", [])))
    return None, None


# ---------------------------------------------------------------------------------------------
# ---- Mitsuba 3 ----
# ---------------------------------------------------------------------------------------------

def mitsuba_available():
    try:
        import mitsuba  # noqa: F401
        return True
    except Exception:
        return False


def run_mitsuba(args):
    sys.path.insert(0, os.path.join(HERE, "..", "..", "reference"))
    t0 = time.perf_counter()
    import numpy as np
    import mitsuba_reference as mr  # sets the variant
    mi = mr.mi
    ns = argparse.Namespace(scene=args.scene, width=args.width, height=args.height, max_depth=args.max_depth,
                            transparent=False, lambert=args.lambert, no_sun=False, hdri=args.hdri,
                            hdri_strength=args.hdri_strength, hdri_rotation=args.hdri_rotation,
                            background=[0.0, 0.0, 0.0])
    scene, _ = mr.build_scene(ns)
    print(f"load_seconds {time.perf_counter() - t0:.3f}")
    print(f"variant {mi.variant()}")
    small, big = 4, 16
    t0 = time.perf_counter()
    for c in (small, big):  # JIT-compile both chunk sizes outside the timing
        np.array(mi.render(scene, spp=c, seed=999999))
    print(f"warmup_seconds {time.perf_counter() - t0:.3f}")
    acc = np.zeros((args.height, args.width, 4))
    spp, secs, call = 0, 0.0, 0
    for k, budget in enumerate(args.budgets):
        while secs < budget:
            c = small if secs < args.budgets[0] else big
            t = time.perf_counter()
            img = np.array(mi.render(scene, spp=c, seed=args.seed * 1000003 + call), dtype=np.float64)
            acc += img * c
            secs += time.perf_counter() - t
            spp += c
            call += 1
        out = os.path.join(args.out_dir, f"mitsuba_{k}.exr")
        mean = (acc / spp).astype(np.float32)
        if mean.shape[2] == 4:
            mean[:, :, 3] = 1.0
        mi.Bitmap(np.ascontiguousarray(mean), mi.Bitmap.PixelFormat.RGBA).write(out)
        print(f"image {spp} {secs:.4f} {out}", flush=True)
    return 0


# ---------------------------------------------------------------------------------------------
# ---- Blender Cycles ----
# ---------------------------------------------------------------------------------------------

def cycles_available():
    try:
        import bpy  # noqa: F401
        return True
    except Exception:
        return False


def make_lambert(bpy):
    """Every Principled BSDF replaced by a Diffuse BSDF of the same base colour, plus its emission."""
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        nt = mat.node_tree
        for node in list(nt.nodes):
            if node.type != "BSDF_PRINCIPLED":
                continue
            diff = nt.nodes.new("ShaderNodeBsdfDiffuse")
            base = node.inputs["Base Color"]
            if base.is_linked:
                nt.links.new(base.links[0].from_socket, diff.inputs["Color"])
            else:
                diff.inputs["Color"].default_value = base.default_value
            shader = diff.outputs["BSDF"]
            es, ec = node.inputs["Emission Strength"], node.inputs["Emission Color"]
            if es.default_value > 0 or es.is_linked:
                em = nt.nodes.new("ShaderNodeEmission")
                if ec.is_linked:
                    nt.links.new(ec.links[0].from_socket, em.inputs["Color"])
                else:
                    em.inputs["Color"].default_value = ec.default_value
                if es.is_linked:
                    nt.links.new(es.links[0].from_socket, em.inputs["Strength"])
                else:
                    em.inputs["Strength"].default_value = es.default_value
                add = nt.nodes.new("ShaderNodeAddShader")
                nt.links.new(shader, add.inputs[0])
                nt.links.new(em.outputs["Emission"], add.inputs[1])
                shader = add.outputs["Shader"]
            for link in list(node.outputs["BSDF"].links):
                nt.links.new(shader, link.to_socket)


def run_cycles(args):
    t0 = time.perf_counter()
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.abspath(args.scene), export_import_convert_lighting_mode="RAW")
    sc = bpy.context.scene
    # The camera: clpt's camera 0 (first camera node, pre-order), vertical field of view as in the file.
    node, cam = first_camera_node(gltf_json(args.scene))
    cams = [o for o in sc.objects if o.type == "CAMERA"]
    if not cams:
        raise SystemExit(f"{args.scene}: no camera")
    obj = next((o for o in cams if node and o.name == node.get("name")), cams[0])
    sc.camera = obj
    if cam and cam.get("type") == "perspective":
        obj.data.sensor_fit = "VERTICAL"
        obj.data.angle_y = float(cam["perspective"]["yfov"])
    for o in sc.objects:
        if o.type == "LIGHT" and o.data.type == "SUN":
            o.data.angle = 0.0  # a delta light, as KHR_lights_punctual's directional light
    if args.lambert:
        make_lambert(bpy)
    # World: black, or the equirect map (Blender's mapping of a glTF direction (x, y, z), which the
    # importer turns into Blender's (x, -z, y): u = 0.5 + atan2(z, x)/2pi, v = 0.5 + asin(y)/pi,
    # clpt's orientation at rotation 0; a rotation R about glTF +Y is one about Blender +Z).
    world = bpy.data.worlds.new("bench")
    sc.world = world
    world.use_nodes = True
    nt = world.node_tree
    bg = nt.nodes["Background"]
    if args.hdri:
        env = nt.nodes.new("ShaderNodeTexEnvironment")
        env.image = bpy.data.images.load(os.path.abspath(args.hdri))
        env.interpolation = "Linear"
        env.projection = "EQUIRECTANGULAR"
        if args.hdri_rotation:
            tc = nt.nodes.new("ShaderNodeTexCoord")
            mp = nt.nodes.new("ShaderNodeMapping")
            mp.inputs["Rotation"].default_value[2] = -math.radians(args.hdri_rotation)
            nt.links.new(tc.outputs["Generated"], mp.inputs["Vector"])
            nt.links.new(mp.outputs["Vector"], env.inputs["Vector"])
        nt.links.new(env.outputs["Color"], bg.inputs["Color"])
        bg.inputs["Strength"].default_value = args.hdri_strength
    else:
        bg.inputs["Color"].default_value = (0, 0, 0, 1)
        bg.inputs["Strength"].default_value = 0.0
    r = sc.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y, r.resolution_percentage = args.width, args.height, 100
    r.use_persistent_data = True
    r.film_transparent = False
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_mode = "RGBA"
    r.image_settings.color_depth = "32"
    r.image_settings.exr_codec = "ZIP"
    sc.view_settings.view_transform = "Standard"
    sc.view_settings.look = "None"
    sc.view_settings.exposure = 0.0
    sc.view_settings.gamma = 1.0
    c = sc.cycles
    c.device = "CPU"
    c.use_adaptive_sampling = False
    c.use_denoising = False
    bounces = max(0, args.max_depth - 1)
    for a in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces", "volume_bounces",
              "transparent_max_bounces"):
        setattr(c, a, bounces)
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0
    c.light_sampling_threshold = 0.0
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.filter_type = "BOX"
    c.filter_width = 1.0
    c.seed = args.seed
    print(f"load_seconds {time.perf_counter() - t0:.3f}")

    def render(spp, path):
        c.samples = spp
        r.filepath = path
        t = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        return time.perf_counter() - t

    tmp = os.path.join(args.out_dir, "cycles_warmup.exr")
    warm = render(1, tmp)
    rate_spp, rate_s = 4, render(4, tmp)  # the rate estimate, refined by every render
    print(f"warmup_seconds {warm:.3f}")
    for k, budget in enumerate(args.budgets):
        spp = max(1, int(round(budget * rate_spp / max(rate_s, 1e-6))))
        out = os.path.join(args.out_dir, f"cycles_{k}.exr")
        secs = render(spp, out)
        rate_spp, rate_s = spp, secs
        print(f"image {spp} {secs:.4f} {out}", flush=True)
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("renderer", choices=["mitsuba", "cycles"])
    ap.add_argument("scene", nargs="?")
    ap.add_argument("--check", action="store_true", help="exit 0 if the renderer can be imported")
    ap.add_argument("--out-dir")
    ap.add_argument("--budgets", type=parse_budgets, default=[1.0])
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=128)
    ap.add_argument("--max-depth", type=int, default=65, help="clpt's max depth (surface interactions)")
    ap.add_argument("--hdri")
    ap.add_argument("--hdri-strength", type=float, default=1.0)
    ap.add_argument("--hdri-rotation", type=float, default=0.0)
    ap.add_argument("--lambert", action="store_true", help="Lambert materials (base colour / pi)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.check:
        ok = mitsuba_available() if args.renderer == "mitsuba" else cycles_available()
        return 0 if ok else 1
    if not args.scene or not args.out_dir:
        ap.error("SCENE and --out-dir are needed")
    os.makedirs(args.out_dir, exist_ok=True)
    return run_mitsuba(args) if args.renderer == "mitsuba" else run_cycles(args)


if __name__ == "__main__":
    sys.exit(main())
