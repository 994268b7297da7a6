#!/usr/bin/env bash
# Installs the dependencies, builds everything and runs the whole test suite through ctest.
# Extra arguments go to ctest (e.g. -R octree, -L unit).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LIGHTBOX_BUILD_DIR:-$root/build}
"$root/deploy/build.sh"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 900 "$@"
