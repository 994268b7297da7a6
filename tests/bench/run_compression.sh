#!/usr/bin/env bash
# @brief Builds a store of the bundled CT, runs compression_bench on it and charts the result.
# Usage: tests/bench/run_compression.sh [BIN_DIR] [extra compression_bench options]
# BIN_DIR holds lightbox-ingest and compression_bench (default: build-bench/bin); a
# compression_bench built standalone in build-bench-standalone/bin is used when BIN_DIR lacks one.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${1:-$root/build-bench/bin}"
shift || true
data="${LIGHTBOX_DATA_DIR:-$root/../shared/data}"
ct="$data/dicom/ct-abdomen-philips"
work="${LIGHTBOX_BENCH_WORK:-/tmp/lightbox-bench}"
out="$root/docs/benchmarks"
mkdir -p "$work" "$out"
bench="$bin/compression_bench"
[ -x "$bench" ] || bench="$root/build-bench-standalone/bin/compression_bench"

# The store supplies the gradient channel and checks the bench's brick cut against the real one.
[ -f "$work/ct-dicom.lbx" ] || "$bin/lightbox-ingest" "$ct" -o "$work/ct-dicom.lbx" --progress none
"$bench" "$ct" --store "$work/ct-dicom.lbx" \
    --csv "$out/compression.csv" --json "$out/compression.json" "$@" 2>&1 |
    tee "$work/compression.log"
/usr/bin/python3 "$here/plot_compression.py" "$out/compression.csv" "$out/compression.png"
echo "wrote $out/compression.{csv,json,png}"
