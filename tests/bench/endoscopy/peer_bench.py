#!/usr/bin/python3
"""@brief The endoscopy peer comparison: Lightbox's GPU caster against VTK's
vtkGPUVolumeRayCastMapper in iso-surface blend mode and vtkFlyingEdges3D + vtkPolyDataMapper,
at the scene's foreground threshold, on the shipped tracheal view of the bundled CT and on an
analytic capped tube; ms per warm 512x512 frame and the depth error against the CPU
reference's exact first hit (`--reference --float`), in interleaved rounds.

  /usr/bin/python3 tests/bench/endoscopy/peer_bench.py --bin build/bin [--rounds 3] \
      [--data ../shared/data] [--results docs/benchmarks/endoscopy]

VTK runs under Xvfb (llvmpipe here), one process per mapper and scene. Writes
peers.json, peers.csv and peers.png into --results, and prints a Markdown table. A hand-run
benchmark, not a timed test.
"""
import argparse
import csv
import json
import math
import os
import pathlib
import statistics
import struct
import subprocess
import sys
import time

import numpy as np

sys.dont_write_bytecode = True
ROOT = pathlib.Path(__file__).resolve().parents[3]
HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from endoscopy_bench import read_pfm  # noqa: E402

SCRATCH = pathlib.Path("/tmp/lightbox-bench/endoscopy")
DISPLAY = ROOT / "config/displays/endoscope-512.json"
SIZE = 512

# The analytic tube (voxel index = LPS mm, 1 mm voxels): an air lumen of radius R along z, closed
# by a flat plug at z = PLUG; the value is linear in the signed distance to the lumen's surface
# (-500 on it), so the threshold's iso-surface is the capped cylinder itself.
TUBE_N = (96, 96, 160)  # x, y, z
TUBE_AXIS = (47.5, 47.5)
TUBE_R = 14.0
TUBE_PLUG = 120.0
TUBE_EYE_Z = 20.0


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], check=True, capture_output=True, text=True, **kw)


def write_nifti(path, vol_zyx, spacing=1.0):
    """NIfTI-1 int16 with an sform whose LPS is index * spacing (RAS = diag(-1, -1, 1))."""
    nz, ny, nx = vol_zyx.shape
    hdr = bytearray(348)
    struct.pack_into("<i", hdr, 0, 348)
    struct.pack_into("<8h", hdr, 40, 3, nx, ny, nz, 1, 1, 1, 1)
    struct.pack_into("<hh", hdr, 70, 4, 16)
    struct.pack_into("<8f", hdr, 76, 1.0, spacing, spacing, spacing, 1, 1, 1, 1)
    struct.pack_into("<f", hdr, 108, 352.0)
    struct.pack_into("<2f", hdr, 112, 1.0, 0.0)
    hdr[123] = 2  # mm
    struct.pack_into("<hh", hdr, 252, 0, 1)
    struct.pack_into("<4f", hdr, 280, -spacing, 0, 0, 0)
    struct.pack_into("<4f", hdr, 296, 0, -spacing, 0, 0)
    struct.pack_into("<4f", hdr, 312, 0, 0, spacing, 0)
    hdr[344:348] = b"n+1\0"
    tmp = path.with_suffix(".tmp")
    with open(tmp, "wb") as f:
        f.write(hdr + b"\0\0\0\0")
        f.write(np.ascontiguousarray(vol_zyx.astype("<i2")).tobytes())
    os.replace(tmp, path)


def tube_volume():
    nx, ny, nz = TUBE_N
    z, y, x = np.mgrid[0:nz, 0:ny, 0:nx].astype(np.float64)
    r = np.hypot(x - TUBE_AXIS[0], y - TUBE_AXIS[1])
    d = np.maximum(r - TUBE_R, z - TUBE_PLUG)  # > 0 in the wall; its zero set is the surface
    return np.clip(-500.0 + 150.0 * d, -1000, 1000).round()


