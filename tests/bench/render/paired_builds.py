#!/usr/bin/python3
"""Paired A/B of two lightbox-node builds on the render bench's scenes: per mode the 320x240
tile (default LOD, the median of --warm frames; DVR also --full-quality), optionally the cold
holovizio-96 frame; every round runs both builds back to back, the order alternating per
round, so drifting load on a shared machine pairs out. Prints a Markdown table of the paired
per-round ratios (new / old) of wall and process CPU time, and the samples per frame.

  /usr/bin/python3 tests/bench/render/paired_builds.py --old OLD/lightbox-node \\
      --new build/bin/lightbox-node --store ct.lbx --labels-store torso.lbx [--rounds 5] \\
      [--warm 7] [--holovizio] [--only dvr,iso]

The stores: the bundled CT and the torso label map, ingested as render_bench.py does; the
level-0 NIfTI of each (lightbox-ingest extract) is made next to it when missing.
"""
import argparse
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import time

sys.dont_write_bytecode = True
HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import bench_common as bc  # noqa: E402

MONO = HERE / "mono-320x240.json"
HOLOVIZIO = bc.ROOT / "config" / "displays" / "holovizio-96.json"


def level0(ingest, store):
    nii = store.with_suffix(".nii")
    if not nii.exists():
        subprocess.run([ingest, "extract", store, "--level", "0", "-o", nii], check=True)
    return bc.read_nifti(nii)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=pathlib.Path, required=True)
    ap.add_argument("--new", type=pathlib.Path, required=True)
    ap.add_argument("--store", type=pathlib.Path, required=True)
    ap.add_argument("--labels-store", type=pathlib.Path, required=True)
    ap.add_argument("--ingest", type=pathlib.Path, default=bc.ROOT / "build" / "bin" / "lightbox-ingest")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--warm", type=int, default=7)
    ap.add_argument("--holovizio", action="store_true", help="also the cold 96-projector frames")
    ap.add_argument("--only", default="", help="modes, comma-separated")
    ap.add_argument("--work", type=pathlib.Path, default=pathlib.Path("/tmp/lightbox-bench/paired"))
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    cases = []
    for m in ["dvr", "mip", "xray", "iso", "labels"]:
        if a.only and m not in a.only.split(","):
            continue
        store = a.labels_store if m == "labels" else a.store
        vol, vox = level0(a.ingest, store)
        cam = bc.bench_camera(vol, vox)
        tile = a.work / f"{m}.json"
        tile.write_text(json.dumps(bc.make_scene(m, cam)))
        warm = ["--warm", str(a.warm)]
        cases.append((f"{m} tile", store, MONO, tile, warm))
        if m == "dvr":
            cases.append(("dvr tile full-quality", store, MONO, tile, warm + ["--full-quality"]))
        if a.holovizio:
            lf = a.work / f"{m}-lf.json"
            lf.write_text(json.dumps(bc.make_scene(m, cam, model=bc.light_field_model(vol, vox))))
            cases.append((f"{m} holovizio-96", store, HOLOVIZIO, lf, []))
        del vol
    res = {}
    for r in range(a.rounds):
        builds = [a.old, a.new] if r % 2 == 0 else [a.new, a.old]
        for name, store, display, scene, extra in cases:
            for b in builds:
                out = a.work / "out"
                shutil.rmtree(out, ignore_errors=True)
                p = subprocess.run([b, "render", "--store", store, "--display", display,
                                    "--scene", scene, "--out", out] + extra,
                                   capture_output=True, text=True)
                if p.returncode != 0:
                    sys.exit(f"{b} {name}: {p.stderr.strip().splitlines()[-1:]}")
                s = json.loads((out / "render-stats.json").read_text())
                row = res.setdefault(name, {}).setdefault(b, {"ms": [], "cpu": [], "samples": []})
                warm = "--warm" in extra
                row["ms"].append(s["images"][0]["ms"] if warm else s["total_ms"])
                if warm:
                    row["cpu"].append(s["images"][0]["cpu_ms"])
                row["samples"].append(s.get("samples") or 0)
        print(f"round {r + 1}/{a.rounds} {time.strftime('%H:%M:%S')} load "
              f"{os.getloadavg()[0]:.1f}", file=sys.stderr, flush=True)

    def paired(o, n):
        q = sorted(y / x for x, y in zip(o, n))
        return f"{statistics.median(q):.3f} ({q[0]:.3f}-{q[-1]:.3f})"

    print("| figure | old ms | new ms | wall new/old | old CPU ms | new CPU ms | CPU new/old "
          "| samples old, new |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, d in res.items():
        o, n = d[a.old], d[a.new]
        cpu = (f"{statistics.median(o['cpu']):.1f} | {statistics.median(n['cpu']):.1f} | "
               f"{paired(o['cpu'], n['cpu'])}") if o["cpu"] else "- | - | -"
        print(f"| {name} | {statistics.median(o['ms']):.1f} | {statistics.median(n['ms']):.1f} | "
              f"{paired(o['ms'], n['ms'])} | {cpu} | {o['samples'][0]}, {n['samples'][0]} |")


if __name__ == "__main__":
    main()
