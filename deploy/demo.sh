#!/usr/bin/env bash
# The main job on the embedded default: ingest the bundled CT into a brick store, verify it,
# and render it onto the 96-projector light field (out/lightfield/projector-000..095.png).
# Usage: deploy/demo.sh [output folder, default out/]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LIGHTBOX_BUILD_DIR:-$root/build}
out=${1:-$root/out}
ct=${LIGHTBOX_DEMO_CT:-$root/../shared/data/dicom/ct-abdomen-philips}
"$root/deploy/build.sh" --target lightbox-ingest lightbox-node
mkdir -p "$out"
if [ ! -d "$ct" ]; then
  echo "demo: the bundled CT is not at $ct (set LIGHTBOX_DEMO_CT)" >&2
  exit 1
fi
"$build/bin/lightbox-ingest" "$ct" -o "$out/ct-abdomen.lbx"
"$build/bin/lightbox-ingest" verify "$out/ct-abdomen.lbx"
# Headless EGL (llvmpipe where there is no GPU): one DVR frame of all 96 projector images.
"$build/bin/lightbox-node" render --store "$out/ct-abdomen.lbx" \
  --display "$root/config/displays/holovizio-96.json" \
  --scene "$root/config/scenes/ct-abdomen-lightfield.json" --out "$out/lightfield"
