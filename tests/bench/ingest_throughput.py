#!/usr/bin/python3
"""@brief End-to-end ingest throughput: lightbox-ingest against `zstd -1 -T0` on the same raw bytes.

For the bundled CT (made raw through ingest + extract) and a synthetic 512x512x1024 int16 CT, with
and without gradients, it runs lightbox-ingest and zstd alternately (so load on the shared machine
hits both alike) under /usr/bin/time -v, and reports the median of the runs: MB/s of source voxels,
t_zstd / t_ingest, peak RSS and the compression ratios. Writes ingest.csv, ingest.json and
ingest.png. The input file is read once before timing so that both tools read from page cache.
"""
import argparse
import json
import os
import pathlib
import re
import shutil
import statistics
import struct
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
DATA = pathlib.Path(os.environ.get("LIGHTBOX_DATA_DIR", ROOT.parent / "shared" / "data"))
CT_DICOM = DATA / "dicom" / "ct-abdomen-philips"
TARGETS = {True: 0.2, False: 0.5}  # t_zstd / t_ingest, with and without gradients


def run(cmd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if p.returncode != 0:
        sys.exit(f"ingest_throughput: {' '.join(map(str, cmd))} failed ({p.returncode}): "
                 f"{(p.stderr or p.stdout).strip().splitlines()[-1:]}")
    return p


def timed(cmd):
    """Wall seconds, CPU seconds (user + sys) and peak RSS (KiB) of cmd, from GNU time -v."""
    p = run(["/usr/bin/time", "-v"] + [str(c) for c in cmd])
    wall = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", p.stderr)
    user = float(re.search(r"User time \(seconds\): ([\d.]+)", p.stderr).group(1))
    system = float(re.search(r"System time \(seconds\): ([\d.]+)", p.stderr).group(1))
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    h, m, s = wall.groups()
    return (int(h or 0) * 3600 + int(m) * 60 + float(s)), user + system, int(rss.group(1))


def nifti_to_raw(nii, raw):
    """NIfTI-1 (u)int16 from `lightbox-ingest extract` -> raw + JSON sidecar, voxels as they are."""
    with open(nii, "rb") as f:
        hdr = f.read(352)
        dim = struct.unpack_from("<8h", hdr, 40)
        datatype = struct.unpack_from("<h", hdr, 70)[0]
        pixdim = struct.unpack_from("<8f", hdr, 76)
        vox_offset = int(struct.unpack_from("<f", hdr, 108)[0])
        dtypes = {4: "int16", 512: "uint16"}  # NIfTI DT_INT16, DT_UINT16
        if struct.unpack_from("<i", hdr, 0)[0] != 348 or datatype not in dtypes:
            sys.exit(f"ingest_throughput: {nii} is not little-endian 16-bit NIfTI-1")
        f.seek(vox_offset)
        with open(raw, "wb") as out:
            shutil.copyfileobj(f, out, 1 << 24)
    dims = list(dim[1:4])
    if raw.stat().st_size != 2 * dims[0] * dims[1] * dims[2]:
        sys.exit(f"ingest_throughput: {nii} holds the wrong number of voxels")
    raw.with_suffix(".json").write_text(json.dumps(
        {"dims": dims, "spacing": [float(p) for p in pixdim[1:4]], "dtype": dtypes[datatype],
         "origin": [0, 0, 0]}))
    return dims


def prepare(ingest, work, synth_dims):
    datasets = []
    ct_raw = work / "ct.raw"
    if not ct_raw.exists():
        run([ingest, CT_DICOM, "-o", work / "ct-dicom.lbx", "--progress", "none"])
        run([ingest, "extract", work / "ct-dicom.lbx", "--level", "0", "-o", work / "ct.nii"])
        nifti_to_raw(work / "ct.nii", ct_raw)
        (work / "ct.nii").unlink()
    datasets.append(("ct-abdomen-philips", ct_raw))
    synth = work / "synthetic-ct.raw"
    want = 2 * synth_dims[0] * synth_dims[1] * synth_dims[2]
    if not synth.exists() or synth.stat().st_size != want:
        run([sys.executable, HERE / "make_synthetic_ct.py", synth, "--dims"] +
            [str(d) for d in synth_dims])
    datasets.append(("synthetic-ct", synth))
    return datasets


def chart(rows, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.6))
    names = list(dict.fromkeys(r["dataset"] for r in rows))
    width = 0.2
    xs = range(len(names))
    for i, grad in enumerate([True, False]):
        sub = [next(r for r in rows if r["dataset"] == n and r["gradients"] == grad) for n in names]
        tag = "gradients" if grad else "--no-gradients"
        ax[0].bar([x + (i - 1) * width for x in xs], [r["ingest_mbps"] for r in sub], width,
                  label="lightbox-ingest, " + tag, color=f"C{i}")
        ax[1].bar([x + (2 * i - 1.5) * width for x in xs],
                  [r["t_zstd_over_t_ingest"] for r in sub], width, color=f"C{i}",
                  label=f"wall, {tag}")
        ax[1].bar([x + (2 * i - 0.5) * width for x in xs],
                  [r.get("cpu_zstd_over_cpu_ingest", 0) for r in sub], width, color=f"C{i}",
                  alpha=0.45, hatch="//", label=f"CPU (user+sys), {tag}")
        ax[1].axhline(TARGETS[grad], ls="--", color=f"C{i}", lw=1)
    zs = [statistics.median([r["zstd_mbps"] for r in rows if r["dataset"] == n]) for n in names]
    ax[0].bar([x + width for x in xs], zs, width, label="zstd -1 -T0", color="gray")
    for a in ax:
        a.set_xticks(list(xs))
        a.set_xticklabels(names)
        a.legend(fontsize=8)
    ax[0].set_ylabel("MB/s of source voxels (median wall time)")
    ax[0].set_title("End-to-end throughput, same run")
    ax[1].set_ylabel("t_zstd / t_ingest")
    ax[1].set_title("Ingest relative to zstd -1 -T0 (dashed: targets)")
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default=ROOT / "build-bench" / "bin", type=pathlib.Path,
                    help="folder holding lightbox-ingest")
    ap.add_argument("--work", default=pathlib.Path("/tmp/lightbox-bench"), type=pathlib.Path,
                    help="scratch folder for raw inputs and stores (never the repository)")
    ap.add_argument("--out", default=ROOT / "docs" / "benchmarks", type=pathlib.Path)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--synthetic-dims", type=int, nargs=3, default=[512, 512, 1024])
    ap.add_argument("--threads", type=int, default=0, help="--threads for lightbox-ingest (0: all)")
    ap.add_argument("--chart-only", action="store_true",
                    help="redraw ingest.png from an existing ingest.json")
    a = ap.parse_args()
    if a.chart_only:
        chart(json.loads((a.out / "ingest.json").read_text())["rows"], a.out / "ingest.png")
        return
    ingest = a.bin / "lightbox-ingest"
    if not ingest.exists():
        sys.exit(f"ingest_throughput: {ingest} not found; build the lightbox-ingest target")
    a.work.mkdir(parents=True, exist_ok=True)
    a.out.mkdir(parents=True, exist_ok=True)
    datasets = prepare(ingest, a.work, a.synthetic_dims)

    rows = []
    for name, raw in datasets:
        source = raw.stat().st_size
        dims = json.loads(raw.with_suffix(".json").read_text())["dims"]
        for grad in (True, False):
            with open(raw, "rb") as f:  # warm the page cache for both tools
                while f.read(1 << 24):
                    pass
            store = a.work / f"{name}{'' if grad else '-nograd'}.lbx"
            zst = a.work / f"{name}.raw.zst"
            cmd = [ingest, raw, "-o", store, "--progress", "none"]
            if not grad:
                cmd.append("--no-gradients")
            if a.threads:
                cmd += ["--threads", str(a.threads)]
            ti, tz, ci, cz, ri, rz = [], [], [], [], [], []
            for _ in range(a.runs):
                t, c, r = timed(cmd)
                ti.append(t)
                ci.append(c)
                ri.append(r)
                t, c, r = timed(["zstd", "-1", "-T0", "-q", "-f", raw, "-o", zst])
                tz.append(t)
                cz.append(c)
                rz.append(r)
            mi, mz = statistics.median(ti), statistics.median(tz)
            mci, mcz = statistics.median(ci), statistics.median(cz)
            row = {"dataset": name, "dims": "x".join(map(str, dims)), "gradients": grad,
                   "source_bytes": source, "runs": a.runs,
                   "ingest_s": mi, "zstd_s": mz,
                   "ingest_mbps": source / 1e6 / mi, "zstd_mbps": source / 1e6 / mz,
                   "t_zstd_over_t_ingest": mz / mi, "target": TARGETS[grad],
                   "ingest_cpu_s": mci, "zstd_cpu_s": mcz, "cpu_zstd_over_cpu_ingest": mcz / mci,
                   "ingest_peak_rss_mib": max(ri) / 1024, "zstd_peak_rss_mib": max(rz) / 1024,
                   "store_bytes": store.stat().st_size, "zstd_bytes": zst.stat().st_size,
                   "store_ratio": source / store.stat().st_size,
                   "zstd_ratio": source / zst.stat().st_size,
                   "ingest_s_all": ti, "zstd_s_all": tz, "ingest_cpu_s_all": ci,
                   "zstd_cpu_s_all": cz}
            rows.append(row)
            print(f"{name:20s} gradients={grad!s:5s} ingest {row['ingest_mbps']:7.1f} MB/s "
                  f"zstd {row['zstd_mbps']:7.1f} MB/s  "
                  f"t_zstd/t_ingest {row['t_zstd_over_t_ingest']:.3f} (target {TARGETS[grad]}) "
                  f"cpu ratio {row['cpu_zstd_over_cpu_ingest']:.3f}  "
                  f"RSS {row['ingest_peak_rss_mib']:.0f} MiB  "
                  f"ratio store {row['store_ratio']:.2f} zstd {row['zstd_ratio']:.2f}", flush=True)
            store.unlink()
            zst.unlink()

    cols = ["dataset", "dims", "gradients", "source_bytes", "runs", "ingest_s", "zstd_s",
            "ingest_mbps", "zstd_mbps", "t_zstd_over_t_ingest", "target", "ingest_cpu_s",
            "zstd_cpu_s", "cpu_zstd_over_cpu_ingest", "ingest_peak_rss_mib",
            "zstd_peak_rss_mib", "store_bytes", "zstd_bytes", "store_ratio", "zstd_ratio"]
    with open(a.out / "ingest.csv", "w") as f:
        f.write(",".join(cols) + "\n")
        for r in rows:
            f.write(",".join(f"{r[c]:.4f}" if isinstance(r[c], float) else str(r[c]).lower()
                             if isinstance(r[c], bool) else str(r[c]) for c in cols) + "\n")
    info = {"date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "cpus": os.cpu_count(),
            "zstd": run(["zstd", "--version"]).stdout.strip(),
            "ingest_threads": a.threads or "all", "rows": rows}
    (a.out / "ingest.json").write_text(json.dumps(info, indent=2) + "\n")
    chart(rows, a.out / "ingest.png")
    print(f"wrote {a.out / 'ingest.csv'}, ingest.json, ingest.png")


if __name__ == "__main__":
    main()
