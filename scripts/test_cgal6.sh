#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Builds vmo and the tests against CGAL 6.1.1 (its release tree, header-only,
# from ../shared/deps) with CGAL's deprecated code switched off, in
# ./build-cgal6, and runs the tests. Lean: no examples, no benchmarks.
# usage: scripts/test_cgal6.sh [extra CMake arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh > /dev/null
tarball=""
for d in ../shared/deps ../../shared/deps /work/shared/deps; do
  if [ -f "$d/CGAL-6.1.1.tar.gz" ]; then tarball="$d/CGAL-6.1.1.tar.gz"; break; fi
done
[ -n "$tarball" ] || { echo "CGAL-6.1.1.tar.gz not found in ../shared/deps" >&2; exit 1; }
mkdir -p build-cgal6
[ -d build-cgal6/CGAL-6.1.1 ] || tar -xzf "$tarball" -C build-cgal6
cmake -S . -B build-cgal6 -DCMAKE_BUILD_TYPE=Release -DCGAL_DIR="$PWD/build-cgal6/CGAL-6.1.1" \
      -DCMAKE_CXX_FLAGS=-DCGAL_NO_DEPRECATED_CODE -DVMO_BUILD_EXAMPLES=OFF -DVMO_BUILD_BENCHMARKS=OFF \
      -DVMO_NATIVE_ARCH=OFF "$@" > build-cgal6.configure.log 2>&1 || { cat build-cgal6.configure.log; exit 1; }
grep -q "CGAL 6\.1\.1 from" build-cgal6.configure.log || { cat build-cgal6.configure.log; echo "CMake did not pick CGAL 6.1.1" >&2; exit 1; }
cmake --build build-cgal6 -j "$(nproc 2> /dev/null || echo 2)"
cd build-cgal6
ctest --output-on-failure -j 2
