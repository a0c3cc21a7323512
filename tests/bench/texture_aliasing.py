#!/usr/bin/env python3
"""Texture aliasing on a real scene (issue #4 item 3): mip levels chosen by ray cones against a single
bilinear tap of level 0, on RoughnessSpheresGrid at low resolution.

The scene's textures have no sampler (filtering left to the renderer: clpt uses trilinear mips at
the ray cone's level of detail). A copy with every texture's sampler set to minFilter LINEAR reads
level 0 only, one bilinear tap. The reference is the pixel integral of the level-0 image: the
level-0 copy rendered at 4x the resolution in each axis and box-downsampled (each low-resolution
pixel is the mean of 16 sub-pixels, so it averages the same square), at many samples per pixel.
Printed: relMSE (mean over pixels and RGB of (t - r)^2 / (r^2 + 0.01)) of each filtering at each
spp against that reference, averaged over seeds. Needs only numpy; clpt writes PFM files.

    python3 tests/bench/texture_aliasing.py build/release/host/clpt \
        ../shared/scenes/RoughnessSpheresGrid/PBR_RoughnessLevels_Grid.cam.gltf --size 64
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np


def read_pfm(path):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        w, h = (int(x) for x in f.readline().split())
        scale = float(f.readline())
        data = np.fromfile(f, dtype="<f4" if scale < 0 else ">f4")
    ch = 3 if kind == b"PF" else 1
    return data.reshape(h, w, ch)[::-1].astype(np.float64)  # PFM rows run bottom to top


def render(clpt, scene, size, spp, seed, out, extra):
    cmd = [clpt, "render", scene, "--width", str(size), "--height", str(size), "--spp", str(spp),
           "--seed", str(seed), "--quiet", "-o", out] + extra
    t0 = time.time()
    subprocess.run(cmd, check=True)
    return read_pfm(out), time.time() - t0


def rel_mse(t, r):
    return float(np.mean((t - r) ** 2 / (r * r + 0.01)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("clpt")
    ap.add_argument("scene")
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--spp", default="4,16,64")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--ref-spp", type=int, default=256, help="per sub-pixel of the 4x reference")
    ap.add_argument("--max-depth", type=int, default=16)
    ap.add_argument("--device", default=None)
    args = ap.parse_args()
    extra = ["--max-depth", str(args.max_depth)] + (["--device", args.device] if args.device else [])
    tmp = tempfile.mkdtemp(prefix="clpt-aliasing-")
    try:
        src_dir = os.path.dirname(os.path.abspath(args.scene))
        g = json.load(open(args.scene))
        g["samplers"] = [{"magFilter": 9729, "minFilter": 9729}]  # LINEAR: level 0, one bilinear tap
        for t in g.get("textures", []):
            t["sampler"] = 0
        for key in ("buffers", "images"):  # URIs relative to the original folder
            for item in g.get(key, []):
                if "uri" in item and not item["uri"].startswith("data:"):
                    os.symlink(os.path.join(src_dir, item["uri"]), os.path.join(tmp, item["uri"]))
        level0 = os.path.join(tmp, "level0.gltf")
        json.dump(g, open(level0, "w"))
        k = 4
        ref, ref_s = render(args.clpt, level0, args.size * k, args.ref_spp, 12345,
                            os.path.join(tmp, "ref.pfm"), extra)
        ref = ref.reshape(args.size, k, args.size, k, -1).mean(axis=(1, 3))
        print(f"reference: level 0 at {args.size * k}^2, {args.ref_spp} spp, box-downsampled to "
              f"{args.size}^2 ({args.ref_spp * k * k} samples a pixel), {ref_s:.1f} s")
        print()
        print("| spp | relMSE, ray-cone mips | relMSE, level 0 (one bilinear tap) | mips / level 0 |")
        print("|---:|---:|---:|---:|")
        for spp in (int(s) for s in args.spp.split(",")):
            err = {}
            for name, scene in (("mips", args.scene), ("level0", level0)):
                e = [rel_mse(render(args.clpt, scene, args.size, spp, 1000 + s,
                                    os.path.join(tmp, f"{name}.pfm"), extra)[0], ref)
                     for s in range(args.seeds)]
                err[name] = float(np.mean(e))
            print(f"| {spp} | {err['mips']:.3e} | {err['level0']:.3e} | {err['mips'] / err['level0']:.3f} |")
            sys.stdout.flush()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
