#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Command-line contract of vmo: good runs keep everything but coordinates;
# each kind of bad input gives a message naming file, line and problem, a
# non-zero exit, no output file, and leaves the input untouched.
# usage: cli_test.sh VMO WORKDIR [DATA_DIR]
set -u
export PYTHONPATH="$(cd "$(dirname "$0")" && pwd)${PYTHONPATH:+:$PYTHONPATH}"
vmo=$1
work=$2
data=${3:-}
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
passed=0
failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAILED: $*"; }

# A 2x2x2 lattice: 27 vertices, 48 tetrahedra, boundary triangles with references.
python3 - <<'PY'
from lattice_mesh import cube_lattice, index
n = 2
idx = lambda i, j, k: index(n, i, j, k)
pts, tets = cube_lattice(n)
# jitter the centre vertex so there is something to improve
pts[idx(1, 1, 1) - 1] = (1.3, 0.8, 1.2)
with open("cube.mesh", "w") as f:
    f.write("MeshVersionFormatted 2\n# a comment line\nDimension 3\nVertices\n%d\n" % len(pts))
    for v, p in enumerate(pts):
        f.write("%g %g %g %d\n" % (p[0], p[1], p[2], 7 if v % 2 else 0))
    f.write("Corners\n2\n1\n27\n")
    f.write("Triangles\n2\n1 2 4 11\n1 3 4 12\n")
    f.write("Tetrahedra\n%d\n" % len(tets))
    for t in tets:
        f.write("%d %d %d %d 3\n" % tuple(t))
    f.write("End\n")
PY
cp cube.mesh cube.orig

expect_fail() { # name, expected exit code, expected text, command...
  local name=$1 code=$2 text=$3
  shift 3
  "$@" > out.txt 2> err.txt
  local rc=$?
  if [ "$rc" -ne "$code" ]; then bad "$name: exit $rc, expected $code ($(cat err.txt))"; return; fi
  if ! grep -qF -- "$text" err.txt; then bad "$name: message lacks '$text': $(cat err.txt)"; return; fi
  ok
}

# ---- good runs
if "$vmo" optimize cube.mesh -o out.mesh --report report.json --iterations 5 > out.txt 2> err.txt; then ok; else bad "optimize failed: $(cat err.txt)"; fi
cmp -s cube.mesh cube.orig && ok || bad "the input was modified"
python3 - <<'PY' && ok || bad "output does not keep the input's structure"
import json
def sections(path):
    lines = [l.split('#')[0].split() for l in open(path)]
    return [t for l in lines for t in l]
a, b = sections("cube.mesh"), sections("out.mesh")
assert len(a) == len(b), (len(a), len(b))
# Every token but the coordinates is kept (vertex refs, triangles, tets, corners).
iv = a.index("Vertices"); n = int(a[iv + 1])
coords = set(range(iv + 2, iv + 2 + 4 * n))
for i, (x, y) in enumerate(zip(a, b)):
    if i in coords and (i - iv - 2) % 4 != 3:
        continue
    assert x == y, (i, x, y)
# The jittered centre moved; boundary vertices slid on the cube's faces
# (the coordinates that put them there are kept exactly) and its edges;
# the cube's corners stay.
va = [list(map(float, a[iv + 2 + 4 * v: iv + 5 + 4 * v])) for v in range(n)]
vb = [list(map(float, b[iv + 2 + 4 * v: iv + 5 + 4 * v])) for v in range(n)]
assert va[13] != vb[13]
for v in range(n):
    on = [c for c in range(3) if va[v][c] in (0.0, 2.0)]
    assert all(vb[v][c] == va[v][c] for c in on), (v, va[v], vb[v])
    if len(on) == 3: assert va[v] == vb[v]
r = json.load(open("report.json"))
assert r["fixed_boundary"] is False
assert r["after"]["min_dihedral_angle"] > r["before"]["min_dihedral_angle"]
assert r["after"]["inverted_or_flat"] == 0
assert len(r["history"]) >= 2 and r["history"][0]["iteration"] == 0
assert r["max_distance_to_input_boundary_relative"] <= 1e-6
assert r["max_relative_volume_change"] < 1e-3
assert r["vertices"] == {"free": 1, "surface": 6, "curve": 12, "fixed": 8}, r["vertices"]
PY
# The same mesh spelled otherwise (CRLF line ends, comments after numbers,
# '+' signs, keywords in lower case, two records on a line, no final line
# end) is read as the same mesh: the output is the same file.
python3 - <<'PY'
import re
text = open("cube.mesh").read()
text = text.replace("Vertices\n", "vertices # the points\n").replace("Tetrahedra\n", "TETRAHEDRA\n")
lines = text.split("\n")
lines = [re.sub(r"^(\d+) ", r"+\1 ", l) if i % 3 == 0 else l for i, l in enumerate(lines)]
lines[-4] = lines[-4] + " " + lines[-3]; del lines[-3]   # the last tetrahedron beside the one before
text = "\r\n".join(l + ("  # note" if i % 5 == 4 else "") for i, l in enumerate(lines)).rstrip("\r\n")
open("spelled.mesh", "w", newline="").write(text)
PY
"$vmo" optimize cube.mesh -o plain-out.mesh --iterations 3 > /dev/null 2>&1
if "$vmo" optimize spelled.mesh -o spelled-out.mesh --iterations 3 > /dev/null 2> err.txt && cmp -s plain-out.mesh spelled-out.mesh; then ok
else bad "a differently spelled copy of the mesh gave another result: $(cat err.txt)"; fi
# --fixed-boundary: only the centre moves.
"$vmo" optimize cube.mesh -o fixed.mesh --fixed-boundary > /dev/null 2>&1
python3 - <<'PY' && ok || bad "--fixed-boundary moved a boundary vertex"
def verts(path):
    t = [w for l in open(path) for w in l.split('#')[0].split()]
    iv = t.index("Vertices"); n = int(t[iv + 1])
    return [t[iv + 2 + 4 * v: iv + 5 + 4 * v] for v in range(n)]
