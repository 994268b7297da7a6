#!/usr/bin/env bash
# The main job on the embedded default: ingest the bundled CT into a brick store and print its
# summary. Usage: deploy/demo.sh [output folder, default out/]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LIGHTBOX_BUILD_DIR:-$root/build}
out=${1:-$root/out}
ct=${LIGHTBOX_DEMO_CT:-$root/../shared/data/dicom/ct-abdomen-philips}
"$root/deploy/build.sh" --target lightbox-ingest
mkdir -p "$out"
if [ ! -d "$ct" ]; then
  echo "demo: the bundled CT is not at $ct (set LIGHTBOX_DEMO_CT)" >&2
  exit 1
fi
"$build/bin/lightbox-ingest" "$ct" -o "$out/ct-abdomen.lbx"
"$build/bin/lightbox-ingest" verify "$out/ct-abdomen.lbx"
