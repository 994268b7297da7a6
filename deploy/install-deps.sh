#!/usr/bin/env bash
# Installs every Debian package Lightbox needs to build, test and run. Idempotent.
set -euo pipefail

packages=(
  # build
  build-essential cmake ninja-build pkg-config git
  # libraries named in the brief
  libzstd-dev zstd libblosc-dev libxxhash-dev
  libdcmtk-dev dcmtk libopenjp2-7-dev
  libvtk9-dev libopenvdb-dev libtbb-dev
  nlohmann-json3-dev libcli11-dev libspdlog-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  # benchmark peers (LZ4, LZO) and tools
  liblz4-dev liblzo2-dev lz4 python3 python3-matplotlib python3-numpy time
  # test peers: dcm2niix, a real PACS, fuzzing runtime
  dcm2niix orthanc clang libclang-rt-14-dev
  # headless EGL + OpenGL 4.5 (libglvnd headers and dispatch, Mesa llvmpipe where no GPU)
  libegl-dev libgl-dev libopengl-dev libegl-mesa0 libgl1-mesa-dri
  # gzip'd raw test volumes (tests/unit/raycast real-data test)
  zlib1g-dev
  # PNG output of lightbox-node (cv::imwrite)
  libopencv-dev
  # render benchmark (tests/bench/render): VTK's mappers under Xvfb, PSNR/SSIM with OpenCV
  python3-vtk9 python3-opencv xvfb xauth
  # the cluster: gRPC + protobuf (transport), OpenSSL (dev CA, TLS), GLFW (DVI output windows),
  # iproute2 (tc netem in the failover tests)
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler openssl libssl-dev
  libglfw3-dev iproute2
  # the control page: HTTPS (Boost.Beast over OpenSSL; cpp-httplib as the tests' client),
  # password hashing (libsodium's Argon2id), the 3D mouse (libusb)
  libboost-dev libcpp-httplib-dev libsodium-dev libusb-1.0-0-dev
  # the control page's browser tests: Debian's Chromium driven by playwright-core under node
  chromium nodejs
)
# npm: Debian's package, unless the installed nodejs already brings its own (NodeSource's does,
# and conflicts with Debian's npm).
command -v npm >/dev/null 2>&1 || packages+=(npm)
root=$(cd "$(dirname "$0")/.." && pwd)

# The browser tests' npm packages, exactly as tests/browser/package-lock.json pins them; done
# again only when the lock file changes. playwright-core must never fetch a browser of its own.
npm_packages() {
  local dir=$root/tests/browser stamp=$root/tests/browser/node_modules/.lightbox-lock.sha256
  local want
  want=$(sha256sum "$dir/package-lock.json" | cut -d' ' -f1)
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    echo "install-deps: tests/browser npm packages present"
    return
  fi
  PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --prefix "$dir" --no-audit --no-fund --loglevel=error
  echo "$want" >"$stamp"
  echo "install-deps: installed tests/browser npm packages"
}

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  npm_packages
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
# Debian starts orthanc as a system service; the tests run their own instance.
if command -v systemctl >/dev/null && systemctl is-active --quiet orthanc 2>/dev/null; then
  $SUDO systemctl stop orthanc || true
fi
echo "install-deps: installed ${#missing[@]} packages"
npm_packages