a, b = verts("cube.mesh"), verts("fixed.mesh")
assert a[13] != b[13] and all(a[v] == b[v] for v in range(len(a)) if v != 13)
PY
# Corners and RequiredVertices stay; an Edges section marks a feature curve:
# a vertex on it moves only along it.
python3 - <<'PY'
t = open("cube.mesh").read()
# The face centre (1, 1, 0) is vertex 13; mark the chain 10-13-16 (x = 1, z = 0)
# as a curve: 13 slides along it, 10 and 16 (where it meets the cube's edges)
# become corners. Vertex 11, the face centre (1, 0, 1), is required.
t = t.replace("Triangles\n", "Edges\n2\n10 13 1\n13 16 1\nRequiredVertices\n1\n11\nTriangles\n")
open("marked.mesh", "w").write(t)
PY
if "$vmo" optimize marked.mesh -o marked-out.mesh --report marked.json > /dev/null 2> err.txt; then ok; else bad "optimize marked: $(cat err.txt)"; fi
python3 - <<'PY' && ok || bad "Edges / RequiredVertices not honoured"
import json
def verts(path):
    t = [w for l in open(path) for w in l.split('#')[0].split()]
    iv = t.index("Vertices"); n = int(t[iv + 1])
    return [list(map(float, t[iv + 2 + 4 * v: iv + 5 + 4 * v])) for v in range(n)]
a, b = verts("marked.mesh"), verts("marked-out.mesh")
assert b[12][0] == a[12][0] and b[12][2] == a[12][2], (a[12], b[12])  # along x = 1, z = 0
assert b[9] == a[9] and b[15] == a[15]                                   # new corners
assert b[10] == a[10]                                                    # RequiredVertices
r = json.load(open("marked.json"))
assert r["vertices"] == {"free": 1, "surface": 4, "curve": 11, "fixed": 11}, r["vertices"]
text = open("marked-out.mesh").read()
assert "Edges" in text and "RequiredVertices" in text
PY
for flag in --conformal --isometric "--mu 0.3" --fixed-boundary "--threads 1" "--time-limit 10"; do
  # shellcheck disable=SC2086
  if "$vmo" optimize cube.mesh -o out2.mesh $flag > /dev/null 2> err.txt; then ok; else bad "optimize $flag: $(cat err.txt)"; fi
done
if "$vmo" quality out.mesh --json > q.json 2> err.txt && python3 -c "import json; q = json.load(open('q.json')); assert q['tetrahedra'] == 48"; then ok; else bad "quality --json"; fi
if "$vmo" quality out.mesh > q.txt 2> err.txt && grep -q "min dihedral angle" q.txt; then ok; else bad "quality"; fi

