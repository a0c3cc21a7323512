#!/usr/bin/env python3
"""Compares a test image with a reference: mean ratio per channel, relMSE (mean over pixels and RGB
of (t - r)^2 / (r^2 + 0.01), the definition of ../shared/references/README.md), the relMSE of 8x8
block means, and, when both variance images are given (STEM.var.exr: variance of the mean), the
per-pixel Z-test of Mitsuba's test_renders.py (both variances, Sidak-corrected alpha = 0.01, pass
when >= 99.75 % of the pixels pass).

  python3 tests/reference/compare_exr.py TEST.exr REF.exr [--test-var T.var.exr --ref-var R.var.exr]
"""
import argparse
import math
import sys

import numpy as np


def load(path):
    import mitsuba as mi  # noqa: F401 (set by mitsuba_reference's import: variant and libLLVM)
    bmp = mi.Bitmap(path)
    arr = np.array(bmp.convert(component_format=mi.Struct.Type.Float32), dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[:, :, None].repeat(3, axis=2)
    return arr[:, :, :3]


def rel_mse(t, r):
    return float(np.mean((t - r) ** 2 / (r * r + 0.01)))


def block(a, k=8):
    h, w = a.shape[0] // k * k, a.shape[1] // k * k
    return a[:h, :w].reshape(h // k, k, w // k, k, -1).mean(axis=(1, 3))


def z_test(t, tv, r, rv, alpha=0.01):
    import drjit as dr
    import mitsuba as mi  # noqa: F401
    z = np.abs(t - r) / np.sqrt(np.maximum(tv + rv, 1e-30))
    z = np.where(tv + rv > 0, z, np.where(np.abs(t - r) > 1e-6, np.inf, 0.0))
    p = 2.0 * (1.0 - 0.5 * (1.0 + np.array(dr.erf(mi.Float((z.ravel() / math.sqrt(2.0)).astype(np.float32))))))
    p = p.reshape(z.shape)
    pixels = t.shape[0] * t.shape[1]
    corrected = 1.0 - (1.0 - alpha) ** (1.0 / (pixels * 3))
    fail = (p < corrected).any(axis=2)
    return 1.0 - fail.mean(), float(p.min())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("test")
    ap.add_argument("ref")
    ap.add_argument("--test-var")
    ap.add_argument("--ref-var")
    a = ap.parse_args()
    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    import mitsuba_reference  # noqa: F401  (finds libLLVM, sets the variant)
    t, r = load(a.test), load(a.ref)
    if t.shape != r.shape:
        raise SystemExit(f"size mismatch: {t.shape} vs {r.shape}")
    ratio = t.reshape(-1, 3).mean(axis=0) / r.reshape(-1, 3).mean(axis=0)
    print(f"mean ratio test/ref (R, G, B): {ratio[0]:.4f}, {ratio[1]:.4f}, {ratio[2]:.4f}")
    print(f"relMSE: {rel_mse(t, r):.3e}   8x8-block relMSE: {rel_mse(block(t), block(r)):.3e}")
    if a.test_var and a.ref_var:
        frac, pmin = z_test(t, load(a.test_var), r, load(a.ref_var))
        print(f"Z-test: {100 * frac:.2f} % of pixels pass (need >= 99.75 %), min p {pmin:.3g}")
    elif a.test_var:
        tv = load(a.test_var)
        print(f"noise relMSE of the test image (from its variance): {float(np.mean(tv / (r * r + 0.01))):.3e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
