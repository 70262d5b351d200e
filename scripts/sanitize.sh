#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Builds the tests and vmo with AddressSanitizer and UndefinedBehaviorSanitizer
# (-O1 -g1, assertions on: no NDEBUG) in ./build-sanitize and runs them (the
# reader fuzzing included); any sanitizer report fails.
# usage: scripts/sanitize.sh [extra CMake arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh > /dev/null
flags="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-O1 -g1" \
      "-DCMAKE_CXX_FLAGS=$flags" "-DCMAKE_EXE_LINKER_FLAGS=$flags" \
      -DVMO_BUILD_EXAMPLES=OFF -DVMO_BUILD_BENCHMARKS=OFF -DVMO_NATIVE_ARCH=OFF "$@" \
      > build-sanitize.configure.log 2>&1 || { cat build-sanitize.configure.log; exit 1; }
cmake --build build-sanitize -j "$(nproc 2> /dev/null || echo 2)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:halt_on_error=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
cd build-sanitize
# The consumer project installs and builds the package: nothing to sanitize there.
ctest --output-on-failure -j 2 -E consumer_project
