#!/usr/bin/python3
"""Plots latency.json (latency_bench.mjs): per change, the preview and DVI latencies, with p50/p95."""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

src, out = sys.argv[1], sys.argv[2]
r = json.load(open(src))
rows = r["rows"]
fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [2.2, 1]})
for key, colour, label in (("preview_ms", "tab:blue", "preview (viewer JPEG shown)"),
                           ("dvi_ms", "tab:orange", "light-field DVI frame complete")):
    for kind, marker in (("preset", "o"), ("rotate", "^")):
        pts = [(x["i"], x[key]) for x in rows if x["kind"] == kind]
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], c=colour, marker=marker, s=22,
                   label=f"{label}, {kind}")
    ax.axhline(r[key]["p50"], color=colour, lw=1, ls="--")
    ax.axhline(r[key]["p95"], color=colour, lw=1, ls=":")
ax.set_xlabel("change (even: preset switch, odd: rotation drag)")
ax.set_ylabel("ms from the input event")
ax.set_ylim(bottom=0)
ax.legend(fontsize=7, loc="upper right")
ax.set_title(f"{r['dataset']}, {r['display'].split(' (')[0]}, 2 nodes, loopback", fontsize=9)
data = [[x["preview_ms"] for x in rows], [x["dvi_ms"] for x in rows]]
bx.boxplot(data, labels=["preview", "DVI"], whis=(5, 95))
bx.set_ylim(bottom=0)
bx.set_title("p50 {:.0f} / p95 {:.0f} ms (preview)\np50 {:.0f} / p95 {:.0f} ms (DVI)".format(
    r["preview_ms"]["p50"], r["preview_ms"]["p95"], r["dvi_ms"]["p50"], r["dvi_ms"]["p95"]), fontsize=9)
fig.tight_layout()
fig.savefig(out, dpi=110)
