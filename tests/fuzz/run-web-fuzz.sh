#!/usr/bin/env bash
# Fuzzes the control page's request parsing path and the scene reader with libFuzzer:
# run-web-fuzz.sh SECONDS (each target). The clang build lives in build-fuzz/ (or
# $LIGHTBOX_FUZZ_BUILD, shared with run-fuzz.sh). Seeds: real requests and the shipped scenes.
set -euo pipefail
seconds=${1:-300}
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${LIGHTBOX_FUZZ_BUILD:-$root/build-fuzz}
work=$(mktemp -d /tmp/lightbox-web-fuzz-XXXXXX)
trap 'rm -rf "$work"' EXIT

CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DLIGHTBOX_BUILD_FUZZ=ON \
  -DLIGHTBOX_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" --target fuzz_http_request fuzz_scene_json >/dev/null

mkdir -p "$work/http" "$work/scene"
printf 'GET / HTTP/1.1\r\nHost: localhost\r\n\r\n' >"$work/http/get"
printf 'GET /api/datasets/ct1%%2Fx?y=1 HTTP/1.1\r\nHost: a\r\nCookie: lb_session=%064d\r\n\r\n' 0 \
  >"$work/http/cookie"
printf 'POST /api/login HTTP/1.1\r\nHost: a\r\nContent-Type: application/json\r\nContent-Length: 35\r\n\r\n{"name":"admin","password":"secret"}' \
  >"$work/http/login"
printf 'POST /api/scene HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: chunked\r\nX-CSRF-Token: 0\r\n\r\n4\r\n{"a"\r\n3\r\n:1}\r\n0\r\n\r\n' \
  >"$work/http/chunked"
printf 'POST / HTTP/1.1\r\nExpect: 100-continue\r\nContent-Length: 2\r\nConnection: close\r\n\r\n{}' \
  >"$work/http/expect"
cp "$root"/config/scenes/*.json "$work/scene/"
echo '{"mode":"mip","window":{"center":40,"width":400},"clip_planes":[{"normal":[1,0,0],"offset":2}]}' \
  >"$work/scene/mip.json"

for target in fuzz_http_request:http fuzz_scene_json:scene; do
  name=${target%%:*}
  corpus=$work/${target##*:}
  echo "== $name"
  "$build/bin/$name" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=16384 \
    -print_final_stats=1 "$corpus" 2>&1 | tail -n 6
done
