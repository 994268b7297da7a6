#!/usr/bin/python3
"""@brief Charts compression.csv: ratio against one-thread compress MB/s, a panel per channel."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MARKERS = {"zstd": "o", "zstd+dict": "D", "blosc-zstd": "s", "blosc-lz4": "P", "lz4": "^",
           "lz4hc": "v", "lzo": "X"}


def main(csv_path, png_path):
    rows = list(csv.DictReader(open(csv_path)))
    channels = list(dict.fromkeys(r["channel"] for r in rows))
    fig, axes = plt.subplots(1, len(channels), figsize=(7.5 * len(channels), 6.4), squeeze=False)
    for ax, ch in zip(axes[0], channels):
        sub = [r for r in rows if r["channel"] == ch]
        for i, fam in enumerate(MARKERS):
            for shuffled in ("1", "0"):
                pts = [r for r in sub if r["family"] == fam and r["shuffle"] == shuffled]
                if not pts:
                    continue
                blosc = fam.startswith("blosc")  # shuffles inside; the bench never pre-shuffles
                filled = shuffled == "1" or blosc
                label = fam if blosc else fam + (" shuffle" if shuffled == "1" else " no shuffle")
                ax.scatter([float(r["compress_mbps"]) for r in pts],
                           [float(r["ratio"]) for r in pts], marker=MARKERS[fam], s=46,
                           edgecolors=f"C{i}", facecolors=f"C{i}" if filled else "none",
                           label=label)
                for r in pts:
                    if fam.startswith("zstd") or fam.startswith("blosc"):
                        tag = r["level"] + (" bit" if "bitshuffle" in r["codec"] else "")
                        ax.annotate(tag, (float(r["compress_mbps"]), float(r["ratio"])),
                                    fontsize=6, xytext=(3, 3), textcoords="offset points")
        base = next(r for r in sub if r["family"] == "zstd" and r["level"] == "1"
                    and r["shuffle"] == "1")
        ax.scatter([float(base["compress_mbps"])], [float(base["ratio"])], s=260, facecolors="none",
                   edgecolors="red", lw=1.5, label="store default (zstd 1 shuffle)")
        ax.set_xscale("log")
        ax.set_xlabel("compress MB/s, one thread (median of rounds)")
        ax.set_ylabel("compression ratio (raw / compressed, incl. dictionary)")
        ax.set_title(f"{ch} channel: {sub[0]['bricks']} bricks of 34^3")
        ax.grid(True, which="both", alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=6, frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(png_path, dpi=110)


if __name__ == "__main__":
    main(*(sys.argv[1:3] if len(sys.argv) > 2 else ("compression.csv", "compression.png")))
