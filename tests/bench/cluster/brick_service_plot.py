"""@brief Plots brick-service.csv: MiB/s of blobs per client count, gRPC against pread."""
import csv
import statistics
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(csv_path, png_path):
    rates = defaultdict(list)  # (config, method, clients) -> MiB/s per round
    with open(csv_path) as f:
        for row in csv.DictReader(f):
            rates[(row["config"], row["method"], int(row["clients"]))].append(float(row["mib_per_s"]))
    configs = sorted({k[0] for k in rates})
    clients = sorted({k[2] for k in rates})
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    width = 0.8 / (2 * len(configs))
    i = 0
    for config in configs:
        for method in ("grpc", "pread"):
            ys = [statistics.median(rates[(config, method, n)]) for n in clients]
            xs = [c + (i - len(configs) + 0.5) * width for c in range(len(clients))]
            ax.bar(xs, ys, width, label=f"{method} ({config})")
            i += 1
    ax.set_xticks(range(len(clients)), [str(n) for n in clients])
    ax.set_xlabel("concurrent clients")
    ax.set_ylabel("MiB/s of stored blobs (median of rounds)")
    ax.set_yscale("log")
    ax.set_title("brick service vs pread, same blobs, same run")
    ax.legend(fontsize=7, loc="lower right", framealpha=0.9)
    for config in configs:
        ratio = [statistics.median(rates[(config, "grpc", n)]) /
                 statistics.median(rates[(config, "pread", n)]) for n in clients]
        bx.plot(clients, ratio, marker="o", label=config)
    bx.set_xscale("log", base=2)
    bx.set_xticks(clients, [str(n) for n in clients])
    bx.set_xlabel("concurrent clients")
    bx.set_ylabel("gRPC / pread throughput")
    bx.set_title("ratio (same run)")
    bx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
