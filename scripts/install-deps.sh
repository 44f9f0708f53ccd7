#!/usr/bin/env bash
# Installs every Debian (bookworm) package the project builds, tests and runs with.
# Idempotent: when everything is present it only checks and returns.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config ccache git
  libeigen3-dev libopencv-dev libopencv-contrib-dev
  libpcl-dev libboost-dev libboost-system-dev libdraco-dev
  libopenni2-dev libglfw3-dev libglm-dev libosmesa6-dev libgl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libspdlog-dev libfmt-dev libnanoflann-dev
  zlib1g-dev libjpeg-dev libpng-dev python3 gnuplot-nox
  libssl-dev openssl iproute2 xvfb
)

# --fuzz: also clang and its sanitizer/libFuzzer runtimes (scripts/fuzz.sh).
if [ "${1:-}" = "--fuzz" ]; then PACKAGES+=(clang libclang-rt-14-dev); fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
