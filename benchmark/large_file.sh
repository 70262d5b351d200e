#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
# `vmo` end to end on one large MEDIT file: meshes CGAL's hand.off with
# `vmo mesh --size SIZE` (0.0065 gives about 3.9M tetrahedra in about a
# minute and 1.5 GB), then times `vmo quality` and `vmo optimize` (defaults)
# on it, twice each, alternating with BASELINE (another vmo build) when one
# is given, and prints wall seconds, the optimizer's own seconds and the
# peak memory of each run. With BASELINE, the two outputs must be the same
# file (a change meant to be faster only).
#
#   bash benchmark/large_file.sh [VMO] [BASELINE_VMO] [SIZE] [WORK_DIR]
vmo=$(realpath "${1:-./build/vmo}")
baseline=${2:+$(realpath "$2")}
size=${3:-0.0065}
work=${4:-$(mktemp -d)}
archive=/usr/share/doc/libcgal-dev/data.tar.gz
[ -x "$vmo" ] || { echo "no vmo at $vmo"; exit 2; }
[ -z "$baseline" ] || [ -x "$baseline" ] || { echo "no baseline vmo at $2"; exit 2; }
[ -f "$archive" ] || { echo "no $archive (install libcgal-demo)"; exit 2; }
mkdir -p "$work" && cd "$work" || exit 2
tar xzf "$archive" data/meshes/hand.off || exit 2
"$vmo" mesh data/meshes/hand.off -o large.mesh --size "$size" > mesh.log 2>&1 || { echo "FAIL vmo mesh: $(tail -1 mesh.log)"; exit 1; }
head -1 mesh.log
echo "file: $(du -m large.mesh | cut -f1) MB"
echo "| run | build | wall seconds | optimizer seconds | peak memory, MB |"
echo "|---|---|---|---|---|"
run() { # name, build label, vmo, args...
  local name=$1 label=$2 bin=$3
  shift 3
  /usr/bin/time -f "%e %M" -o time.txt "$bin" "$@" > run.log 2>&1 || { echo "FAIL $name $label: $(tail -1 run.log)"; exit 1; }
  local optimizer
  optimizer=$(sed -n 's/.* in \([0-9.]*\) s$/\1/p' run.log | head -1)
  read -r wall kb < time.txt
  echo "| $name | $label | $wall | ${optimizer:--} | $((kb / 1024)) |"
}
for round in 1 2; do
  builds="new:$vmo"
  [ -n "$baseline" ] && builds="baseline:$baseline $builds"
  for b in $builds; do
    label=${b%%:*} bin=${b#*:}
    run "vmo quality" "$label" "$bin" quality large.mesh
    run "vmo optimize" "$label" "$bin" optimize large.mesh -o "out-$label.mesh"
  done
done
if [ -n "$baseline" ]; then
  cmp -s out-baseline.mesh out-new.mesh && echo "outputs: the same file" || { echo "FAIL outputs differ"; exit 1; }
fi
