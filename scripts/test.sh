#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Sets everything up, then runs the tests with CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cd build
ctest --output-on-failure -j 2
# A short smoke run of the benchmark (the real runs are outside CI).
./benchmark/benchmark_tetrahedral --smoke
./benchmark/benchmark_table1 --smoke
./benchmark/benchmark_surface --smoke
bash ../benchmark/large_file.sh ./vmo "" 0.05