def tube_scene():
    eye = [TUBE_AXIS[0], TUBE_AXIS[1], TUBE_EYE_Z]
    return {"name": "tube", "mode": "endoscopy",
            "camera": {"type": "endoscope", "eye": eye, "look_at": [eye[0], eye[1], 60.0],
                       "up": [0, -1, 0], "fov_deg": 90, "view_angle_deg": 0,
                       "distortion": {"k1": 0, "k2": 0}},
            "foreground": {"threshold": -500}}


def tube_truth(scene):
    """Distance to the capped cylinder along each pixel's ray (the pinhole-equivalent rays)."""
    j, i = np.mgrid[0:SIZE, 0:SIZE]
    x = 2.0 * (i + 0.5) / SIZE - 1.0
    y = 1.0 - 2.0 * (j + 0.5) / SIZE
    # view +z; right = view x up(0,-1,0) = (1, 0, 0); image up = right x view = (0, -1, 0)
    dx, dy, dz = x, -y, np.ones_like(x)
    n = np.sqrt(dx * dx + dy * dy + dz * dz)
    radial = np.hypot(dx, dy) / n
    t_wall = np.where(radial > 0, TUBE_R / np.maximum(radial, 1e-300), np.inf)
    t_plug = (TUBE_PLUG - scene["camera"]["eye"][2]) / (dz / n)
    return np.minimum(t_wall, t_plug)


def lens_mask():
    j, i = np.mgrid[0:SIZE, 0:SIZE]
    x = 2.0 * (i + 0.5) / SIZE - 1.0
    y = 1.0 - 2.0 * (j + 0.5) / SIZE
    return x * x + y * y <= 1.0


def depth_error(depth, ref, mask):
    both = mask & (depth >= 0) & (ref >= 0)
    signed = (depth - ref)[both]
    err = np.abs(signed)
    return {"depth_bias_median_mm": float(np.median(signed)),"depth_err_median_mm": float(np.median(err)), "depth_err_mean_mm": float(err.mean()),
            "depth_err_p99_mm": float(np.quantile(err, 0.99)), "depth_err_max_mm": float(err.max()),
            "over_0p05mm": int(np.count_nonzero(err > 0.05)),
            "over_0p5mm": int(np.count_nonzero(err > 0.5)),
            "hit_mask_differs": int(np.count_nonzero(mask & ((depth >= 0) != (ref >= 0)))),
            "pixels": int(both.sum())}


def lightbox_render(bin_dir, store, scene, out, warm, reference=False):
    cmd = [bin_dir / "lightbox-node", "render", "--store", store, "--display", DISPLAY,
           "--scene", scene, "--out", out, "--float"]
    cmd += ["--reference", "--threads", "2"] if reference else ["--full-quality", "--warm", warm]
    run(cmd)
    stats = json.loads((out / "render-stats.json").read_text())
    return stats["images"][0]["ms"], read_pfm(out / "depth-000.pfm")[..., 0], stats


# label -> (vtk_iso.py mapper, sample distance in voxels): the GPU mapper at Lightbox's step and
# at a quarter of it (does a finer step buy VTK the accuracy?)
VTK_RUNS = {"gpu-iso": ("gpu-iso", 0.5), "gpu-iso-fine": ("gpu-iso", 0.125),
            "flying-edges": ("flying-edges", 0.5)}


