#!/usr/bin/python3
"""@brief The CPU reference's endoscopy mode on the shipped tracheal view of the bundled CT:
ms per frame with pixel-space coherence off and at several tolerances, the fraction of rays
cast, and the error against the per-pixel image (PSNR of the colour, depth error in mm).

  /usr/bin/python3 tests/bench/endoscopy/endoscopy_bench.py --bin build/bin [--runs 3]

Ingests the bundled CT into /tmp/lightbox-bench/endoscopy (once) and prints a Markdown table
and a JSON line per configuration. A hand-run benchmark, not a timed test.
"""
import argparse
import json
import math
import pathlib
import statistics
import subprocess
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[3]
SCRATCH = pathlib.Path("/tmp/lightbox-bench/endoscopy")

# (label, pixel_coherence or None)
CONFIGS = [
    ("per pixel", None),
    ("tile 8, colour 0.01, depth 0.25 mm", {"color_tolerance": 0.01, "depth_tolerance_mm": 0.25}),
    ("tile 8, colour 0.03, depth 1 mm (default)", {}),
    ("tile 8, colour 0.1, depth 4 mm", {"color_tolerance": 0.1, "depth_tolerance_mm": 4}),
    ("tile 16, colour 0.03, depth 1 mm", {"tile": 16}),
]


def read_pfm(path):
    with open(path, "rb") as f:
        magic = f.readline().strip()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    c = 3 if magic == b"PF" else 1
    return np.flipud(data.reshape(h, w, c))  # PFM rows run bottom to top


def render(bin_dir, store, scene, out, threads):
    cmd = [str(bin_dir / "lightbox-node"), "render", "--reference", "--float",
           "--store", str(store), "--display", str(ROOT / "config/displays/endoscope-512.json"),
           "--scene", str(scene), "--out", str(out), "--threads", str(threads)]
    subprocess.run(cmd, check=True, capture_output=True)
    stats = json.loads((out / "render-stats.json").read_text())
    return stats["images"][0]["ms"], stats["renderer_stats"]["fraction_cast"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", type=pathlib.Path, default=ROOT / "build/bin")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--data", type=pathlib.Path, default=ROOT.parent / "shared/data",
                    help="the shared test data (../shared/data)")
    a = ap.parse_args()
    SCRATCH.mkdir(parents=True, exist_ok=True)
    store = SCRATCH / "ct.lbx"
    if not store.exists():
        subprocess.run([str(a.bin / "lightbox-ingest"),
                        str(a.data / "dicom/ct-abdomen-philips"),
                        "-o", str(store), "--progress", "none"], check=True)
    base_scene = json.loads((ROOT / "config/scenes/ct-endoscopy.json").read_text())
    rows, reference = [], None
    for label, coherence in CONFIGS:
        scene = dict(base_scene)
        if coherence is not None:
            scene["quality"] = {"pixel_coherence": coherence}
        path = SCRATCH / "scene.json"
        path.write_text(json.dumps(scene))
        out = SCRATCH / "out"
        times = []
        for _ in range(a.runs):
            ms, fraction = render(a.bin, store, path, out, a.threads)
            times.append(ms)
        colour, depth = read_pfm(out / "view-000.pfm"), read_pfm(out / "depth-000.pfm")[..., 0]
        if reference is None:
            reference = (colour, depth)
        mse = float(np.mean((np.clip(colour, 0, 1) - np.clip(reference[0], 0, 1)) ** 2))
        both = (depth >= 0) & (reference[1] >= 0)
        err = np.abs(depth - reference[1])[both]
        row = {"config": label, "ms_median": statistics.median(times), "ms_all": times,
               "fraction_cast": fraction,
               "psnr_db": math.inf if mse == 0 else 10 * math.log10(1 / mse),
               "depth_err_mean_mm": float(err.mean()), "depth_err_p99_mm": float(np.quantile(err, 0.99)),
               "depth_err_max_mm": float(err.max()),
               "hit_mask_differs": int(np.count_nonzero((depth >= 0) != (reference[1] >= 0)))}
        rows.append(row)
        print(json.dumps(row), file=sys.stderr)
    print("| configuration | ms (median of %d) | rays cast | PSNR dB | depth error mean / p99 / max mm |"
          % a.runs)
    print("|---|---|---|---|---|")
    for r in rows:
        print("| %s | %.0f | %.1f%% | %s | %.3f / %.3f / %.3f |" % (
            r["config"], r["ms_median"], 100 * r["fraction_cast"],
            "exact" if math.isinf(r["psnr_db"]) else "%.1f" % r["psnr_db"],
            r["depth_err_mean_mm"], r["depth_err_p99_mm"], r["depth_err_max_mm"]))


if __name__ == "__main__":
    main()
