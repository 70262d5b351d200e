#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Installs the Debian packages the project needs (when missing), then
# configures and builds in ./build: everything, or only the targets named
# in VMO_BUILD_TARGETS (space-separated; scripts/demo.sh builds vmo alone).
# usage: [VMO_BUILD_TARGETS="vmo ..."] scripts/setup.sh [extra CMake arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
packages=(g++ cmake make python3 libcgal-dev libcgal-demo libeigen3-dev libtbb-dev libtet1.5-dev tetgen
          libgmp-dev libmpfr-dev libboost-dev time)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" > /dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo=sudo
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" > /dev/null
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@" > build.configure.log 2>&1 || { cat build.configure.log; exit 1; }
jobs=$(nproc 2> /dev/null || echo 2)
if [ -n "${VMO_BUILD_TARGETS:-}" ]; then
  # shellcheck disable=SC2086 # one word per target
  cmake --build build -j "$jobs" --target ${VMO_BUILD_TARGETS}
else
  cmake --build build -j "$jobs"
fi
