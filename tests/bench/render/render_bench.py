#!/usr/bin/python3
"""@brief Render benchmark: Lightbox's GPU caster against its full-quality reference and against
VTK's GPU and fixed-point mappers (speed, PSNR, SSIM), plus per-mode timings.

Hand-run, not a ctest test (heavy; see docs/benchmarks/render/README.md):
  /usr/bin/python3 tests/bench/render/render_bench.py --bin build/bin

Steps (scratch files under --work, results under --out):
1. Ingest the bundled CT unless --store is given or WORK/ct.lbx exists; extract level 0 to
   WORK/ct.nii (VTK's input and the numpy stand-in reference's).
2. Write the scenes (anterior pinhole view of the CT, soft-tissue TF inline, shading off) and
   the 320x240 mono display.
3. Reference: `lightbox-node render --reference --float` once per configuration. The numpy
   caster of bench_common.py (checked first against closed forms by check_reference.py)
   renders the same scenes from SCENE.md; it stands in as the reference while lightbox-node
   has no --reference, and otherwise cross-checks it.
4. Alignment: VTK's MIP against the reference MIP (phase-correlation shift and PSNR) before any
   DVR number is trusted.
5. Sweeps of quality.step_voxels, lod_bias and early_termination with `lightbox-node render
   --float` (GPU), and VTK's two mappers at several sample distances, all scored against the
   reference: speed_accuracy.csv/.png, vtk_comparison.csv/.json.
6. Per mode (dvr, mip, xray, iso, labels): ms per 320x240 tile, a full frame of
   config/displays/holovizio-96.json, samples/s when render-stats.json reports samples:
   modes.csv.
Whatever is missing (no lightbox-node, no GPU path, no labelled store) is named in
render_bench.json and summary.md, and the rest still runs.
"""
import argparse
import csv
import datetime
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, str(HERE))
import bench_common as bc  # noqa: E402

ROOT = bc.ROOT
DATA = pathlib.Path(os.environ.get("LIGHTBOX_DATA_DIR", ROOT.parent / "shared" / "data"))
CT_DICOM = DATA / "dicom" / "ct-abdomen-philips"
TORSO_LABELS = DATA / "volumes" / "niivue" / "torsoLabel.nii.gz"
MONO = HERE / "mono-320x240.json"
HOLOVIZIO = ROOT / "config" / "displays" / "holovizio-96.json"
W, H = 320, 240

BASE = {"step_voxels": 0.5, "lod_bias": 0.0, "early_termination": 0.99}  # SCENE.md defaults
REFERENCE_QUALITY = {"step_voxels": 0.25, "lod_bias": 0.0, "early_termination": 1.0}
SWEEPS = {
    "step_voxels": [0.25, 0.5, 1.0, 2.0, 4.0],
    "lod_bias": [-1.0, 0.0, 1.0, 2.0, 3.0],
    "early_termination": [0.9, 0.95, 0.98, 0.99, 1.0],
}
VTK_STEPS = [0.25, 0.5, 1.0, 2.0, 4.0]
MODES = ["dvr", "mip", "xray", "iso", "labels"]
TARGETS = {"gpu": 5.0, "fixed": 1.5}  # VTK ms / Lightbox ms, at equal or better quality
# lightbox-node variants: its default (display LOD rule) and, where the build has it, the GPU
# at level 0 everywhere (`--full-quality`), VTK's like-for-like.
VARIANTS = {"lightbox": [], "lightbox-full-quality": ["--full-quality"]}