# ---- bad input: message names file and line, exit 1, no output written
expect_fail "missing file" 1 "nothing.mesh: cannot open" "$vmo" optimize nothing.mesh -o o.mesh
sed '7s/.*/1 0 abc 0/' cube.mesh > malformed.mesh
expect_fail "malformed number" 1 "malformed.mesh:7: expected a number" "$vmo" optimize malformed.mesh -o o.mesh
sed '7s/.*/1 0 +-1 0/' cube.mesh > signs.mesh
expect_fail "two signs" 1 "signs.mesh:7: expected a number" "$vmo" optimize signs.mesh -o o.mesh
head -n 20 cube.mesh > truncated.mesh
expect_fail "truncated file" 1 "truncated.mesh:5: 27 vertices announced, but the rest of the file (126 characters) holds at most 15" "$vmo" optimize truncated.mesh -o o.mesh
line=$(grep -n "^Tetrahedra" cube.mesh | cut -d: -f1)
sed "$((line + 3))s/^[0-9]*/99/" cube.mesh > range.mesh
expect_fail "index out of range" 1 "range.mesh:$((line + 3)): in Tetrahedra record 2 of 48 refers to vertex 99; vertices are numbered 1..27" "$vmo" optimize range.mesh -o o.mesh
sed '8s/.*/nan 0 0 0/' cube.mesh > nonfinite.mesh
expect_fail "non-finite coordinate" 1 "nonfinite.mesh:8: vertex 3 has a non-finite coordinate" "$vmo" optimize nonfinite.mesh -o o.mesh
sed '9s/.*/inf 1 0 0/' cube.mesh > infinite.mesh
expect_fail "infinite coordinate" 1 "infinite.mesh:9: vertex 4 has a non-finite coordinate" "$vmo" optimize infinite.mesh -o o.mesh
# swap two vertices of the first tetrahedron: inverted
awk -v l=$((line + 2)) 'NR == l { t = $1; $1 = $2; $2 = t } { print }' cube.mesh > inverted.mesh
expect_fail "inverted tetrahedron" 1 "inverted.mesh:$((line + 2)): tetrahedron 1 is inverted" "$vmo" optimize inverted.mesh -o o.mesh
# make the first tetrahedron flat: move its fourth vertex into the plane of the first three
python3 - <<'PY'
lines = open("cube.mesh").read().split("\n")
iv = lines.index("Vertices"); it = lines.index("Tetrahedra")
t = list(map(int, lines[it + 2].split()[:4]))
p = [list(map(float, lines[iv + 1 + v].split()[:3])) for v in t]
q = [p[0][c] + (p[1][c] - p[0][c]) + (p[2][c] - p[0][c]) for c in range(3)]
ref = lines[iv + 1 + t[3]].split()[3]
lines[iv + 1 + t[3]] = "%r %r %r %s" % (q[0], q[1], q[2], ref)
open("flat.mesh", "w").write("\n".join(lines))
PY
expect_fail "flat tetrahedron" 1 "flat.mesh:$((line + 2)): tetrahedron 1 is flat" "$vmo" optimize flat.mesh -o o.mesh
# the first tetrahedron given twice
awk -v l=$((line + 1)) -v t=$((line + 2)) 'NR == l { $1 = $1 + 1 } NR == t { first = $0 } /^End/ { print first } { print }' cube.mesh > repeated.mesh
expect_fail "repeated tetrahedron" 1 "repeated.mesh:$((line + 50)): tetrahedra 1 (line $((line + 2))) and 49 (line $((line + 50))) have the same vertices" "$vmo" optimize repeated.mesh -o o.mesh
# a new vertex and a tetrahedron on a face of the mesh: on a boundary face,
# beside the tetrahedron there (they overlap); on an inner face, a third
# tetrahedron on it
python3 - <<'PY'
lines = open("cube.mesh").read().split("\n")
iv = lines.index("Vertices"); it = lines.index("Tetrahedra")
nv = int(lines[iv + 1]); nt = int(lines[it + 1])
pts = [list(map(float, lines[iv + 2 + i].split()[:3])) for i in range(nv)]
tets = [list(map(int, lines[it + 2 + i].split()[:4])) for i in range(nt)]
def det(a, b, c, d):
    u = [b[t] - a[t] for t in range(3)]; v = [c[t] - a[t] for t in range(3)]; w = [d[t] - a[t] for t in range(3)]
    return u[0]*(v[1]*w[2]-v[2]*w[1]) - u[1]*(v[0]*w[2]-v[2]*w[0]) + u[2]*(v[0]*w[1]-v[1]*w[0])
count = {}
for t in tets:
    for k in range(4):
        f = tuple(sorted(t[:k] + t[k + 1:])); count[f] = count.get(f, 0) + 1
def with_tet(face, point, name):
    out = list(lines)
    out[iv + 1] = str(nv + 1)
    out.insert(iv + 2 + nv, "%r %r %r 0" % tuple(point))
    t = list(face) + [nv + 1]
    if det(*[(pts + [point])[v - 1] for v in t]) < 0: t[0], t[1] = t[1], t[0]
    j = out.index("Tetrahedra")
    out[j + 1] = str(nt + 1)
    out.insert(j + 2 + nt, "%d %d %d %d 3" % tuple(t))
    open(name, "w").write("\n".join(out))
