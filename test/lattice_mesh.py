# SPDX-License-Identifier: GPL-3.0-or-later
"""The n x n x n cube lattice the command-line tests start from: points
(i, j, k) and six tetrahedra per cell (1-based vertex indices), each
positively oriented."""
import itertools


def index(n, i, j, k):
    return (i * (n + 1) + j) * (n + 1) + k + 1


def det(a, b, c, d):
    u = [b[t] - a[t] for t in range(3)]
    v = [c[t] - a[t] for t in range(3)]
    w = [d[t] - a[t] for t in range(3)]
    return u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])


def cube_lattice(n):
    pts = [(i, j, k) for i in range(n + 1) for j in range(n + 1) for k in range(n + 1)]
    tets = []
    for i, j, k in itertools.product(range(n), repeat=3):
        for path in itertools.permutations(range(3)):
            c = [i, j, k]
            t = [index(n, *c)]
            for s in path:
                c[s] += 1
                t.append(index(n, *c))
            if det(*[pts[v - 1] for v in t]) < 0:
                t[2], t[3] = t[3], t[2]
            tets.append(t)
    return pts, tets
