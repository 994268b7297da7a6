#!/usr/bin/env bash
# The main job on the embedded default: ingest the bundled CT into a brick store and verify it,
# then start lightbox-server and two lightbox-nodes on localhost (TLS, development CA), render
# one light-field frame set of the 96-projector display and compose it into DVI frames
# (out/dvi-<channel>-<batch>.png, 1280x1024), and exit cleanly.
# Usage: deploy/demo.sh [--standalone | --serve] [output folder, default out/]
#   --standalone: render the same frame with lightbox-node alone (out/lightfield/projector-*.png)
#   --serve: leave the server, two nodes and the control page at https://localhost:8443/
#            (LIGHTBOX_WEB_PORT overrides) running until interrupted; the first run creates the
#            admin account, writes its password to out/data/initial-admin-password (mode 600)
#            and shows it on the terminal (accounts in out/data/accounts.json). The server
#            listens on the cluster file's fixed port (50051; LIGHTBOX_PORT overrides), so a
#            restarted server is where the nodes look for it, and it comes back with the scene
#            and the ingest jobs' outcomes (out/data/current-scene.json, ingest-jobs.json)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LIGHTBOX_BUILD_DIR:-$root/build}
standalone=0
serve=0
if [ "${1:-}" = "--standalone" ]; then standalone=1; shift; fi
if [ "${1:-}" = "--serve" ]; then serve=1; shift; fi
out=${1:-$root/out}
ct=${LIGHTBOX_DEMO_CT:-$root/../shared/data/dicom/ct-abdomen-philips}
scene=$root/config/scenes/ct-abdomen-lightfield.json
"$root/deploy/build.sh" --target lightbox-ingest lightbox-node lightbox-server
if [ ! -d "$ct" ]; then
  echo "demo: the bundled CT is not at $ct (set LIGHTBOX_DEMO_CT)" >&2
  exit 1
fi
mkdir -p "$out/data"
store=$out/data/ct-abdomen.lbx
if [ $serve = 0 ] || [ ! -s "$store" ]; then
  "$build/bin/lightbox-ingest" "$ct" -o "$store" --patient-info "$out/data/ct-abdomen.patient.json"
fi
"$build/bin/lightbox-ingest" verify "$store"

if [ $standalone = 1 ]; then
  # Headless EGL (llvmpipe where there is no GPU): all 96 projector images, one process.
  "$build/bin/lightbox-node" render --store "$store" \
    --display "$root/config/displays/holovizio-96.json" --scene "$scene" --out "$out/lightfield"
  exit 0
fi

"$root/deploy/make-dev-ca.sh" "$out/dev-ca" >/dev/null
out=$(cd "$out" && pwd)
cluster=$root/config/clusters/localhost.json
if [ "$out" != "$root/out" ]; then
  # The shipped cluster file names out/; another output folder gets its own copy.
  cluster=$out/cluster.json
  python3 - "$cluster" "$out" "$root" <<'PY'
import json, sys
path, out, root = sys.argv[1:]
c = json.load(open(root + "/config/clusters/localhost.json"))
c["server"]["data_dir"] = out + "/data"
c["display"] = root + "/config/displays/holovizio-96.json"
c["tls"].update(cert=out + "/dev-ca/server.pem", key=out + "/dev-ca/server.key", ca=out + "/dev-ca/ca.pem")
c["token_file"] = out + "/dev-ca/token"
json.dump(c, open(path, "w"), indent=2)
PY
fi
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
portfile=$out/dev-ca/port
rm -f "$portfile"
# Until the server has bound its port (it writes the port file then), however long a busy
# machine takes; a server that exits first (port in use, bad credentials) ends the demo.
wait_for_port() {
  while [ ! -s "$portfile" ]; do
    if ! kill -0 "$1" 2>/dev/null; then echo "demo: lightbox-server did not start" >&2; exit 1; fi
    sleep 0.1
  done
}
if [ $serve = 1 ]; then
  # Ingest from the bundled data or from out/incoming through the page.
  mkdir -p "$out/incoming"
  roots=(--ingest-root "$out/incoming")
  [ -d "$root/../shared/data" ] && roots+=(--ingest-root "$root/../shared/data")
  "$build/bin/lightbox-server" --cluster "$cluster" \
    --data-dir "$out/data" --port "${LIGHTBOX_PORT:-50051}" --port-file "$portfile" --expect-nodes 2 \
    --web-port "${LIGHTBOX_WEB_PORT:-8443}" --initial-scene "$scene" --dataset ct-abdomen \
    "${roots[@]}" &
  pids+=("$!")
  wait_for_port "$!"
  for name in node-a node-b; do
    "$build/bin/lightbox-node" serve --server "localhost:$(cat "$portfile")" \
      --ca "$out/dev-ca/ca.pem" --token-file "$out/dev-ca/token" --name "$name" &
    pids+=("$!")
  done
  echo "demo: the control page is at https://localhost:${LIGHTBOX_WEB_PORT:-8443}/ (development CA:" \
       "$out/dev-ca/ca.pem); Ctrl-C stops it"
  trap 'exit 0' INT TERM
  wait "${pids[0]}"
  exit 0
fi
# A free port (--port 0), written to a file the nodes read: this run renders once and exits,
# so no restarted server has to be found on it.
"$build/bin/lightbox-server" --cluster "$cluster" \
  --data-dir "$out/data" --port 0 --port-file "$portfile" --scene "$scene" --frames 1 \
  --out "$out" --stats "$out/cluster-stats.json" &
server=$!
pids+=("$server")
wait_for_port "$server"
port=$(cat "$portfile")
for name in node-a node-b; do
  "$build/bin/lightbox-node" serve --server "localhost:$port" --ca "$out/dev-ca/ca.pem" \
    --token-file "$out/dev-ca/token" --name "$name" --exit-after 1 &
  pids+=("$!")
done
wait "$server"
for p in "${pids[@]:1}"; do wait "$p"; done
trap - EXIT
echo "demo: DVI frames in $out/dvi-<channel>-<batch>.png, report in $out/cluster-stats.json"
