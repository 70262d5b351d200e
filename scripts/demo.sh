#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Sets everything up, then runs the main job: mesh CGAL's hand sample with
# Mesh_3 (no optimizers), improve it, print a before/after table.
# usage: scripts/demo.sh [OUTPUT_DIR]   (default: ./vmo-demo)
set -euo pipefail
cd "$(dirname "$0")/.."
VMO_BUILD_TARGETS=vmo bash scripts/setup.sh # the demo needs vmo only; scripts/test.sh builds the rest
./build/vmo demo "${1:-vmo-demo}"