# a boundary face of the first tetrahedron, and a point just inside it, towards that tetrahedron's fourth vertex
t = tets[0]
k = next(k for k in range(4) if count[tuple(sorted(t[:k] + t[k + 1:]))] == 1)
face = t[:k] + t[k + 1:]
c = [sum(pts[v - 1][i] for v in face) / 3 for i in range(3)]
with_tet(face, [c[i] + 0.1 * (pts[t[k] - 1][i] - c[i]) for i in range(3)], "overlap.mesh")
inner = next(f for f, n in count.items() if n == 2)
with_tet(inner, [5.0, 5.5, 6.0], "three.mesh")
PY
expect_fail "overlapping tetrahedra" 1 "overlap: both lie on the same side of their face" "$vmo" optimize overlap.mesh -o o.mesh
expect_fail "face of three tetrahedra" 1 "is shared by 3 tetrahedra" "$vmo" optimize three.mesh -o o.mesh
printf 'MeshVersionFormatted 2\nDimension 2\nVertices\n0\nEnd\n' > dim2.mesh
expect_fail "dimension 2" 1 "dim2.mesh:2: dimension 2 is not supported" "$vmo" optimize dim2.mesh -o o.mesh
printf 'MeshVersionFormatted 2\nDimension 3\nVertices\n1\n0 0 0 0\nEnd\n' > notets.mesh
# libMeshb's binary format starts with the integer 1 and its version.
printf '\1\0\0\0\2\0\0\0\3\0\0\0\3\0\0\0' > binary.meshb
expect_fail "binary MEDIT input" 1 "binary.meshb: a binary MEDIT file (.meshb); only ASCII MEDIT files (.mesh) are read" "$vmo" optimize binary.meshb -o o.mesh
printf 'MeshVersionFormatted 1\nDimension 3\nVert\0ices\n' > nul.mesh
expect_fail "NUL byte" 1 "nul.mesh: not a text file (a NUL byte at offset 39)" "$vmo" quality nul.mesh
expect_fail "no tetrahedra" 1 "notets.mesh: the mesh has no tetrahedra" "$vmo" optimize notets.mesh -o o.mesh
[ -e o.mesh ] && bad "a failed run left o.mesh" || ok
ls ./*.tmp.* > /dev/null 2>&1 && bad "a temporary file was left behind" || ok

# --time-limit covers the set-up: a limit gone before the iterations begin
# leaves the mesh as it is, and the summary and the report say so.
if "$vmo" optimize cube.mesh -o cut.mesh --time-limit 1e-9 --report cut.json > out.txt 2> err.txt &&
   grep -q "time limit reached in the set-up, no vertex moved (TIME_LIMIT_REACHED)" out.txt &&
   python3 -c "import json; r = json.load(open('cut.json')); assert r['time_limit_in_set_up'] is True and r['history'] == []"
then ok; else bad "--time-limit in the set-up: $(cat out.txt err.txt)"; fi
# Zero iterations leave the mesh as it is (the end's polish of the worst
# elements once ran anyway).
if "$vmo" optimize cube.mesh -o zero.mesh --iterations 0 > out.txt 2> err.txt; then ok; else bad "--iterations 0: $(cat err.txt)"; fi
python3 - <<'PY' && ok || bad "--iterations 0 moved vertices"
def coords(path):
    t = [w for l in open(path) for w in l.split('#')[0].split()]
    iv = t.index("Vertices")
    return [[float(x) for x in t[iv + 2 + 4 * i: iv + 5 + 4 * i]] for i in range(int(t[iv + 1]))]
assert coords("cube.mesh") == coords("zero.mesh")
PY

# A mixed mesh: the vertices of its other elements (here a hexahedron
# holding the jittered centre) stay, said on stderr; the section is kept.
sed 's/^End$/Hexahedra\n1\n14 1 2 3 4 5 6 9 5\nEnd/' cube.mesh > mixed.mesh
if "$vmo" optimize mixed.mesh -o mixed-out.mesh > out.txt 2> err.txt &&
   grep -qF "mixed.mesh: the 8 vertices of its Hexahedra stay" err.txt; then ok
else bad "mixed mesh: $(cat err.txt)"; fi
python3 - <<'PY' && ok || bad "mixed mesh: a hexahedron's vertex moved, or the section was lost"
def read(path):
    t = [w for l in open(path) for w in l.split('#')[0].split()]
    iv = t.index("Vertices")
    return t, [[float(x) for x in t[iv + 2 + 4 * i: iv + 5 + 4 * i]] for i in range(int(t[iv + 1]))]
a, va = read("mixed.mesh")
b, vb = read("out.mesh")  # the plain cube's run: its centre moved
c, vc = read("mixed-out.mesh")
assert va[13] != vb[13]
assert all(va[v - 1] == vc[v - 1] for v in (14, 1, 2, 3, 4, 5, 6, 9))
ih = c.index("Hexahedra")
assert c[ih + 1: ih + 11] == "1 14 1 2 3 4 5 6 9 5".split()
PY
sed 's/^End$/Hexahedra\n2\n14 1 2 3 4 5 6 9 5\nEnd/' cube.mesh > mixed-short.mesh
expect_fail "mixed mesh, short Hexahedra" 1 "mixed-short.mesh: section Hexahedra: expected 2 records of 8 vertex indices and a reference" "$vmo" optimize mixed-short.mesh -o o.mesh

# ---- bad command lines: exit 2
expect_fail "unknown option" 2 "unknown option '--frobnicate'" "$vmo" optimize cube.mesh -o o.mesh --frobnicate
expect_fail "missing output" 2 "missing -o OUT" "$vmo" optimize cube.mesh
expect_fail "output overwrites input" 2 "would overwrite the input" "$vmo" optimize cube.mesh -o cube.mesh
expect_fail "output overwrites input (other path)" 2 "would overwrite the input" "$vmo" optimize cube.mesh -o ./cube.mesh
expect_fail "bad mu" 2 "--mu must lie in [0, 1]" "$vmo" optimize cube.mesh -o o.mesh --mu 2
expect_fail "bad iterations" 2 "option --iterations expects a non-negative integer, got 'x'" "$vmo" optimize cube.mesh -o o.mesh --iterations x
expect_fail "missing value" 2 "option --report needs a value" "$vmo" optimize cube.mesh -o o.mesh --report
expect_fail "unknown command" 2 "unknown command 'smooth'" "$vmo" smooth cube.mesh
# Tetrahedral meshes are written as ASCII MEDIT: a name promising another
# format is refused before any work, and nothing is written.
expect_fail "tetrahedral output named .off" 2 "'o.off': tetrahedral meshes are written as ASCII MEDIT files" "$vmo" optimize cube.mesh -o o.off
expect_fail "binary MEDIT output" 2 "'o.meshb': binary MEDIT files (.meshb) are not written" "$vmo" optimize cube.mesh -o o.meshb
[ ! -e o.off ] && [ ! -e o.meshb ] && ok || bad "a refused output name was written"
cmp -s cube.mesh cube.orig && ok || bad "the input was modified by a failed run"

# ---- meshing from a surface
if [ -n "$data" ] && [ -f "$data/meshes/hand.off" ]; then
  if "$vmo" mesh "$data/meshes/hand.off" -o hand.mesh --size 0.1 > out.txt 2> err.txt && "$vmo" quality hand.mesh > /dev/null; then ok; else bad "mesh: $(cat err.txt)"; fi
  if "$vmo" mesh "$data/meshes/hand.off" -o hand-tetgen.mesh --size 0.1 --tetgen > out.txt 2> err.txt && "$vmo" quality hand-tetgen.mesh > /dev/null; then ok; else bad "mesh --tetgen: $(cat err.txt)"; fi
  # Two overlapping cubes in one closed surface: TetGen would throw, then
  # crash while freeing its memory; vmo mesh refuses the surface first.
  python3 - <<'PY'
cube = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
with open("crossing.off", "w") as f:
    f.write("OFF\n16 24 0\n")
    for shift in (0, 0.5):
        for p in cube: f.write("%g %g %g\n" % tuple(c + shift for c in p))
    for base in (0, 8):
        for a, b, c, d in quads: f.write("3 %d %d %d\n3 %d %d %d\n" % (a + base, b + base, c + base, a + base, c + base, d + base))
PY
  expect_fail "mesh --tetgen, self-intersecting surface" 1 "crossing.off: the surface intersects itself" "$vmo" mesh crossing.off -o crossing.mesh --tetgen
  [ ! -e crossing.mesh ] && ok || bad "mesh --tetgen wrote an output for a self-intersecting surface"
  # A degenerate triangle (its vertices collinear) in a closed surface.
  printf 'OFF\n5 6 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0.5 0 0\n3 0 2 4\n3 4 2 1\n3 0 1 3\n3 1 0 4\n3 0 3 2\n3 1 2 3\n' > degenerate.off
  expect_fail "mesh --tetgen, degenerate triangle" 1 "degenerate.off: the surface has 1 degenerate triangle (collinear vertices)" "$vmo" mesh degenerate.off -o degenerate.mesh --tetgen
  # A size far too small for the surface (a unit cube at 1e-4: about 5e12
  # tetrahedra) is refused at once instead of filling the memory.
  printf 'OFF\n8 12 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n3 0 2 3\n3 0 3 1\n3 4 5 7\n3 4 7 6\n3 0 1 5\n3 0 5 4\n3 2 6 7\n3 2 7 3\n3 0 4 6\n3 0 6 2\n3 1 3 7\n3 1 7 5\n' > unit-cube.off
  expect_fail "mesh, size far too small" 2 "--size 0.0001 would make about 4800 billion tetrahedra" "$vmo" mesh unit-cube.off -o tiny.mesh --size 1e-4
  [ ! -e tiny.mesh ] && ok || bad "mesh with a hopeless size wrote an output"
  if "$vmo" mesh unit-cube.off -o unit-cube.mesh --size 0.2 > out.txt 2> err.txt && "$vmo" quality unit-cube.mesh > /dev/null; then ok
  else bad "mesh of the unit cube: $(cat err.txt)"; fi
  # TetGen refines a surface much coarser than the size (kept, the cube's
  # 12 triangles left no room for points inside: 6 tetrahedra).
  if "$vmo" mesh unit-cube.off -o unit-cube-tetgen.mesh --size 0.2 --tetgen > out.txt 2> err.txt &&
     grep -qF "TetGen refines its triangles" err.txt &&
     [ "$(awk '/^Tetrahedra/ { getline; print; exit }' unit-cube-tetgen.mesh)" -gt 500 ]; then ok
  else bad "mesh --tetgen of the coarse unit cube: $(cat out.txt err.txt)"; fi
  # Mesh_3 meshes a self-intersecting surface, with a warning.
  if "$vmo" mesh crossing.off -o crossing.mesh --size 0.2 > out.txt 2> err.txt &&
     grep -qF "warning: crossing.off: the surface intersects itself" err.txt; then ok
  else bad "mesh of a self-intersecting surface: no warning or failed: $(cat err.txt)"; fi
  if "$vmo" optimize hand.mesh -o hand-opt.mesh > /dev/null 2> err.txt; then ok; else bad "optimize hand: $(cat err.txt)"; fi
  # The demo's mesh (about 10K tetrahedra): the same output on 1 and 2
  # threads, with projection, the volume budget and polishing's joint and
  # random pair moves (which this mesh exercises) in play.
  if "$vmo" mesh "$data/meshes/hand.off" -o hand-default.mesh > out.txt 2> err.txt &&
     "$vmo" optimize hand-default.mesh -o hand-1.mesh --threads 1 > /dev/null 2>> err.txt &&
     "$vmo" optimize hand-default.mesh -o hand-2.mesh --threads 2 > /dev/null 2>> err.txt; then
    if cmp -s hand-1.mesh hand-2.mesh; then ok; else bad "optimize hand: 1 and 2 threads differ"; fi
  else bad "optimize hand on 1 and 2 threads: $(cat err.txt)"; fi
  # --remove-caps 170 on the demo's mesh: flat boundary caps leave it, its
  # Triangles stay the faces of one tetrahedron, oriented per face as in
  # the input, every vertex where the default run puts it on the input, and
  # the worst angles beat the default run's.
  if "$vmo" optimize hand-default.mesh -o hand-caps.mesh --remove-caps 170 --report hand-caps.json > caps.txt 2> err.txt &&
     "$vmo" optimize hand-default.mesh -o hand-d.mesh --report hand-default.json > /dev/null 2>> err.txt &&
     grep -q "boundary caps removed" caps.txt; then
    python3 - <<'PY' && ok || bad "--remove-caps: see above"
import json
def read(path):
    t = [w for l in open(path) for w in l.split('#')[0].split()]
    def section(name, width):
        i = t.index(name); n = int(t[i + 1])
        return [[float(x) for x in t[i + 2 + width * k: i + 2 + width * (k + 1)]] for k in range(n)]
    return section("Vertices", 4), section("Triangles", 4), section("Tetrahedra", 5)
V, F0, T0 = read("hand-default.mesh")
W, F, T = read("hand-caps.mesh")
r = json.load(open("hand-caps.json")); d = json.load(open("hand-default.json"))
assert r["removed_caps"] > 0 and len(T0) - len(T) == r["removed_caps"], (r["removed_caps"], len(T0), len(T))
count = {}
for t in T:
    v = [int(x) - 1 for x in t[:4]]
    for k in range(4):
        f = tuple(sorted(v[:k] + v[k + 1:])); count[f] = count.get(f, 0) + 1
boundary = {f for f, c in count.items() if c == 1}
tri = {tuple(sorted(int(x) - 1 for x in f[:3])) for f in F}
count0 = {}
for t in T0:
    v = [int(x) - 1 for x in t[:4]]
    for k in range(4):
        f = tuple(sorted(v[:k] + v[k + 1:])); count0[f] = count0.get(f, 0) + 1
stray = {tuple(sorted(int(x) - 1 for x in f[:3])) for f in F0} - {f for f, c in count0.items() if c == 1}
assert tri == boundary | stray and len(tri) == len(F), "Triangles differ from the boundary faces"
# Faces kept keep their orientation.
old = {tuple(sorted(int(x) - 1 for x in f[:3])): tuple(int(x) - 1 for x in f[:3]) for f in F0}
cyc = lambda f: min([f[i:] + f[:i] for i in range(3)])
for f in F:
    g = tuple(int(x) - 1 for x in f[:3]); k = tuple(sorted(g))
    assert k not in old or cyc(old[k]) == cyc(g), "a kept triangle was turned over"
assert r["after"]["inverted_or_flat"] == 0
assert r["max_distance_to_input_boundary_relative"] <= 1e-6 and r["max_relative_volume_change"] < 1e-3
a, b = r["after"], d["after"]
print("hand --remove-caps 170: %d caps removed, %.2f / %.2f (default %.2f / %.2f)" % (r["removed_caps"],
      a["min_dihedral_angle"], a["max_dihedral_angle"], b["min_dihedral_angle"], b["max_dihedral_angle"]))
assert a["max_dihedral_angle"] < b["max_dihedral_angle"] and a["min_dihedral_angle"] >= b["min_dihedral_angle"]
PY
  else bad "--remove-caps on the demo's mesh: $(cat caps.txt err.txt)"; fi
  expect_fail "--remove-caps with --fixed-boundary" 2 "--remove-caps works with the sliding boundary" "$vmo" optimize hand-default.mesh -o x.mesh --remove-caps 170 --fixed-boundary
  expect_fail "--remove-caps out of range" 2 "--remove-caps expects an angle in (0, 180) degrees" "$vmo" optimize hand-default.mesh -o x.mesh --remove-caps 180
  # A mesh with features: Edges and Corners come out of vmo mesh --features
  # and steer vmo optimize (corners stay, curve vertices slide along curves).
  if "$vmo" mesh "$data/meshes/fandisk.off" -o fandisk.mesh --features > out.txt 2> err.txt &&
     "$vmo" optimize fandisk.mesh -o fandisk-opt.mesh --report fandisk.json > /dev/null 2>> err.txt; then ok; else bad "fandisk with features: $(cat err.txt)"; fi
  python3 - <<'PY' && ok || bad "fandisk: features not kept"
import json
def read(path):
    t = [w for l in open(path) for w in l.split('#')[0].split()]
    iv = t.index("Vertices"); n = int(t[iv + 1])
    v = [t[iv + 2 + 4 * i: iv + 5 + 4 * i] for i in range(n)]
    ic = t.index("Corners"); corners = [int(x) - 1 for x in t[ic + 2: ic + 2 + int(t[ic + 1])]]
    return v, corners
a, corners = read("fandisk.mesh")
b, _ = read("fandisk-opt.mesh")
assert corners and all(a[c] == b[c] for c in corners)
r = json.load(open("fandisk.json"))
assert r["vertices"]["curve"] > 100, r["vertices"]
assert r["max_distance_to_input_boundary_relative"] <= 1e-6
assert r["max_relative_volume_change"] < 1e-3
assert r["after"]["min_dihedral_angle"] >= r["before"]["min_dihedral_angle"]
assert r["after"]["inverted_or_flat"] == 0
PY
  # Planar faces whose mesh holds flat caps (pinion_small with features: 57
  # caps under 1 degree in its flat patches, which sliding cannot open):
  # polishing must not sacrifice their neighbours to them, so the tetrahedra
  # under 10 degrees must not grow in number (they did: 680 -> 877).
  if [ -f "$data/meshes/pinion_small.off" ] &&
     "$vmo" mesh "$data/meshes/pinion_small.off" -o pinion.mesh --features > out.txt 2> err.txt &&
     "$vmo" optimize pinion.mesh -o pinion-opt.mesh --report pinion.json > /dev/null 2>> err.txt; then
    python3 -c '
import json, sys
r = json.load(open("pinion.json")); b, a = r["before"], r["after"]
print("pinion_small with features: under 10 degrees %d -> %d" % (b["tetrahedra_min_dihedral_below_10"], a["tetrahedra_min_dihedral_below_10"]))
sys.exit(0 if a["tetrahedra_min_dihedral_below_10"] <= b["tetrahedra_min_dihedral_below_10"] and a["inverted_or_flat"] == 0 else 1)' && ok || bad "pinion_small with features: more tetrahedra under 10 degrees"
  else bad "pinion_small with features: $(cat err.txt)"; fi
  # The volume bound on a convex mesh, where sliding only loses volume, over
  # many iterations (polishing's compass search once recorded the volume
  # change of its last trial instead of the move it made: 0.121% here).
  python3 - <<'PY'
import math
t = (1 + 5 ** 0.5) / 2
V = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
F = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
     (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
unit = lambda p: tuple(c / math.sqrt(sum(x * x for x in p)) for c in p)
V = [unit(v) for v in V]
for level in range(3):  # an icosphere of 1280 triangles
    mid, G = {}, []
    def m(a, b):
        k = (min(a, b), max(a, b))
        if k not in mid:
            V.append(unit([(V[a][i] + V[b][i]) / 2 for i in range(3)]))
            mid[k] = len(V) - 1
        return mid[k]
    for a, b, c in F:
        ab, bc, ca = m(a, b), m(b, c), m(c, a)
        G += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
    F = G
with open("sphere.off", "w") as f:
    f.write("OFF\n%d %d 0\n" % (len(V), len(F)))
    f.writelines("%.17g %.17g %.17g\n" % v for v in V)
    f.writelines("3 %d %d %d\n" % tri for tri in F)
PY
  if "$vmo" mesh sphere.off -o sphere.mesh --size 0.15 > out.txt 2> err.txt &&
     "$vmo" optimize sphere.mesh -o sphere-opt.mesh --iterations 30 --report sphere.json > /dev/null 2>> err.txt; then
    python3 -c "import json, sys; r = json.load(open('sphere.json')); sys.exit(0 if r['max_relative_volume_change'] <= 1e-3 else 1)" &&
      ok || bad "sphere, 30 iterations: volume change past the bound ($(python3 -c "import json; print(json.load(open('sphere.json'))['max_relative_volume_change'])"))"
  else bad "sphere: $(cat err.txt)"; fi
  printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' > open.off
  expect_fail "open surface" 1 "open.off: the surface is not closed" "$vmo" mesh open.off -o o.mesh
  expect_fail "missing surface" 1 "none.off: cannot read a surface mesh" "$vmo" mesh none.off -o o.mesh
  printf 'OFF\n3 1 0\n0 0 0\n1 0\n' > cut-closed.off
  expect_fail "truncated surface to mesh" 1 "cut-closed.off:4: cannot read a surface mesh: vertex 1 has 2 numbers" "$vmo" mesh cut-closed.off -o o.mesh
fi

# ---- triangle surfaces
python3 - <<'PY'
import random
random.seed(3)
n = 8
pts = []
for j in range(n + 1):
    for i in range(n + 1):
        dx = 0 if i in (0, n) else random.uniform(-0.35, 0.35)
        dy = 0 if j in (0, n) else random.uniform(-0.35, 0.35)
        pts.append(((i + dx) / n, (j + dy) / n, 0.0))
tris = []
for j in range(n):
    for i in range(n):
        a = j * (n + 1) + i; b = a + 1; c = a + n + 1; d = c + 1
        tris += [(a, b, d), (a, d, c)]
with open("grid.off", "w") as f:
    f.write("OFF\n%d %d 0\n" % (len(pts), len(tris)))
    for p in pts: f.write("%.17g %.17g %.17g\n" % p)
    for t in tris: f.write("3 %d %d %d\n" % t)
with open("grid.mesh", "w") as f:
    f.write("MeshVersionFormatted 2\nDimension 3\nVertices\n%d\n" % len(pts))
    for p in pts: f.write("%.17g %.17g %.17g 0\n" % p)
    f.write("Triangles\n%d\n" % len(tris))
    for k, t in enumerate(tris): f.write("%d %d %d %d\n" % (t[0] + 1, t[1] + 1, t[2] + 1, 1 if k < len(tris) // 2 else 2))
    f.write("End\n")
with open("quad.off", "w") as f:
    f.write("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n")
with open("fin.off", "w") as f: # three triangles on one edge
    f.write("OFF\n5 3 0\n0 0 0\n1 0 0\n0 1 0\n0 -1 0\n0 0 1\n3 0 1 2\n3 1 0 3\n3 0 1 4\n")
PY
cp grid.off grid.orig
if "$vmo" optimize grid.off -o grid-opt.off --report grid.json > out.txt 2> err.txt; then ok; else bad "optimize grid.off: $(cat err.txt)"; fi
cmp -s grid.off grid.orig && ok || bad "the surface input was modified"
expect_fail "--remove-caps on a surface" 2 "--remove-caps is for tetrahedral meshes; 'grid.off' is a triangle surface" "$vmo" optimize grid.off -o grid-caps.off --remove-caps 170
python3 - <<'PY' && ok || bad "grid.off: vertices, faces or border not kept"
import json
def read(path):
    w = open(path).read().split()
    assert w[0] == "OFF"
    nv, nf = int(w[1]), int(w[2])
    v = [tuple(float(x) for x in w[4 + 3 * i: 7 + 3 * i]) for i in range(nv)]
    f = []; k = 4 + 3 * nv
    for _ in range(nf):
        c = int(w[k]); f.append(tuple(int(x) for x in w[k + 1: k + 1 + c])); k += 1 + c
    return v, f
a, fa = read("grid.orig"); b, fb = read("grid-opt.off")
assert fa == fb and len(a) == len(b)
n = 8
for j in range(n + 1):
    for i in range(n + 1):
        p, q = a[j * (n + 1) + i], b[j * (n + 1) + i]
        assert abs(q[2]) < 1e-12
        if i in (0, n): assert abs(p[0] - q[0]) < 1e-12
        if j in (0, n): assert abs(p[1] - q[1]) < 1e-12
r = json.load(open("grid.json"))
assert r["element"] == "triangle" and r["flipped_triangles"] == 0
assert r["after"]["min_angle"] > r["before"]["min_angle"] + 5, (r["before"]["min_angle"], r["after"]["min_angle"])
assert r["vertices"]["fixed"] == 4
PY
if "$vmo" optimize grid.off -o grid-opt.obj > /dev/null 2> err.txt && "$vmo" quality grid-opt.obj > q.txt 2>> err.txt &&
   grep -q "min angle" q.txt; then ok; else bad "OFF -> OBJ, quality of OBJ: $(cat err.txt)"; fi
if "$vmo" optimize grid.off -o grid-opt.ply > /dev/null 2> err.txt && "$vmo" quality grid-opt.ply --json | grep -q '"triangles": 128'; then ok; else bad "OFF -> PLY: $(cat err.txt)"; fi
if "$vmo" optimize grid.mesh -o grid-opt.mesh --fixed-boundary > /dev/null 2> err.txt; then ok; else bad "MEDIT surface: $(cat err.txt)"; fi
python3 - <<'PY' && ok || bad "MEDIT surface: references or border not kept"
def read(path):
    t = [w for l in open(path) for w in l.split('#')[0].split()]
    iv = t.index("Vertices"); n = int(t[iv + 1])
    v = [tuple(float(x) for x in t[iv + 2 + 4 * i: iv + 5 + 4 * i]) for i in range(n)]
    it = t.index("Triangles"); m = int(t[it + 1])
    tri = [tuple(t[it + 2 + 4 * i: it + 6 + 4 * i]) for i in range(m)]
    return v, tri
a, ta = read("grid.mesh"); b, tb = read("grid-opt.mesh")
assert ta == tb
n = 8
moved = False
for j in range(n + 1):
    for i in range(n + 1):
        p, q = a[j * (n + 1) + i], b[j * (n + 1) + i]
        if i in (0, n) or j in (0, n): assert p == q
        else: moved = moved or p != q
assert moved
PY
expect_fail "quad face" 1 "quad.off:7: face 0 has 4 vertices" "$vmo" optimize quad.off -o o.off
expect_fail "non-manifold surface" 1 "is shared by 3 triangles" "$vmo" optimize fin.off -o o.off
# A face turned the wrong way: the file and the line of the first face named.
printf 'OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 2 1 3\n3 0 3 2\n' > flip.off
expect_fail "inconsistent orientation (OFF)" 1 "flip.off:7: triangles 0 and 2 traverse edge (1, 2) in the same direction" "$vmo" optimize flip.off -o o.off
printf 'MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\nTriangles\n4\n1 3 2 1\n1 2 4 1\n3 2 4 1\n1 4 3 1\nEnd\n' > flip.mesh
expect_fail "inconsistent orientation (MEDIT, numbered from 1)" 1 "flip.mesh:11: triangles 1 and 3 traverse edge (2, 3) in the same direction" "$vmo" optimize flip.mesh -o o.mesh
printf 'OFF\n3 1 0\n0 0 0\n1 0\n' > cut.off
expect_fail "truncated OFF" 1 "cut.off:4: vertex 1 has 2 numbers" "$vmo" optimize cut.off -o o.off
# Text surfaces: the line of the problem (a strict scan of our own; CGAL's readers only fail).
printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n' > index.off
expect_fail "OFF index out of range" 1 "index.off:6: face 0 refers to vertex 7 but there are 3 vertices" "$vmo" optimize index.off -o o.off
printf 'OFF\n# two faces announced\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' > short.off
expect_fail "OFF with a face missing" 1 "short.off:7: the file ends after 1 of 2 faces" "$vmo" optimize short.off -o o.off
printf 'OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n' > word.off
expect_fail "OFF coordinate not a number" 1 "word.off:4: vertex 1: 'zero' is not a number" "$vmo" optimize word.off -o o.off
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n' > index.obj
expect_fail "OBJ index out of range" 1 "index.obj:4: face 0" "$vmo" optimize index.obj -o o.obj
expect_fail "missing OFF" 1 "none.off: cannot open" "$vmo" optimize none.off -o o.off
expect_fail "surface output overwrites input" 2 "would overwrite the input" "$vmo" optimize grid.off -o grid.off
[ -e o.off ] && bad "a failed surface run left o.off" || ok
if [ -n "$data" ] && [ -f "$data/meshes/fandisk.off" ]; then
  if "$vmo" optimize "$data/meshes/fandisk.off" -o fandisk-opt.off --report fandisk-surface.json > /dev/null 2> err.txt; then ok; else bad "fandisk.off: $(cat err.txt)"; fi
  python3 - <<'PY' && ok || bad "fandisk.off: surface result"
import json
r = json.load(open("fandisk-surface.json"))
assert r["flipped_triangles"] == 0 and r["after"]["degenerate"] == 0
assert r["after"]["min_angle"] > r["before"]["min_angle"]
assert r["max_distance_to_input_relative"] <= 1e-9
assert r["vertices"]["curve"] > 100, r["vertices"]
PY
fi

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