def log(msg):
    print(f"[render-bench {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def run(cmd, check=True, **kw):
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if check and p.returncode != 0:
        tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or ["(no output)"]
        bc.fail(f"{' '.join(map(str, cmd))} failed ({p.returncode}): {tail[0]}")
    return p


# ---------------------------------------------------------------------------------------------
class Node:
    """What `lightbox-node render` can do in this build."""

    def __init__(self, binary):
        self.binary = binary
        self.exists = binary.exists()
        self.help = ""
        self.missing = []
        self.gpu = False
        self.reference = False
        self.full_quality = False
        if not self.exists:
            self.missing.append(f"{binary} is not built: no Lightbox renders, no modes table; "
                                "the numpy stand-in is the reference")
            return
        p = run([binary, "render", "--help"], check=False)
        self.help = p.stdout + p.stderr
        if p.returncode != 0:
            self.missing.append(f"`{binary.name} render --help` fails ({p.returncode})")
            self.exists = False
            return
        self.reference = "--reference" in self.help
        # GPU at level 0 everywhere (no LOD): the like-for-like setting against VTK's mappers.
        self.full_quality = "--full-quality" in self.help
        # `--warm N`: N more frames with the bricks resident, images[].ms their median.
        self.warm_flag = "--warm" in self.help
        self.warm = 0
        if not self.reference:
            self.missing.append("lightbox-node render has no --reference: the numpy stand-in "
                                "is the reference")
        if "--float" not in self.help:
            self.missing.append("lightbox-node render has no --float: no PFM to score")
            self.exists = False

    def render(self, store, display, scene, out, reference=False, extra=(), warm=True):
        """Render once; returns (stats, first image as float32) or (None, reason)."""
        if out.exists():
            shutil.rmtree(out)
        cmd = [self.binary, "render", "--store", store, "--display", display, "--scene", scene,
               "--out", out, "--float"]
        if reference:
            cmd.append("--reference")
        elif warm and self.warm_flag and self.warm > 0:
            cmd += ["--warm", self.warm]
        cmd += list(extra)
        t = time.perf_counter()
        p = run(cmd, check=False)
        wall = (time.perf_counter() - t) * 1000.0
        if p.returncode != 0:
            tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or ["(no output)"]
            return None, f"exit {p.returncode}: {tail[0]}"
        stats_path = out / "render-stats.json"
        if not stats_path.exists():
            return None, "no render-stats.json"
        stats = json.loads(stats_path.read_text())
        stats["wall_ms"] = wall
        pfms = sorted(out.glob("*.pfm"))
        if not pfms:
            return None, "no .pfm written"
        return stats, bc.read_pfm(pfms[0])


def image_ms(stats):
    ms = [im["ms"] for im in stats.get("images", []) if "ms" in im]
    return statistics.median(ms) if ms else stats.get("total_ms")


def image_cpu_ms(stats):
    """Per-image CPU ms, when render-stats.json reports it (not part of the contract yet)."""
    ms = [im["cpu_ms"] for im in stats.get("images", []) if "cpu_ms" in im]
    return statistics.median(ms) if ms else None


def image_caster_ms(stats, warm=0):
    """Per-image ms of the caster alone (GPU dispatch + read-back, from renderer_stats.calls):
    the part of a frame that repeats once the working set is resident. Without --warm, `ms`
    also holds the first frame's brick loading and uploads, which VTK's dropped warm-up frame
    hides. With --warm W the node makes 1 + W calls per batch, the first one cold: only the
    warm calls count."""
    calls = (stats.get("renderer_stats") or {}).get("calls") or []
    if not calls or any("gpu_ms" not in c for c in calls):
        return None
    if warm > 0 and len(calls) % (1 + warm) == 0:
        calls = [c for i, c in enumerate(calls) if i % (1 + warm) != 0]
    per = [(c["gpu_ms"] + c.get("readback_ms", 0.0)) / max(c.get("images", 1), 1) for c in calls]
    return statistics.median(per) if warm > 0 else sum(
        c["gpu_ms"] + c.get("readback_ms", 0.0) for c in calls) / max(
        sum(c.get("images", 1) for c in calls), 1)


def timed_renders(node, repeats, *render_args, extra=()):
    """Up to `repeats` runs (one if the renderer is the CPU reference): (last stats, last
    image, medians of ms / cpu_ms / caster_ms), or (None, reason, None)."""
    got, stats, img = [], None, None
    for _ in range(repeats):
        stats, img = node.render(*render_args, extra=extra)
        if stats is None:
            return None, img, None
        warm = node.warm if node.warm_flag and stats.get("renderer") == "gpu" else 0
        got.append((image_ms(stats), image_cpu_ms(stats), image_caster_ms(stats, warm)))
        if stats.get("renderer") != "gpu":
            break
    med = [statistics.median(x) if all(v is not None for v in x) else None
           for x in zip(*got)]
    return stats, img, {"ms": med[0], "cpu_ms": med[1], "caster_ms": med[2]}


def samples_of(stats):
    if "samples" in stats:
        return stats["samples"]
    per = [im["samples"] for im in stats.get("images", []) if "samples" in im]
    return sum(per) if per else None


# ---------------------------------------------------------------------------------------------
def prepare(args, ingest):
    work = args.work
    work.mkdir(parents=True, exist_ok=True)
    store = args.store or work / "ct.lbx"
    if not store.exists():
        if args.store:
            bc.fail(f"{store}: no such store")
        log(f"ingesting {CT_DICOM} -> {store}")
        run([ingest, CT_DICOM, "-o", store, "--progress", "none"])
    nii = work / "ct.nii"
    if not nii.exists() or nii.stat().st_mtime < store.stat().st_mtime:
        log(f"extracting level 0 -> {nii}")
        run([ingest, "extract", store, "--level", "0", "-o", nii])
    return store, nii


def scene_file(work, name, scene):
    path = work / "scenes" / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    bc.dump_json(path, scene)
    return path


def score(ref8, img, mode, window):
    img8 = bc.to_8bit(img, mode, window)
    return bc.psnr(ref8, img8), bc.ssim(ref8, img8)


def vtk_run(args, nii, scenes, frames):
    """Runs vtk_mappers.py under Xvfb, one process per scene; returns {stem: report}."""
    out = args.work / "vtk"
    reports = {}
    for s in scenes:
        p = run(["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable,
                 HERE / "vtk_mappers.py", "--nifti", nii, "--width", W, "--height", H,
                 "--frames", frames, "--out", out, "--scene", s])
        for line in p.stdout.strip().splitlines():
            log(line)
        rep = json.loads((out / f"{s.stem}.vtk.json").read_text())
        for kind in rep["mappers"]:
            rep["mappers"][kind]["image"] = np.load(out / f"{s.stem}.vtk-{kind}.npy")
        reports[s.stem] = rep
    return reports


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", type=pathlib.Path, default=ROOT / "build" / "bin",
                    help="folder with lightbox-ingest and lightbox-node")
    ap.add_argument("--ingest", type=pathlib.Path,
                    help="lightbox-ingest to use (default: the one in --bin)")
    ap.add_argument("--work", type=pathlib.Path, default=pathlib.Path("/tmp/lightbox-bench/render"))
    ap.add_argument("--out", type=pathlib.Path, default=ROOT / "docs" / "benchmarks" / "render")
    ap.add_argument("--store", type=pathlib.Path, help="existing store of the bundled CT")
    ap.add_argument("--labels-store", type=pathlib.Path,
                    help="a store with a label channel for the labels row of modes.csv "
                         "(default: the bundled torso label map, ingested under --work)")
    ap.add_argument("--frames", type=int, default=5, help="VTK: timed frames after a warm-up")
    ap.add_argument("--repeats", type=int, default=None,
                    help="Lightbox GPU: runs per configuration (median of the per-image ms; "
                         "default 1 with the node's --warm, else 3)")
    ap.add_argument("--warm", type=int, default=None,
                    help="Lightbox GPU tiles: lightbox-node --warm N (warm frames after the "
                         "cold one; 0: cold frames only); default --frames, as many timed "
                         "frames as VTK's")
    ap.add_argument("--rounds", type=int, default=3,
                    help="interleaved rounds of VTK and Lightbox at the matched configuration")
    ap.add_argument("--holovizio-with-reference", action="store_true",
                    help="time the 96-projector frames even when no GPU path exists")
    ap.add_argument("--no-holovizio", action="store_true", help="skip the 96-projector frames")
    args = ap.parse_args()
    if args.warm is None:
        args.warm = args.frames
    args.work = args.work.resolve()
    args.out = args.out.resolve()
    args.out.mkdir(parents=True, exist_ok=True)

    ingest = args.ingest or args.bin / "lightbox-ingest"
    args.ingest_bin = ingest
    if not ingest.exists():
        bc.fail(f"{ingest} is not built (./deploy/build.sh --target lightbox-ingest)")
    log(run([sys.executable, HERE / "check_reference.py"]).stdout.strip())
    node = Node(args.bin / "lightbox-node")
    node.warm = args.warm
    if args.repeats is None:
        args.repeats = 1 if node.warm_flag and args.warm > 0 else 3
    if node.exists and not node.warm_flag:
        node.missing.append("lightbox-node has no --warm: Lightbox tile times are cold frames "
                            "(brick loading and uploads included), VTK's are warm")
    missing = list(node.missing)
    store, nii = prepare(args, ingest)
    vol, vox2lps = bc.read_nifti(nii)
    camera = bc.bench_camera(vol, vox2lps)
    env = {
        "date_utc": datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M"),
        "commit": run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], check=False)
        .stdout.strip(),
        "cpus": os.cpu_count(), "load_average_at_start": os.getloadavg(),
        "volume": {"dims": list(vol.shape[::-1]), "voxel_mm": bc.voxel_mm(vox2lps)},
        "image": [W, H], "camera": camera,
        "lightbox_node": str(node.binary) if node.exists else None,
        "lightbox_warm_frames": node.warm if node.warm_flag else 0,
        "lightbox_node_version": run([node.binary, "--version"], check=False).stdout.strip()
        if node.exists else None,
        # Uncommitted edits under rendernode/ mean the node binary may not match the commit.
        "rendernode_dirty": bool(run(["git", "-C", ROOT, "status", "--porcelain", "--",
                                      "rendernode"], check=False).stdout.strip()),
    }

    # ---- scenes
    def scene(mode, q, tag):
        return scene_file(args.work, tag, bc.make_scene(mode, camera, **q))

    ref_scene = {m: scene(m, REFERENCE_QUALITY, f"ref-{m}") for m in ("dvr", "mip")}

    # ---- references
    refs = {}  # mode -> (image, source)
    numpy_refs = {}
    for mode in ("dvr", "mip"):
        t = time.perf_counter()
        numpy_refs[mode] = bc.reference_render(vol, vox2lps,
                                               json.loads(ref_scene[mode].read_text()), W, H)
        log(f"numpy reference {mode}: {time.perf_counter() - t:.1f} s")
        refs[mode] = (numpy_refs[mode], "numpy stand-in (bench_common.reference_render)")
    cross = {}
    if node.exists and node.reference:
        for mode in ("dvr", "mip"):
            stats, img = node.render(store, MONO, ref_scene[mode], args.work / f"ref-{mode}",
                                     reference=True)
            if stats is None:
                missing.append(f"lightbox-node --reference ({mode}) failed: {img}")
                continue
            refs[mode] = (img, f"lightbox-node --reference ({stats.get('renderer')})")
            win = bc.MIP_WINDOW if mode == "mip" else None
            p, s = score(bc.to_8bit(img, mode, win), numpy_refs[mode], mode, win)
            cross[mode] = {"psnr_db": p, "ssim": s, "reference_ms": image_ms(stats)}
            log(f"lightbox reference {mode} vs numpy stand-in: PSNR {p:.2f} dB, SSIM {s:.4f}")
    ref8 = {"dvr": bc.to_8bit(refs["dvr"][0], "dvr"),
            "mip": bc.to_8bit(refs["mip"][0], "mip", bc.MIP_WINDOW)}

    # ---- VTK: alignment (MIP) and the step sweep (DVR)
    vtk_scenes = [scene("mip", BASE, "vtk-mip")]
    vtk_scenes += [scene("dvr", dict(BASE, step_voxels=s), f"vtk-dvr-step{s:g}")
                   for s in VTK_STEPS]
    vtk = vtk_run(args, nii, vtk_scenes, args.frames)
    alignment = {}
    for kind, rep in vtk["vtk-mip"]["mappers"].items():
        img8 = bc.to_8bit(rep["image"], "dvr")  # VTK's grey is already through the window
        dx, dy = bc.image_shift(ref8["mip"], img8)
        p, s = bc.psnr(ref8["mip"], img8), bc.ssim(ref8["mip"], img8)
        ok = abs(dx) < 0.5 and abs(dy) < 0.5 and p > 25.0
        alignment[kind] = {"shift_px": [dx, dy], "psnr_db": p, "ssim": s, "aligned": ok,
                           "ms": rep["ms"]}
        log(f"alignment vtk {kind} MIP vs reference: shift ({dx:+.2f}, {dy:+.2f}) px, "
            f"PSNR {p:.2f} dB -> {'aligned' if ok else 'NOT ALIGNED'}")
        if not ok:
            missing.append(f"VTK {kind} MIP does not line up with the reference: its DVR "
                           "numbers are not comparable")

    rows = []  # speed_accuracy rows
    for s in VTK_STEPS:
        rep = vtk[f"vtk-dvr-step{s:g}"]
        for kind, r in rep["mappers"].items():
            p, q = score(ref8["dvr"], r["image"], "dvr", None)
            rows.append({"series": f"vtk-{kind} step_voxels", "renderer": r["mapper"],
                         "parameter": "step_voxels", "value": s, "ms": r["ms"],
                         "cpu_ms": r["cpu_ms"], "psnr_db": p, "ssim": q,
                         **dict(BASE, step_voxels=s)})
    env["gl_renderer"] = vtk["vtk-mip"]["mappers"]["gpu"]["gl_renderer"]
    env["vtk"] = vtk["vtk-mip"]["vtk"]
    env["fixed_point_threads"] = vtk["vtk-mip"]["mappers"]["fixed"].get("threads")

    # ---- Lightbox GPU sweeps
    lb_images = {}
    if node.exists:
        configs = []
        for param, values in SWEEPS.items():
            for v in values:
                configs.append(("lightbox", param, v, dict(BASE, **{param: v})))
        renderer_seen = set()
        for variant, param, v, q in configs:
            path = scene("dvr", q, f"lb-dvr-{param}{v:g}")
            repeats = args.repeats if "reference" not in renderer_seen else 1
            stats, img, t = timed_renders(node, repeats, store, MONO, path, args.work / "lb-run",
                                          extra=VARIANTS[variant])
            if (node.full_quality and variant == "lightbox" and param == "step_voxels"
                    and v == SWEEPS["step_voxels"][-1]):
                # After the last plain step, the same steps with --full-quality.
                configs += [("lightbox-full-quality", "step_voxels", x,
                             dict(BASE, step_voxels=x)) for x in SWEEPS["step_voxels"]]
            if stats is None:
                missing.append(f"{variant} {param}={v:g} failed: {img}")
                continue
            renderer_seen.add(stats.get("renderer", "?"))
            p, s = score(ref8["dvr"], img, "dvr", None)
            rows.append({"series": f"{variant} {param}", "renderer":
                         f"{variant}-{stats.get('renderer', '?')}", "parameter": param,
                         "value": v, **t, "psnr_db": p, "ssim": s, **q})
            if q == BASE:
                lb_images.setdefault(variant, img)
            caster = "" if t["caster_ms"] is None else f" (caster {t['caster_ms']:.1f} ms)"
            log(f"{variant} {param}={v:g}: {t['ms']:.1f} ms{caster}, PSNR {p:.2f} dB, "
                f"SSIM {s:.4f} ({stats.get('renderer')})")
        if "gpu" not in renderer_seen:
            missing.append("lightbox-node render has no GPU path yet (render-stats.json says "
                           f"renderer {sorted(renderer_seen)}): the Lightbox rows time the "
                           "CPU reference, not the caster the targets are about")
            node.gpu = False
        else:
            node.gpu = True

    # ---- the matched configuration in interleaved rounds: load on the shared machine drifts,
    # so each round times VTK's two mappers and Lightbox back to back and the ratios are paired.
    matched_vtk = vtk_scenes[1 + VTK_STEPS.index(BASE["step_voxels"])]
    matched_lb = scene("dvr", BASE, "lb-dvr-matched")
    rounds = []
    for r in range(args.rounds):
        rep = vtk_run(args, nii, [matched_vtk], args.frames)[matched_vtk.stem]
        entry = {k: {"ms": m["ms"], "cpu_ms": m["cpu_ms"]} for k, m in rep["mappers"].items()}
        for variant, extra in VARIANTS.items():
            if not node.exists or (extra and not node.full_quality):
                continue
            stats, img, t = timed_renders(node, args.repeats, store, MONO, matched_lb,
                                          args.work / "lb-run", extra=extra)
            if stats is not None:
                entry[variant] = dict(t, renderer=stats.get("renderer"))
        rounds.append(entry)
        log(f"round {r + 1}/{args.rounds}: " + ", ".join(
            f"{k} {v['ms']:.1f} ms" for k, v in entry.items()))
    comparison = build_comparison(rows, rounds, alignment, node)

    # ---- per-mode table
    modes = mode_table(args, node, store, camera, vol, vox2lps, vtk, missing)

    # ---- outputs
    write_csv(args.out / "speed_accuracy.csv", rows)
    plot_speed_accuracy(args.out / "speed_accuracy.png", rows, comparison)
    write_csv(args.out / "vtk_comparison.csv", comparison["rows"])
    write_csv(args.out / "modes.csv", modes)
    plot_images(args.out / "dvr_images.png", refs["dvr"][0], vtk, lb_images)
    result = {"environment": env, "reference": {m: refs[m][1] for m in refs},
              "reference_quality": REFERENCE_QUALITY, "matched_quality": BASE,
              "reference_cross_check": cross, "alignment": alignment, "comparison": comparison,
              "missing": missing}
    bc.dump_json(args.out / "vtk_comparison.json", result)
    write_summary(args.out / "summary.md", result, rows, modes)
    for m in missing:
        log(f"MISSING: {m}")
    log(f"wrote {args.out}")


