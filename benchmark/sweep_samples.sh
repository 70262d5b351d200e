#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Robustness sweep over CGAL's sample surfaces: each is meshed by `vmo mesh`
# (mechanical parts as a smooth domain, with --features and, but bull, which
# intersects itself, with --tetgen; organic shapes as a smooth domain and with
# --tetgen), then optimized with eleven option
# sets; every run must succeed and keep the invariants: no inverted or flat
# tetrahedron, each subdomain's volume within --volume-tolerance when the
# boundary slides, boundary vertices within 1e-6 of the diagonal of the
# input when projected exactly, the worst angles no worse than the input's,
# and `vmo quality` must accept the result; with --remove-caps, the output
# must have the input's tetrahedra less those removed, and Triangles that are
# its boundary faces (with any the input had that bound no tetrahedron), each
# kept one oriented as before. Prints one line per run and
# "FAIL ..." lines; exits 1 if any run failed. About 5 minutes.
#
#   bash benchmark/sweep_samples.sh [VMO] [WORK_DIR]
# VMO defaults to ./build/vmo, WORK_DIR to a new temporary directory; the
# surfaces come from CGAL's data archive (package libcgal-demo, installed by
# scripts/setup.sh).
vmo=$(realpath "${1:-./build/vmo}")
work=${2:-$(mktemp -d)}
archive=/usr/share/doc/libcgal-dev/data.tar.gz
[ -x "$vmo" ] || { echo "no vmo at $vmo"; exit 2; }
[ -f "$archive" ] || { echo "no $archive (install libcgal-demo)"; exit 2; }
mkdir -p "$work" && cd "$work" || exit 2
samples="anchor cheese couplingdown cube-meshed pinion_small rotor_small joint tripod bull"
# Closed organic surfaces that do not intersect themselves (TetGen refuses those).
organic="bear blobby eight femur homer knot1"
tar xzf "$archive" $(for m in $samples $organic; do echo "data/meshes/$m.off"; done) || exit 2
data=$work/data/meshes
failed=0
meshes=""
for m in $samples $organic; do
  [ -f "$data/$m.off" ] || { echo "FAIL $m: $data/$m.off is missing"; failed=1; continue; }
  case " $organic " in *" $m "*) generators="- --tetgen" ;; *) generators="- --features --tetgen" ;; esac
  [ "$m" = bull ] && generators="- --features"
  for generator in $generators; do
    [ "$generator" = - ] && generator=""
    case "$generator" in --tetgen) suffix=-t ;; --features) suffix=-f ;; *) suffix="" ;; esac
    tag=$m$suffix
    if ! "$vmo" mesh "$data/$m.off" -o "$tag.mesh" $generator > mesh.log 2>&1; then
      echo "FAIL mesh $tag: $(tail -1 mesh.log)"; failed=1; continue
    fi
    meshes="$meshes $tag"
  done
done
for tag in $meshes; do
  i=0
  for opts in "" "--isometric" "--mu 0.3 --iterations 30" "--sizing uniform" "--volume-tolerance 0.0001" \
              "--surface-tolerance 0.001" "--no-projection" "--fixed-boundary" "--feature-angle 30 --threads 1" \
              "--time-limit 0.05" "--remove-caps 170"; do
    i=$((i + 1))
    if ! "$vmo" optimize "$tag.mesh" -o "$tag-$i.mesh" --report "$tag-$i.json" $opts > run.log 2> err.log; then
      echo "FAIL optimize $tag [$opts]: $(cat err.log)"; failed=1; continue
    fi
    python3 - "$tag-$i.json" "$tag" "$opts" <<'PY' || failed=1
import json, sys
r = json.load(open(sys.argv[1])); tag, opts = sys.argv[2], sys.argv[3]
b, a = r["before"], r["after"]
problems = []
if a["inverted_or_flat"] != 0: problems.append("inverted or flat tetrahedra")
if not r["fixed_boundary"] and r["max_relative_volume_change"] > r["volume_tolerance"] * (1 + 1e-9):
    problems.append("volume change %g" % r["max_relative_volume_change"])
if r["projection"] and r["surface_tolerance"] == 0 and r["max_distance_to_input_boundary_relative"] > 1e-6:
    problems.append("distance to the input %g" % r["max_distance_to_input_boundary_relative"])
if a["min_dihedral_angle"] < b["min_dihedral_angle"] - 1e-9: problems.append("smallest angle lowered")
if a["max_dihedral_angle"] > b["max_dihedral_angle"] + 1e-9: problems.append("largest angle raised")
print("%-16s %-32s %6.2f / %6.2f -> %6.2f / %6.2f  under 10: %4d -> %4d  volume %.4f%%" % (
    tag, opts or "(defaults)", b["min_dihedral_angle"], b["max_dihedral_angle"], a["min_dihedral_angle"],
    a["max_dihedral_angle"], b["tetrahedra_min_dihedral_below_10"], a["tetrahedra_min_dihedral_below_10"],
    100 * r["max_relative_volume_change"]))
for p in problems: print("FAIL %s [%s]: %s" % (tag, opts, p))
sys.exit(1 if problems else 0)
PY
    "$vmo" quality "$tag-$i.mesh" > /dev/null 2> q.log || { echo "FAIL quality $tag [$opts]: $(cat q.log)"; failed=1; }
    case "$opts" in *--remove-caps*)
      python3 - "$tag.mesh" "$tag-$i.mesh" "$tag-$i.json" "$tag" <<'PY' || failed=1
import json, sys
def read(path):
    t = [w for l in open(path) for w in l.split('#')[0].split()]
    def section(name, width):
        if name not in t: return []
        i = t.index(name); n = int(t[i + 1])
        return [tuple(int(x) - 1 for x in t[i + 2 + width * k: i + 2 + width * k + width - 1]) for k in range(n)]
    return section("Triangles", 4), section("Tetrahedra", 5)
def boundary(T):
    count = {}
    for v in T:
        for k in range(4):
            f = tuple(sorted(v[:k] + v[k + 1:])); count[f] = count.get(f, 0) + 1
    return {f for f, c in count.items() if c == 1}
F0, T0 = read(sys.argv[1]); F, T = read(sys.argv[2]); r = json.load(open(sys.argv[3]))
problems = []
if len(T0) - len(T) != r["removed_caps"]: problems.append("%d tetrahedra for %d removed caps" % (len(T), r["removed_caps"]))
if F0:
    stray = {tuple(sorted(f)) for f in F0} - boundary(T0)
    if {tuple(sorted(f)) for f in F} != boundary(T) | stray or len(F) != len({tuple(sorted(f)) for f in F}):
        problems.append("Triangles are not the boundary faces")
    cyc = lambda f: min(f[i:] + f[:i] for i in range(3))
    old = {tuple(sorted(f)): cyc(f) for f in F0}
    if any(tuple(sorted(f)) in old and old[tuple(sorted(f))] != cyc(f) for f in F):
        problems.append("a kept triangle was turned over")
for p in problems: print("FAIL %s [--remove-caps]: %s" % (sys.argv[4], p))
sys.exit(1 if problems else 0)
PY
    ;; esac
  done
done
[ $failed -eq 0 ] && echo "all runs kept the invariants" || echo "some runs FAILED"
exit $failed