def vtk_render(nifti, scene, label, out, frames):
    kind, step = VTK_RUNS[label]
    p = run(["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable,
             HERE / "vtk_iso.py", "--nifti", nifti, "--scene", scene, "--mapper", kind,
             "--step-voxels", step, "--label", label, "--frames", frames, "--out", out])
    log(p.stdout.strip())
    rep = json.loads((out / f"{label}.json").read_text())
    return rep["ms"], np.load(out / f"{label}.npy"), rep


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", type=pathlib.Path, default=ROOT / "build/bin")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, default=5, help="warm frames per render")
    ap.add_argument("--data", type=pathlib.Path, default=ROOT.parent / "shared/data")
    ap.add_argument("--results", type=pathlib.Path, default=ROOT / "docs/benchmarks/endoscopy")
    a = ap.parse_args()
    SCRATCH.mkdir(parents=True, exist_ok=True)
    load_start = os.getloadavg()
    ingest = a.bin / "lightbox-ingest"
    ct_store, ct_nii = SCRATCH / "ct.lbx", SCRATCH / "ct-level0.nii"
    if not ct_store.exists():
        log("ingesting the bundled CT")
        run([ingest, a.data / "dicom/ct-abdomen-philips", "-o", ct_store, "--progress", "none"])
    if not ct_nii.exists():
        run([ingest, "extract", ct_store, "--level", "0", "-o", ct_nii])
    tube_src, tube_store, tube_nii = SCRATCH / "tube.nii", SCRATCH / "tube.lbx", SCRATCH / "tube-level0.nii"
    write_nifti(tube_src, tube_volume())
    run([ingest, tube_src, "-o", tube_store, "--progress", "none"])
    run([ingest, "extract", tube_store, "--level", "0", "-o", tube_nii])
    tube_scene_path = SCRATCH / "tube-scene.json"
    tube_scene_path.write_text(json.dumps(tube_scene()))
    scenes = {"ct": (ct_store, ct_nii, ROOT / "config/scenes/ct-endoscopy.json"),
              "tube": (tube_store, tube_nii, tube_scene_path)}
    mask = lens_mask()
    refs, extra = {}, {}
    for name, (store, _, scene) in scenes.items():
        ms, depth, _ = lightbox_render(a.bin, store, scene, SCRATCH / f"ref-{name}", 0, True)
        refs[name] = depth
        extra[name] = {"reference_ms": ms}
        log(f"{name}: CPU reference {ms:.0f} ms")
    truth = tube_truth(tube_scene())
    extra["tube"]["reference_vs_analytic"] = depth_error(refs["tube"], truth, mask)

    renderers = ["lightbox", "gpu-iso", "gpu-iso-fine", "flying-edges"]
    rounds = []
    for r in range(a.rounds):
        k = r % len(renderers)
        order = renderers[k:] + renderers[:k]  # rotate who goes first
        for name, (store, nii, scene) in scenes.items():
            row = {"round": r + 1, "scene": name, "load_avg_1min": os.getloadavg()[0]}
            for who in order:
                out = SCRATCH / f"{who}-{name}"
                if who == "lightbox":
                    ms, depth, stats = lightbox_render(a.bin, store, scene, out, a.frames)
                    info = {"renderer": stats.get("renderer")}
                else:
                    ms, depth, info = vtk_render(nii, scene, who, out, a.frames)
                row[who] = {"ms": ms, **depth_error(depth, refs[name], mask)}
                if name == "tube":
                    row[who]["vs_analytic"] = depth_error(depth, truth, mask)
                if "extraction_ms" in info:
                    row[who]["extraction_ms"] = info["extraction_ms"]
                    row[who]["triangles"] = info["triangles"]
                if "gl_renderer" in info:
                    row[who]["gl_renderer"] = info["gl_renderer"]
                    row[who]["depth_source"] = info["depth_source"]
            for who in renderers[1:]:
                row[f"ratio_{who}"] = row[who]["ms"] / row["lightbox"]["ms"]
            log(f"round {r + 1} {name}: " + ", ".join(
                f"{w} {row[w]['ms']:.0f} ms p99 {row[w]['depth_err_p99_mm']:.3f} mm"
                for w in renderers))
            rounds.append(row)

    summary = {}
    for name in scenes:
        rs = [x for x in rounds if x["scene"] == name]
        s = {}
        for who in renderers:
            s[who] = {k: statistics.median(x[who][k] for x in rs)
                      for k in ("ms", "depth_bias_median_mm", "depth_err_median_mm", "depth_err_p99_mm",
                                "depth_err_max_mm", "over_0p5mm", "hit_mask_differs")}
            if who == "flying-edges":
                s[who]["extraction_ms"] = statistics.median(x[who]["extraction_ms"] for x in rs)
        for who in renderers[1:]:
            s[f"ratio_{who}_per_round"] = [x[f"ratio_{who}"] for x in rs]
            s[f"ratio_{who}_median"] = statistics.median(s[f"ratio_{who}_per_round"])
        lb, iso = s["lightbox"], s["gpu-iso"]
        s["target_met"] = bool(s["ratio_gpu-iso_median"] >= 3.0
                               and lb["depth_err_p99_mm"] <= iso["depth_err_p99_mm"]
                               and lb["depth_err_median_mm"] <= iso["depth_err_median_mm"])
        summary[name] = s
    result = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
              "commit": subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                                       capture_output=True, text=True).stdout.strip(),
              "load_avg_start": load_start, "load_avg_end": os.getloadavg(),
              "rounds_n": a.rounds, "frames": a.frames, "size": SIZE,
              "lightbox_flags": "--full-quality --warm %d" % a.frames,
              "references": extra, "summary": summary, "rounds": rounds}
    a.results.mkdir(parents=True, exist_ok=True)
    (a.results / "peers.json").write_text(json.dumps(result, indent=2) + "\n")
    with open(a.results / "peers.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["round", "scene", "renderer", "ms", "depth_err_median_mm", "depth_err_p99_mm",
                    "depth_err_max_mm", "pixels_over_0.5mm", "hit_mask_differs",
                    "ratio_vs_lightbox", "extraction_ms", "load_avg_1min"])
        for x in rounds:
            for who in renderers:
                e = x[who]
                w.writerow([x["round"], x["scene"], who, "%.1f" % e["ms"],
                            "%.5f" % e["depth_err_median_mm"], "%.4f" % e["depth_err_p99_mm"],
                            "%.3f" % e["depth_err_max_mm"], e["over_0p5mm"], e["hit_mask_differs"],
                            "" if who == "lightbox" else "%.2f" % x[f"ratio_{who}"],
                            "%.0f" % e["extraction_ms"] if "extraction_ms" in e else "",
                            "%.2f" % x["load_avg_1min"]])
    chart(rounds, a.results / "peers.png", result)
    print(f"load average at start {load_start[0]:.1f}, at end {os.getloadavg()[0]:.1f}")
    for name, s in summary.items():
        print(f"\n{name}: ratios gpu-iso/lightbox per round "
              + ", ".join("%.2f" % v for v in s["ratio_gpu-iso_per_round"])
              + f"; median {s['ratio_gpu-iso_median']:.2f}; target met: {s['target_met']}")
        print("| renderer | ms (median) | VTK / Lightbox | signed bias mm | "
              "depth error median / p99 / max mm | "
              "pixels > 0.5 mm | hit mask differs |")
        print("|---|---|---|---|---|---|---|")
        for who in renderers:
            e = s[who]
            ratio = "" if who == "lightbox" else "%.2f" % s[f"ratio_{who}_median"]
            print(f"| {who} | {e['ms']:.0f} | {ratio} | {e['depth_bias_median_mm']:+.4f} | "
                  f"{e['depth_err_median_mm']:.4f} / "
                  f"{e['depth_err_p99_mm']:.3f} / {e['depth_err_max_mm']:.2f} | "
                  f"{e['over_0p5mm']:.0f} | {e['hit_mask_differs']:.0f} |")


def chart(rounds, path, result):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    colours = {"lightbox": "tab:blue", "gpu-iso": "tab:red", "gpu-iso-fine": "tab:orange",
               "flying-edges": "tab:green"}
    for ax, name in zip(axes, ("ct", "tube")):
        for who, col in colours.items():
            pts = [(x[who]["ms"], x[who]["depth_err_p99_mm"]) for x in rounds if x["scene"] == name]
            ax.scatter([p[0] for p in pts], [max(p[1], 1e-5) for p in pts], c=col, label=who)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("ms per warm 512x512 frame")
        ax.set_ylabel("depth error p99, mm (vs CPU exact first hit)")
        ax.set_title({"ct": "tracheal view, bundled CT", "tube": "analytic capped tube"}[name])
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("Endoscopy peers, %s, commit %s, load avg %.1f-%.1f (llvmpipe)" % (
        result["date"], result["commit"], result["load_avg_start"][0], result["load_avg_end"][0]))
    fig.tight_layout()
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    main()
