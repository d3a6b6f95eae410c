#!/usr/bin/env bash
# Installs every Debian 12 package footscan needs to build, test and run its demo.
# Idempotent: packages already present are skipped; usable on its own (as root or with sudo).
#   tools/install-deps.sh            # everything (build, tests, demo)
#   tools/install-deps.sh --check    # print missing packages, install nothing (exit 1 if any)
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git
  clang libclang-rt-14-dev llvm lld
  # core
  libeigen3-dev libfmt-dev libspdlog-dev nlohmann-json3-dev libcli11-dev libtbb-dev
  libopenmesh-dev libzip-dev zlib1g-dev
  # calib / recon
  libopencv-dev libopencv-contrib-dev libceres-dev libembree-dev colmap opencv-doc
  # fitting (header-only KD-tree)
  libnanoflann-dev
  # drivers
  libaravis-dev aravis-tools libusb-1.0-0-dev libumockdev-dev umockdev libglib2.0-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev iproute2 python3 python3-numpy
  # batch executor on Slurm, and the single-node Slurm of the tests (tools/ci/slurm/)
  slurmctld slurmd slurm-client munge
  # reports and exports (glTF), the viewer's HTTP server, the browser tests (headless Chromium)
  libtinygltf-dev libcpp-httplib-dev chromium
)
# Node.js and npm build the viewer's page (viewer/web); Debian's packages when the machine has none.
if ! command -v npm >/dev/null 2>&1; then packages+=(nodejs npm); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ "${1:-}" == "--check" ]]; then
  if ((${#missing[@]})); then printf 'missing: %s\n' "${missing[*]}"; exit 1; fi
  echo "all ${#packages[@]} packages installed"; exit 0
fi

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages already installed"
else
  sudo=""
  if [[ $(id -u) -ne 0 ]]; then sudo="sudo"; fi
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -q
  $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# The viewer's web packages (three.js, esbuild, playwright-core) from the npm registry, exactly
# as viewer/web/package-lock.json pins them; the build bundles them and never downloads.
web="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/viewer/web"
if [[ ! -d "$web/node_modules" || "$web/package-lock.json" -nt "$web/node_modules/.package-lock.json" ]]; then
  echo "install-deps: npm ci --prefix viewer/web"
  npm ci --prefix "$web" --no-audit --no-fund
fi
