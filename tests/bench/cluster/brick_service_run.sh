#!/usr/bin/env bash
# @brief Runs the brick service benchmark twice (glibc malloc defaults, then with
# transport::retainFreedMemory()) and plots docs/benchmarks/cluster/brick-service.{csv,png}.
# Hand-run, not a ctest test.
# Usage: tests/bench/cluster/brick_service_run.sh BENCH_BINARY [STORE] [extra bench options...]
set -euo pipefail
root=$(cd "$(dirname "$0")/../../.." && pwd)
bench=${1:?usage: $0 BENCH_BINARY [STORE] [options...]}
store=${2:-$root/out/ct.lbx}
shift $(( $# >= 2 ? 2 : 1 ))
scratch=/tmp/lightbox-bench
mkdir -p "$scratch"
"$root/deploy/make-dev-ca.sh" "$scratch/ca" >/dev/null
out=$root/docs/benchmarks/cluster
mkdir -p "$out"
csv=$out/brick-service.csv
rm -f "$csv"
common=(--store "$store" --credentials "$scratch/ca" --csv "$csv" --append "$@")
"$bench" "${common[@]}" --label malloc-default
# transport::retainFreedMemory(): freed blob buffers stay in the process instead of going back
# to the kernel (every fresh page costs a fault, which is expensive in this VM).
"$bench" "${common[@]}" --label retain-freed-memory --retain-freed-memory
/usr/bin/python3 "$(dirname "$0")/brick_service_plot.py" "$csv" "$out/brick-service.png"
