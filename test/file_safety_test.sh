#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# What vmo promises about files, tried as a careless user and an attacker
# would: repeated sections are kept, tiny files cannot make it allocate
# gigabytes or crash, outputs never replace devices, directories or inputs,
# and an interrupted run leaves no temporary file.
# usage: file_safety_test.sh VMO WORKDIR
set -u
export PYTHONPATH="$(cd "$(dirname "$0")" && pwd)${PYTHONPATH:+:$PYTHONPATH}"
vmo=$1
work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
passed=0
failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAILED: $*"; }

# Runs a command under a 2 GB memory limit and 60 s; expects exit CODE and
# TEXT on stderr. Under AddressSanitizer (ASAN_OPTIONS set), which reserves
# terabytes of address space, the limit is the sanitizer's own.
sanitized=${ASAN_OPTIONS:+yes}
limited() {
  if [ -n "$sanitized" ]; then
    ASAN_OPTIONS="$ASAN_OPTIONS:hard_rss_limit_mb=2000:max_allocation_size_mb=2000" timeout 60 "$@"
  else
    (ulimit -v 2000000; timeout 60 "$@")
  fi
}
expect() { # name, code, text, command...
  local name=$1 code=$2 text=$3
  shift 3
  limited "$@" > out.txt 2> err.txt
  local rc=$?
  if [ "$rc" -ne "$code" ]; then bad "$name: exit $rc, expected $code ($(head -c 300 err.txt))"; return; fi
  if [ -n "$text" ] && ! grep -qF -- "$text" err.txt; then bad "$name: message lacks '$text': $(head -c 300 err.txt)"; return; fi
  ok
}
no_temporary_files() { # name
  if ls ./*.tmp.* > /dev/null 2>&1; then bad "$1: temporary files left: $(ls ./*.tmp.*)"; rm -f ./*.tmp.*; else ok; fi
}

# A 2x2x2 lattice with a jittered centre: 27 vertices, 48 tetrahedra; its
# tetrahedra are written in two sections (25 and 23), its boundary triangles
# in two, its corners in two.
python3 - <<'PY'
from lattice_mesh import cube_lattice, index
n = 2
idx = lambda i, j, k: index(n, i, j, k)
pts, tets = cube_lattice(n)
pts[idx(1, 1, 1) - 1] = (1.3, 0.8, 1.2)
def write(name, tet_sections, tri_sections, corner_sections):
    with open(name, "w") as f:
        f.write("MeshVersionFormatted 2\nDimension 3\nVertices\n%d\n" % len(pts))
        for p in pts:
            f.write("%g %g %g 0\n" % p)
        for s in corner_sections:
            f.write("Corners\n%d\n%s\n" % (len(s), "\n".join(map(str, s))))
        for s in tri_sections:
            f.write("Triangles\n%d\n%s\n" % (len(s), "\n".join("%d %d %d %d" % t for t in s)))
        for s in tet_sections:
            f.write("Tetrahedra\n%d\n%s\n" % (len(s), "\n".join("%d %d %d %d 3" % tuple(t) for t in s)))
        f.write("End\n")
tris = [(1, 2, 4, 11), (1, 3, 4, 12), (19, 20, 22, 13)]
write("split.mesh", [tets[:25], tets[25:]], [tris[:2], tris[2:]], [[1], [27]])
write("whole.mesh", [tets], [tris], [[1, 27]])
PY

# ---- 1. a repeated section is appended in order, and written as read
cp split.mesh split.orig
expect "split sections: quality" 0 "" "$vmo" quality split.mesh
grep -q "^tetrahedra *48$" out.txt && ok || bad "split sections: quality counts $(grep tetrahedra out.txt)"
expect "split sections: optimize" 0 "" "$vmo" optimize split.mesh -o split-out.mesh
expect "whole sections: optimize" 0 "" "$vmo" optimize whole.mesh -o whole-out.mesh
cmp -s split.mesh split.orig && ok || bad "split sections: the input changed"
# The same mesh in one section or in two gives the same output file.
cmp -s split-out.mesh whole-out.mesh && ok || bad "split sections: output differs from the one-section mesh's"
python3 - <<'PY' && ok || bad "split sections: output does not hold the 48 tetrahedra, 3 triangles and 2 corners once each"
tokens = [t for l in open("split-out.mesh") for t in l.split('#')[0].split()]
def section(name):
    i = tokens.index(name)
    assert tokens.count(name) == 1, name
    return int(tokens[i + 1])
assert section("Tetrahedra") == 48 and section("Triangles") == 3 and section("Corners") == 2
PY
printf 'MeshVersionFormatted 1\nDimension 3\nVertices\n1\n0 0 0 0\nVertices\n1\n1 1 1 0\nEnd\n' > two-vertices.mesh
expect "second Vertices section" 1 "two-vertices.mesh:6: second Vertices section" "$vmo" quality two-vertices.mesh

# ---- 2. a PLY property before any element (crashed CGAL 5.5's reader), and other broken headers
printf 'ply\nformat ascii 1.0\nproperty float x\nend_header\n' > a.ply
expect "PLY property before element" 1 "a.ply:3: a property before any element" "$vmo" quality a.ply
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty list uchar float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n1 0 0 0\n' > list-x.ply
expect "PLY list coordinate" 1 "list-x.ply:3: vertex property x is a list" "$vmo" quality list-x.ply
printf 'ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n' > list-long.ply
python3 -c "
import struct
d = b''.join(struct.pack('<3f', *p) for p in [(0,0,0),(1,0,0),(0,1,0)]) + struct.pack('<I', 4000000000)
open('list-long.ply', 'ab').write(d)"
expect "PLY list longer than the file" 1 "list-long.ply: element face record 0 of 1: a list of 4000000000 entries runs past the end of the file" "$vmo" quality list-long.ply
printf 'solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid x\n' > two.stl
expect "STL facet of two vertices" 1 "two.stl:7: a facet with 2 vertices" "$vmo" quality two.stl
head -c 100 /dev/zero > short.stl
printf '\377\377\377\177' | dd of=short.stl bs=1 seek=80 conv=notrunc 2> /dev/null
expect "binary STL shorter than its count" 1 "short.stl: a binary STL file announcing 2147483647 triangles" "$vmo" quality short.stl

# ---- 3. counts larger than the file can hold are refused before anything is allocated
printf 'MeshVersionFormatted 1\nDimension 3\nVertices\n1000000000\n' > huge-vertices.mesh
expect "MEDIT Vertices count" 1 "huge-vertices.mesh:4: 1000000000 vertices announced, but the rest of the file (0 characters) holds at most 0" "$vmo" quality huge-vertices.mesh
printf 'MeshVersionFormatted 1\nDimension 3\nVertices\n1\n0 0 0 0\nTriangles\n100000000\n1 1 1 0\n' > huge-triangles.mesh
expect "MEDIT Triangles count" 1 "huge-triangles.mesh:7: 100000000 Triangles announced" "$vmo" quality huge-triangles.mesh
printf 'MeshVersionFormatted 1\nDimension 3\nVertices\n1\n0 0 0 0\nCorners\n50000000000\n1\n' > huge-corners.mesh
expect "MEDIT Corners count" 1 "huge-corners.mesh:7: 50000000000 Corners announced" "$vmo" quality huge-corners.mesh
printf 'OFF\n1000000000 1 0\n0 0 0\n' > huge.off
expect "OFF count" 1 "huge.off:" "$vmo" quality huge.off
printf 'ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n' > huge.ply
expect "PLY count" 1 "huge.ply:8: 1000000000 vertex records announced (line 3)" "$vmo" quality huge.ply
printf 'ply\nformat binary_little_endian 1.0\nelement nothing 1000000000000\nend_header\n' > empty-element.ply
expect "PLY element without properties" 1 "empty-element.ply:3: element nothing has 1000000000000 records but no properties" "$vmo" quality empty-element.ply

# ---- 4. outputs that are not regular files
expect "directory output" 1 "is a directory" "$vmo" optimize whole.mesh -o .
mkdir -p sub
expect "directory output, tetrahedral" 1 "sub: is a directory" "$vmo" optimize whole.mesh -o sub
# A character device is written to, not replaced (as root a rename would
# replace it with a regular file): a null device of the test's own, so that
# a faulty vmo cannot replace the system's /dev/null.
if mknod null-device c 1 3 2> /dev/null; then
  expect "output to a character device" 0 "" "$vmo" optimize whole.mesh -o null-device --report null-device
  [ -c null-device ] && ok || bad "the character device was replaced by a regular file"
fi
# A pipe gets the mesh.
rm -f fifo.mesh && mkfifo fifo.mesh
timeout 60 cat fifo.mesh > from-fifo.mesh &
reader=$!
expect "output to a pipe" 0 "" "$vmo" optimize whole.mesh -o fifo.mesh
wait $reader
[ -p fifo.mesh ] && ok || bad "the pipe was replaced"
cmp -s from-fifo.mesh whole-out.mesh && ok || bad "the pipe did not carry the output"
# A symbolic link to a file: the target is replaced, the link stays.
printf 'old\n' > target.mesh && ln -sf target.mesh link.mesh
expect "output through a symbolic link" 0 "" "$vmo" optimize whole.mesh -o link.mesh
[ -L link.mesh ] && cmp -s target.mesh whole-out.mesh && ok || bad "the link was replaced, or its target not written"
ln -sf missing-target.mesh dangling.mesh
expect "dangling symbolic link" 1 "dangling.mesh: a symbolic link to a file that does not exist" "$vmo" optimize whole.mesh -o dangling.mesh
# An existing output keeps its permissions.
cp whole.mesh mode.mesh && chmod 640 mode.mesh
expect "existing output" 0 "" "$vmo" optimize whole.mesh -o mode.mesh
[ "$(stat -c %a mode.mesh)" = 640 ] && ok || bad "the output's permissions changed to $(stat -c %a mode.mesh)"
no_temporary_files "outputs"

# ---- 5. the input, the output and the report are different files under any spelling
cp whole.mesh in.mesh && cp in.mesh in.orig
expect "report equals output" 2 "the report 'out.mesh' and the output 'out.mesh' are the same file" \
  "$vmo" optimize in.mesh -o out.mesh --report out.mesh
expect "report equals output, other spelling" 2 "are the same file" "$vmo" optimize in.mesh -o out.mesh --report ./out.mesh
[ -e out.mesh ] && bad "a refused run wrote out.mesh" || ok
ln -sf in.mesh in-link.mesh
expect "output is the input through a link" 2 "would overwrite the input" "$vmo" optimize in.mesh -o in-link.mesh
ln -f in.mesh in-hard.mesh
expect "output is the input through a hard link" 2 "would overwrite the input" "$vmo" optimize in.mesh -o in-hard.mesh
expect "output is the input, other spelling" 2 "would overwrite the input" "$vmo" optimize in.mesh -o ./sub/../in.mesh
expect "report is the input" 2 "the report 'in-hard.mesh' would overwrite the input" "$vmo" optimize in.mesh -o o.mesh --report in-hard.mesh
cp in.mesh exists.mesh && ln -sf exists.mesh exists-link.mesh
expect "report is the output through a link" 2 "are the same file" "$vmo" optimize in.mesh -o exists.mesh --report exists-link.mesh
cmp -s in.mesh in.orig && cmp -s exists.mesh in.orig && ok || bad "a refused run changed a file"
expect "mesh: output is the input" 2 "would overwrite the input" "$vmo" mesh ./in.mesh -o in.mesh

# ---- 6. an interrupt while the output is written leaves no temporary file
# (a shim raises SIGINT or SIGTERM when vmo renames its finished temporary file)
cat > raise_on_rename.c <<'C'
#include <signal.h>
#include <stdlib.h>
int rename(const char* from, const char* to)
{
  (void)from; (void)to;
  raise(getenv("VMO_TEST_SIGNAL") && getenv("VMO_TEST_SIGNAL")[0] == 'T' ? SIGTERM : SIGINT);
  return -1;
}
C
preload=./raise_on_rename.so
# A sanitized program needs the sanitizer's runtime first among preloaded libraries.
[ -n "$sanitized" ] && preload="$(c++ -print-file-name=libasan.so) $preload"
if cc -shared -fPIC -o raise_on_rename.so raise_on_rename.c 2> cc.txt; then
  for sig in INT TERM; do
    (VMO_TEST_SIGNAL=$sig LD_PRELOAD="$preload" "$vmo" optimize whole.mesh -o interrupted.mesh; exit $?) > out.txt 2> err.txt
    rc=$?
    [ "$rc" -ge 128 ] && ok || bad "interrupt ($sig): exit $rc, expected death by signal"
    [ -e interrupted.mesh ] && bad "interrupt ($sig): output written" || ok
    no_temporary_files "interrupt ($sig)"
    (VMO_TEST_SIGNAL=$sig LD_PRELOAD="$preload" "$vmo" optimize whole.mesh -o interrupted.mesh --report r.json; exit $?) > out.txt 2> err.txt
    no_temporary_files "interrupt ($sig) with a report"
  done
else
  bad "cannot build the rename shim: $(cat cc.txt)"
fi

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
