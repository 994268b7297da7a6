#!/usr/bin/env python3
"""Cluster benchmark (issue 4): frames per second, end-to-end latency and bytes on the wire for
1, 2 and 4 lightbox-node processes under one lightbox-server on this machine, in one run.

Each configuration renders the same scene for --frames epochs one after another: the first is
cold (bricks fetched), the rest warm (bricks resident on the nodes). Latency is the server's
submit -> presented time of each epoch. Writes docs/benchmarks/cluster/cluster.{csv,json,png}.

Usage: tests/bench/cluster/cluster_bench.py --bin build/bin --store out/data/ct-abdomen.lbx
"""
import argparse, csv, json, os, shutil, subprocess, sys, tempfile, time

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def run_config(args, nodes, work):
    data = os.path.join(work, "data")
    os.makedirs(data, exist_ok=True)
    link = os.path.join(data, "ct.lbx")
    if not os.path.exists(link):
        os.symlink(os.path.abspath(args.store), link)
    stats = os.path.join(work, f"stats-{nodes}.json")
    port_file = os.path.join(work, "port")
    if os.path.exists(port_file):
        os.remove(port_file)
    ca = os.path.join(ROOT, "out", "dev-ca")  # what config/clusters/localhost.json names
    server = subprocess.Popen([
        os.path.join(args.bin, "lightbox-server"), "--cluster",
        os.path.join(ROOT, "config", "clusters", "localhost.json"), "--data-dir", data,
        "--port", "0", "--port-file", port_file, "--expect-nodes", str(nodes),
        "--scene", args.scene, "--frames", str(args.frames), "--stats", stats],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    for _ in range(200):
        if os.path.exists(port_file) and open(port_file).read().strip():
            break
        time.sleep(0.05)
    port = open(port_file).read().strip()
    procs = [subprocess.Popen([
        os.path.join(args.bin, "lightbox-node"), "serve", "--server", f"localhost:{port}",
        "--ca", os.path.join(ca, "ca.pem"), "--token-file", os.path.join(ca, "token"),
        "--name", f"node-{i}", "--exit-after", str(args.frames), "--threads", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(nodes)]
    _, err = server.communicate(timeout=3600)
    for p in procs:
        p.wait(timeout=120)
    if server.returncode != 0:
        sys.exit(f"cluster_bench: server failed with {nodes} nodes: {err.decode()[-500:]}")
    return json.load(open(stats))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--store", default=os.path.join(ROOT, "out", "data", "ct-abdomen.lbx"))
    ap.add_argument("--scene", default=os.path.join(ROOT, "config", "scenes", "ct-abdomen-lightfield.json"))
    ap.add_argument("--nodes", default="1,2,4")
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks", "cluster"))
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="lightbox-cluster-bench-")
    # localhost.json's TLS paths: out/dev-ca (made if missing; the script is idempotent).
    subprocess.run([os.path.join(ROOT, "deploy", "make-dev-ca.sh"), os.path.join(ROOT, "out", "dev-ca")],
                   check=True, stdout=subprocess.DEVNULL)
    rows = []
    for n in [int(x) for x in args.nodes.split(",")]:
        t0 = time.time()
        s = run_config(args, n, work)
        wall = time.time() - t0
        frames = s["frames"]
        warm = frames[1:] or frames
        warm_ms = sum(f["presented_ms"] for f in warm) / len(warm)
        tiles_per_node = [1000.0 / nd["mean_tile_ms"] for nd in s["nodes"] if nd["mean_tile_ms"] > 0]
        rows.append({
            "nodes": n,
            "cold_latency_ms": frames[0]["presented_ms"],
            "warm_latency_ms": warm_ms,
            "warm_fps": 1000.0 / warm_ms,
            "tile_bytes_per_frame": frames[0]["tile_bytes"],
            "blob_bytes_total": s["blob_bytes_sent"],
            "blob_bytes_per_node_cold": s["blob_bytes_sent"] / n,
            "per_node_tiles_per_s": sum(tiles_per_node) / max(1, len(tiles_per_node)),
            "frames": len(frames),
            "run_wall_s": wall,
        })
        print(json.dumps(rows[-1]), flush=True)
    base = rows[0]["warm_fps"]
    for r in rows:
        r["fps_ratio_vs_1_node"] = r["warm_fps"] / base
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "cluster.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    json.dump({"store": os.path.basename(args.store), "scene": os.path.basename(args.scene),
               "frames_per_config": args.frames, "rows": rows},
              open(os.path.join(args.out, "cluster.json"), "w"), indent=2)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ns = [r["nodes"] for r in rows]
    ax[0].plot(ns, [r["warm_latency_ms"] / 1000 for r in rows], "o-", label="warm frame")
    ax[0].plot(ns, [r["cold_latency_ms"] / 1000 for r in rows], "s--", label="cold frame")
    ax[0].set_xlabel("node processes (2 CPU cores)")
    ax[0].set_ylabel("submit -> presented, s")
    ax[0].set_xticks(ns)
    ax[0].legend()
    ax[1].bar([str(n) for n in ns], [r["fps_ratio_vs_1_node"] for r in rows])
    ax[1].set_xlabel("node processes")
    ax[1].set_ylabel("warm fps / 1-node fps (same run)")
    fig.suptitle("lightbox-server + lightbox-node, 96-projector light field, llvmpipe")
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "cluster.png"), dpi=110)
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
