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
  # Their skeletons too (header, node table, metadata: what a server sends a node), and one
  # whose header sizes wrap around 2^64, so the remote reader's checks are fuzzed from the start.
  # (The target corrects the header checksum of a copy of every input itself.)
  python3 - "$work/corpus" <<'PY'
import struct, sys
d = sys.argv[1]
HEADER = "<8sIIQQQQQQQII40sQ"  # FileHeader, 128 bytes
for name in ("a", "b"):
    raw = open(f"{d}/{name}.lbx", "rb").read()
    f = list(struct.unpack_from(HEADER, raw))
    meta_off, meta_size, table_off, count = f[4], f[5], f[7], f[8]
    table = raw[table_off:table_off + count * 192]
    open(f"{d}/{name}.skeleton", "wb").write(raw[:128] + table + raw[meta_off:meta_off + meta_size])
# 384 bytes: 128 + 2 * 192 + (2^64 - 128) wraps to 384.
f = list(struct.unpack_from(HEADER, open(f"{d}/a.lbx", "rb").read()))
f[3], f[4], f[5], f[7], f[8] = 2**64 - 1, 0, 2**64 - 128, 0, 2
open(f"{d}/wrap.skeleton", "wb").write(struct.pack(HEADER, *f) + bytes(256))
PY
fi
"$build/bin/fuzz_store_reader" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=262144 \
  -print_final_stats=1 "$work/corpus" 2>&1 | tail -n 12
