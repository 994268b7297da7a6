#!/usr/bin/env bash
# Installs the dependencies and builds Lightbox into build/ (or $LIGHTBOX_BUILD_DIR).
# Usage: deploy/build.sh [cmake --build arguments, e.g. --target lightbox-ingest]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LIGHTBOX_BUILD_DIR:-$root/build}
"$root/deploy/install-deps.sh" >&2
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLIGHTBOX_SKIP_MODULES="" >&2
cmake --build "$build" -j"$(nproc)" "$@" >&2
