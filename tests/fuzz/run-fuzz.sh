#!/usr/bin/env bash
# Fuzzes the brick-store reader with libFuzzer: run-fuzz.sh SECONDS [INGEST_BINARY]
# Seeds are real stores written by lightbox-ingest; the clang build lives in build-fuzz/.
set -euo pipefail
seconds=${1:-300}
ingest=${2:-}
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${LIGHTBOX_FUZZ_BUILD:-$root/build-fuzz}
work=$(mktemp -d /tmp/lightbox-fuzz-XXXXXX)
trap 'rm -rf "$work"' EXIT

CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DLIGHTBOX_BUILD_FUZZ=ON \
  -DLIGHTBOX_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" --target fuzz_store_reader >/dev/null

mkdir -p "$work/corpus"
if [ -n "$ingest" ] && [ -x "$ingest" ]; then
  python3 - "$work" <<'PY'
import json, struct, sys, math
d = sys.argv[1]
for name, dims, dtype in (("a", (20, 17, 9), "int16"), ("b", (40, 8, 33), "uint8")):
    n = dims[0] * dims[1] * dims[2]
    fmt = {"int16": "h", "uint8": "B"}[dtype]
    vals = [int(50 + 40 * math.sin(i * 0.1)) for i in range(n)]
    open(f"{d}/{name}.raw", "wb").write(struct.pack("<%d%s" % (n, fmt), *vals))
    json.dump({"dims": dims, "spacing": [1, 1, 2], "dtype": dtype, "origin": [0, 0, 0]},
              open(f"{d}/{name}.json", "w"))
PY
  "$ingest" "$work/a.raw" -o "$work/corpus/a.lbx" --brick 16 --progress none >/dev/null
  "$ingest" "$work/b.raw" -o "$work/corpus/b.lbx" --brick 16 --no-gradients --progress none >/dev/null
fi
"$build/bin/fuzz_store_reader" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=262144 \
  -print_final_stats=1 "$work/corpus" 2>&1 | tail -n 12
