#!/usr/bin/env bash
# Installs the build tree into a scratch prefix and builds tests/install_consumer against it:
# every installed header compiles alone and the consumer links.  run.sh <build-dir> <scratch-dir>
set -euo pipefail
build="$1"
scratch="$2"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
rm -rf "$scratch/prefix"
mkdir -p "$scratch"
cmake --install "$build" --prefix "$scratch/prefix" > "$scratch/install.log"
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S "$here" -B "$scratch/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$scratch/prefix" "${launcher[@]}"
cmake --build "$scratch/consumer" -j "$(nproc)"
"$scratch/consumer/consumer"
