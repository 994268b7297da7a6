#!/usr/bin/python3
"""@brief Writes a synthetic CT-like int16 volume (body, lungs, spine, ribs, noise) as raw + JSON.

Slab by slab, so memory stays bounded whatever the size. Values are HU (stored = HU): air -1000,
fat -100, soft tissue 40, lungs -850, bone 400..1200, -1024 outside the scan's circular field of
view, plus Gaussian noise smoothed over 3 pixels in-plane the way a reconstruction kernel
correlates it. The seed fixes the output, so every run compresses the same bytes.
"""
import argparse
import json
import pathlib

import numpy as np


def slab(z0, count, nx, ny, nz, rng):
    y, x = np.mgrid[0:ny, 0:nx].astype(np.float32)
    cx, cy = (nx - 1) / 2, (ny - 1) / 2
    out = np.empty((count, ny, nx), np.float32)
    for k in range(count):
        t = (z0 + k) / max(nz - 1, 1)
        # The body narrows toward the shoulders and widens at the pelvis.
        ax = nx * (0.40 + 0.04 * np.sin(2 * np.pi * t))
        ay = ny * (0.28 + 0.02 * np.cos(3 * np.pi * t))
        u, v = (x - cx) / ax, (y - cy - 0.05 * ny) / ay
        r2 = u * u + v * v
        img = np.full((ny, nx), -1000.0, np.float32)
        img[r2 < 1.0] = -100.0                          # subcutaneous fat
        img[r2 < 0.80] = 40.0                           # muscle and organs
        if t > 0.55:                                    # lungs in the upper part
            for side in (-1, 1):
                lu, lv = (u - side * 0.42) / 0.30, (v + 0.05) / 0.55
                img[lu * lu + lv * lv < 1.0] = -850.0
        ribs = (r2 > 0.70) & (r2 < 0.76) & (np.cos(np.arctan2(v, u) * 12 + 10 * t) > 0.3)
        img[ribs & (t > 0.35)] = 700.0
        su, sv = u / 0.10, (v - 0.62) / 0.12             # vertebral body with a denser cortex
        s2 = su * su + sv * sv
        img[s2 < 1.0] = 1200.0
        img[s2 < 0.6] = 400.0
        out[k] = img
    noise = rng.normal(0.0, 18.0, out.shape).astype(np.float32)
    noise = (noise + np.roll(noise, 1, 2) + np.roll(noise, -1, 2)) / 3 ** 0.5
    noise = (noise + np.roll(noise, 1, 1) + np.roll(noise, -1, 1)) / 3 ** 0.5
    out += np.where(out > -1000.0, noise, noise * 0.3)
    fov = (x - cx) ** 2 + (y - cy) ** 2 > (min(nx, ny) / 2) ** 2
    out[:, fov] = -1024.0
    return np.clip(np.rint(out), -1024, 3071).astype("<i2")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("output", help="path of the .raw to write; the .json goes next to it")
    ap.add_argument("--dims", type=int, nargs=3, default=[512, 512, 1024])
    ap.add_argument("--spacing", type=float, nargs=3, default=[0.7, 0.7, 0.8])
    ap.add_argument("--seed", type=int, default=20261214)
    a = ap.parse_args()
    nx, ny, nz = a.dims
    raw = pathlib.Path(a.output)
    rng = np.random.default_rng(a.seed)
    with open(raw, "wb") as f:
        for z0 in range(0, nz, 32):
            slab(z0, min(32, nz - z0), nx, ny, nz, rng).tofile(f)
    raw.with_suffix(".json").write_text(json.dumps(
        {"dims": [nx, ny, nz], "spacing": a.spacing, "dtype": "int16", "origin": [0, 0, 0]}))


if __name__ == "__main__":
    main()