def build_comparison(rows, rounds, alignment, node):
    """Matched configuration: times are medians over the interleaved rounds, ratios the median
    of the per-round ratios; quality comes from the sweep images (deterministic)."""
    out = {"rows": [], "ratios": {}, "rounds": rounds}
    quality = {}
    for r in rows:
        if r["parameter"] == "step_voxels" and r["value"] == BASE["step_voxels"]:
            name = r["series"].split()[0]
            quality[name[4:] if name.startswith("vtk-") else name] = r
    med = lambda xs: statistics.median(xs) if xs else None  # noqa: E731
    config = "step 0.5, LOD bias 0, ET 0.99 (matched)"
    for kind in ("gpu", "fixed"):
        if kind not in quality:
            continue
        q = quality[kind]
        out["rows"].append({
            "renderer": q["renderer"], "config": config,
            "ms": med([x[kind]["ms"] for x in rounds if kind in x]),
            "cpu_ms": med([x[kind]["cpu_ms"] for x in rounds if kind in x]),
            "psnr_db": q["psnr_db"], "ssim": q["ssim"],
            "aligned": alignment.get(kind, {}).get("aligned")})
    for variant in VARIANTS:
        lb_rounds = [x for x in rounds if variant in x]
        if variant not in quality or not lb_rounds:
            continue
        lb = quality[variant]
        col = lambda key: [x[variant][key] for x in lb_rounds  # noqa: E731
                           if x[variant].get(key) is not None]
        lb_ms = med(col("ms"))
        out["rows"].append({"renderer": lb["renderer"], "config": config, "ms": lb_ms,
                            "cpu_ms": med(col("cpu_ms")), "caster_ms": med(col("caster_ms")),
                            "psnr_db": lb["psnr_db"], "ssim": lb["ssim"]})
        lb_all = [r for r in rows if r["series"].startswith(variant + " ")]
        for kind in ("gpu", "fixed"):
            if kind not in quality:
                continue
            v = quality[kind]
            paired = lambda key, vkey: med([  # noqa: E731
                x[kind][vkey] / x[variant][key] for x in lb_rounds
                if x[variant].get(key) and x[kind].get(vkey)])
            vtk_ms = med([x[kind]["ms"] for x in lb_rounds])
            ratio = paired("ms", "ms")
            per_round = sorted(x[kind]["ms"] / x[variant]["ms"] for x in lb_rounds
                               if x[variant].get("ms") and x[kind].get("ms"))
            # Met only when three rounds in four reach the target: on this shared machine one
            # lucky median of 5 rounds is not a result.
            low_quartile = per_round[(len(per_round) - 1) // 4] if per_round else None
            equal_q = lb["psnr_db"] >= v["psnr_db"] and lb["ssim"] >= v["ssim"]
            # The fastest setting of this variant's sweeps at least as good as VTK at the
            # matched step (sweep times are single-pass: less robust than the paired ratio).
            good = [r for r in lb_all if r["psnr_db"] >= v["psnr_db"] and r["ssim"] >= v["ssim"]]
            best = min(good, key=lambda r: r["ms"]) if good else None
            out["ratios"][f"{variant} vs vtk-{kind}"] = {
                "vtk_ms": vtk_ms, "lightbox_ms": lb_ms, "vtk_over_lightbox": ratio,
                "vtk_over_lightbox_caster_only": paired("caster_ms", "ms"),
                "vtk_cpu_over_lightbox_cpu": paired("cpu_ms", "cpu_ms"),
                "lightbox_quality_at_least_vtk": equal_q, "target": TARGETS[kind],
                "per_round": per_round, "low_quartile": low_quartile,
                "target_met": bool(node.gpu and equal_q and low_quartile is not None and
                                   low_quartile >= TARGETS[kind]),
                "best_at_equal_quality": None if best is None else {
                    "config": f"{best['parameter']}={best['value']:g}", "ms": best["ms"],
                    "vtk_over_lightbox": vtk_ms / best["ms"], "psnr_db": best["psnr_db"],
                    "ssim": best["ssim"],
                    "target_met": bool(node.gpu and vtk_ms / best["ms"] >= TARGETS[kind])},
            }
    if not out["ratios"]:
        out["note"] = "no Lightbox render: no ratios"
    return out


def mode_table(args, node, store, camera, vol, vox2lps, vtk, missing):
    rows = []
    for kind, rep in vtk["vtk-mip"]["mappers"].items():
        rows.append({"mode": "mip", "renderer": rep["mapper"], "tile_ms": rep["ms"]})
    for kind, rep in vtk[f"vtk-dvr-step{BASE['step_voxels']:g}"]["mappers"].items():
        rows.append({"mode": "dvr", "renderer": rep["mapper"], "tile_ms": rep["ms"]})
    if not node.exists:
        for m in MODES:
            rows.append({"mode": m, "renderer": "lightbox", "note": "lightbox-node not built"})
        return rows
    lf_model = bc.light_field_model(vol, vox2lps)
    for m in MODES:
        st = store
        if m == "labels":
            st = args.labels_store or labels_store(args)
            if st is None:
                rows.append({"mode": m, "renderer": "lightbox",
                             "note": "skipped: the bundled CT has no labels and "
                                     f"{TORSO_LABELS} is absent (pass --labels-store)"})
                missing.append("labels mode not timed: no store with labels")
                continue
        row = {"mode": m, "renderer": "lightbox"}
        cam, model = camera, lf_model
        if m == "labels":
            lvol, lvox = labels_level0(args, st)
            cam, model = bc.bench_camera(lvol, lvox), bc.light_field_model(lvol, lvox)
            row["volume"] = f"{st.name} {'x'.join(map(str, lvol.shape[::-1]))}"
            del lvol
        tile = scene_file(args.work, f"mode-{m}", bc.make_scene(m, cam, **BASE))
        stats, img, t = timed_renders(node, args.repeats, st, MONO, tile,
                                      args.work / "mode-run")
        if stats is None:
            row["note"] = f"tile failed: {img}"
            rows.append(row)
            missing.append(f"{m} tile failed: {img}")
            continue
        row["renderer"] = f"lightbox-{stats.get('renderer', '?')}"
        row["tile_ms"] = t["ms"]
        row["tile_caster_ms"] = t["caster_ms"]
        n = samples_of(stats)
        if n:
            row["tile_samples_per_s"] = n / (row["tile_ms"] / 1000.0)
        if not args.no_holovizio and not node.gpu and not args.holovizio_with_reference:
            row["note"] = ("holovizio-96 frame skipped: the default renderer is the CPU "
                           "reference (96 images of about a tile each; "
                           "--holovizio-with-reference runs it anyway)")
        elif not args.no_holovizio:
            lf = scene_file(args.work, f"mode-{m}-lf",
                            bc.make_scene(m, cam, model=model, **BASE))
            # Cold (no --warm): 96 images in batches, so loading is spread over the frame.
            stats, img = node.render(st, HOLOVIZIO, lf, args.work / "mode-run-lf", warm=False)
            if stats is None:
                row["note"] = f"holovizio-96 failed: {img}"
            else:
                row["frame_96_ms"] = stats.get("total_ms")
                c = image_caster_ms(stats)
                row["frame_96_caster_ms"] = None if c is None else c * len(stats["images"])
                row["frame_96_warm"] = False
                row["frame_96_wall_ms"] = stats["wall_ms"]
                n = samples_of(stats)
                if n and stats.get("total_ms"):
                    row["frame_samples_per_s"] = n / (stats["total_ms"] / 1000.0)
        if "tile_samples_per_s" not in row:
            row["note"] = "; ".join(filter(None, [row.get("note"),
                                                  "render-stats.json reports no sample count"]))
        rows.append(row)
        log(f"mode {m}: {row}")
    return rows


def labels_store(args):
    """The labels row needs a store with a label channel: the bundled torso label map
    (niivue), ingested as its own scalar and label channel, unless --labels-store is given."""
    if not TORSO_LABELS.exists():
        return None
    store = args.work / "torso-labels.lbx"
    if not store.exists():
        log(f"ingesting {TORSO_LABELS} with itself as labels -> {store}")
        run([args.ingest_bin, TORSO_LABELS, "--labels", TORSO_LABELS, "-o", store,
             "--progress", "none"])
    return store


def labels_level0(args, store):
    nii = args.work / f"{store.stem}.nii"
    if not nii.exists() or nii.stat().st_mtime < store.stat().st_mtime:
        run([args.ingest_bin, "extract", store, "--level", "0", "-o", nii])
    return bc.read_nifti(nii)


def write_csv(path, rows):
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def plot_speed_accuracy(path, rows, comparison):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.6))
    series = []
    for r in rows:
        if r["series"] not in series:
            series.append(r["series"])
    for ax, key, label in ((axes[0], "psnr_db", "PSNR (dB)"), (axes[1], "ssim", "SSIM")):
        for s in series:
            pts = sorted((r for r in rows if r["series"] == s), key=lambda r: r["value"])
            vtk = s.startswith("vtk")
            ax.plot([r["ms"] for r in pts], [r[key] for r in pts],
                    marker="s" if vtk else "o", linestyle="--" if vtk else "-", label=s)
            for r in pts:
                ax.annotate(f"{r['value']:g}", (r["ms"], r[key]), fontsize=7,
                            textcoords="offset points", xytext=(3, 3))
        for variant, grey in (("lightbox", "0.45"), ("lightbox-full-quality", "0.7")):
            pts = sorted((r for r in rows if r["series"] == f"{variant} step_voxels"
                          and r.get("caster_ms")), key=lambda r: r["value"])
            if pts:
                ax.plot([r["caster_ms"] for r in pts], [r[key] for r in pts], marker="o",
                        linestyle=":", color=grey, label=f"{variant} step_voxels, caster only")
        for r in rows:
            if r["series"].startswith("vtk") and r["value"] == BASE["step_voxels"]:
                ax.scatter([r["ms"]], [r[key]], s=160, facecolors="none", edgecolors="k")
        ax.set_xscale("log")
        ax.set_xlabel("ms per 320x240 frame (log)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)
    fig.suptitle("DVR of the bundled CT against the full-quality reference "
                 "(circled: VTK at the matched step 0.5)")
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_images(path, ref, vtk, lb_images):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rep = vtk[f"vtk-dvr-step{BASE['step_voxels']:g}"]["mappers"]
    panels = [("reference", ref), ("vtkGPUVolumeRayCastMapper", rep["gpu"]["image"]),
              ("vtkFixedPointVolumeRayCastMapper", rep["fixed"]["image"])]
    for variant, img in lb_images.items():
        panels.append((f"{variant} (lightbox-node)", img))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.4 * len(panels), 2.9))
    for ax, (title, img) in zip(axes, panels):
        ax.imshow(np.clip(img, 0, 1))
        ax.set_title(title, fontsize=8)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_summary(path, result, rows, modes):
    env = result["environment"]
    warm_note = "" if not env.get("lightbox_warm_frames") else (
        f", tiles timed with --warm {env['lightbox_warm_frames']} (median of the warm frames), "
        "96-projector frames cold")
    lines = [f"# Render benchmark results ({env['date_utc']} UTC, commit {env['commit']})", "",
             f"Generated by `tests/bench/render/render_bench.py`. {env['cpus']} CPUs, load "
             f"average at start {env['load_average_at_start'][0]:.1f}; GL: "
             f"{env.get('gl_renderer')}; VTK {env.get('vtk')}; image {W}x{H}; "
             f"{env.get('lightbox_node_version') or 'no lightbox-node'}"
             f"{' (rendernode/ had uncommitted edits)' if env.get('rendernode_dirty') else ''}"
             f"{warm_note}; "
             f"reference: {result['reference']['dvr']} at step "
             f"{REFERENCE_QUALITY['step_voxels']}, no early termination.", ""]
    if result["missing"]:
        lines += ["**Missing in this run:**", ""] + [f"- {m}" for m in result["missing"]] + [""]
    lines += ["## Alignment (MIP against the reference)", "",
              "| renderer | shift x, y (px) | PSNR (dB) | SSIM | aligned |",
              "|---|---|---:|---:|---|"]
    for k, a in result["alignment"].items():
        lines.append(f"| vtk {k} | {a['shift_px'][0]:+.3f}, {a['shift_px'][1]:+.3f} | "
                     f"{a['psnr_db']:.2f} | {a['ssim']:.4f} | {a['aligned']} |")
    lines += ["", "## DVR at the matched configuration (step 0.5 voxel, LOD 0, ET 0.99)", "",
              "| renderer | ms (median of rounds) | CPU ms | caster-only ms | PSNR (dB) | SSIM |",
              "|---|---:|---:|---:|---:|---:|"]
    opt = lambda v, f: "" if v is None else format(v, f)  # noqa: E731
    for r in result["comparison"]["rows"]:
        lines.append(f"| {r['renderer']} | {r['ms']:.1f} | {opt(r.get('cpu_ms'), '.0f')} | "
                     f"{opt(r.get('caster_ms'), '.1f')} | {r['psnr_db']:.2f} | "
                     f"{r['ssim']:.4f} |")
    if result["comparison"].get("ratios"):
        lines += ["", "| comparison | VTK ms / Lightbox ms (paired) | lowest quartile of rounds | "
                  "caster only | CPU / CPU | target | quality >= VTK | met | "
                  "fastest Lightbox at >= VTK quality |",
                  "|---|---:|---:|---:|---:|---:|---|---|---|"]
        for k, r in result["comparison"]["ratios"].items():
            b = r["best_at_equal_quality"]
            best = "none" if b is None else (f"{b['config']}: {b['ms']:.1f} ms, "
                                             f"ratio {b['vtk_over_lightbox']:.2f}")
            lines.append(f"| {k} | {r['vtk_over_lightbox']:.2f} | "
                         f"{opt(r['low_quartile'], '.2f')} | "
                         f"{opt(r['vtk_over_lightbox_caster_only'], '.2f')} | "
                         f"{opt(r['vtk_cpu_over_lightbox_cpu'], '.2f')} | {r['target']} | "
                         f"{r['lightbox_quality_at_least_vtk']} | {r['target_met']} | {best} |")
        lines += ["", "Ratios and `met` use the contract's `ms` (the whole render call, "
                  "including the first frame's brick loading and uploads); `caster only` uses "
                  "GPU dispatch + read-back from `renderer_stats`. `met` needs equal or better "
                  "quality and the lowest quartile of the paired rounds (three rounds in four) "
                  "at the target, not only their median."]
    else:
        lines += ["", "No Lightbox render in this run: no ratios."]
    lines += ["", "## Speed against accuracy (speed_accuracy.csv)", "",
              "| series | value | ms | caster-only ms | PSNR (dB) | SSIM |",
              "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['series']} | {r['value']:g} | {r['ms']:.1f} | "
                     f"{opt(r.get('caster_ms'), '.1f')} | {r['psnr_db']:.2f} | "
                     f"{r['ssim']:.4f} |")
    lines += ["", "## Modes (modes.csv)", "", "| mode | renderer | ms / 320x240 tile | "
              "caster-only ms | 96-projector frame ms | caster-only | samples/s | note |",
              "|---|---|---:|---:|---:|---:|---:|---|"]
    for r in modes:
        lines.append(f"| {r['mode']} | {r['renderer']} | {opt(r.get('tile_ms'), '.1f')} | "
                     f"{opt(r.get('tile_caster_ms'), '.1f')} | "
                     f"{opt(r.get('frame_96_ms'), '.0f')} | "
                     f"{opt(r.get('frame_96_caster_ms'), '.0f')} | "
                     f"{opt(r.get('tile_samples_per_s'), '.3g')} | {r.get('note', '')} |")
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
