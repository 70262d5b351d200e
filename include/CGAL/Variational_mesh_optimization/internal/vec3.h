// SPDX-License-Identifier: GPL-3.0-or-later
// Small fixed-size vector helpers used by the optimization kernel.
// The kernel works on plain double arrays, not on CGAL handles, so these
// helpers keep the hot loops free of kernel-object construction.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_VEC3_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_VEC3_H

#include <array>
#include <cmath>
#include <cstdint>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

using Vec3 = std::array<double, 3>;

inline Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 operator-(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 operator*(double s, const Vec3& a) { return {s * a[0], s * a[1], s * a[2]}; }
inline Vec3& operator+=(Vec3& a, const Vec3& b) { a[0] += b[0]; a[1] += b[1]; a[2] += b[2]; return a; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b)
{
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double squared_length(const Vec3& a) { return dot(a, a); }

// Where on triangle (a, b, c) the point closest to p lies.
enum class Triangle_region : std::uint8_t { INTERIOR, VERTEX_A, VERTEX_B, VERTEX_C, EDGE_AB, EDGE_BC, EDGE_CA, DEGENERATE };

// The point of triangle (a, b, c) closest to p, by the region it falls in
// (Ericson, Real-Time Collision Detection, 5.1.5); `region`, if given,
// receives that region.
inline Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                                      Triangle_region* region = nullptr)
{
  Triangle_region unused;
  Triangle_region& r = region ? *region : unused;
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  r = Triangle_region::VERTEX_A;
  if(d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  r = Triangle_region::VERTEX_B;
  if(d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  r = Triangle_region::EDGE_AB;
  if(vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  r = Triangle_region::VERTEX_C;
  if(d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  r = Triangle_region::EDGE_CA;
  if(vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  r = Triangle_region::EDGE_BC;
  if(va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = va + vb + vc;
  if(!(denom > 0)) // degenerate triangle: the nearest point of its edges
  {
    r = Triangle_region::DEGENERATE;
    auto on_segment = [&p](const Vec3& s, const Vec3& t) {
      const Vec3 st = t - s;
      const double l = squared_length(st);
      double u = l > 0 ? dot(p - s, st) / l : 0;
      u = u < 0 ? 0 : u > 1 ? 1 : u;
      return s + u * st;
    };
    const Vec3 e[3] = {on_segment(a, b), on_segment(b, c), on_segment(c, a)};
    int best = 0;
    for(int i = 1; i < 3; ++i)
      if(squared_length(p - e[i]) < squared_length(p - e[best])) best = i;
    return e[best];
  }
  r = Triangle_region::INTERIOR;
  return a + (vb / denom) * ab + (vc / denom) * ac;
}

inline double squared_distance_to_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c)
{
  return squared_length(p - closest_point_on_triangle(p, a, b, c));
}

// Symmetric 3x3 matrix stored as (xx, yy, zz, xy, xz, yz).
// The point of least norm in the convex hull of g[0], ..., g[n-1], or zero
// when the origin is in the hull. Taken over the hull's faces of up to three
// points (a minimum inside a face of four would be the origin itself), and
// kept only if it passes the optimality test g_i . m >= |m|^2 for every i.
inline Vec3 min_norm_point_of_hull(const Vec3* g, int n)
{
  Vec3 best{0, 0, 0};
  double best_norm = -1;
  auto consider = [&](const Vec3& m) {
    const double q = squared_length(m);
    if(best_norm < 0 || q < best_norm) { best = m; best_norm = q; }
  };
  for(int i = 0; i < n; ++i)
  {
    consider(g[i]);
    for(int j = i + 1; j < n; ++j)
    {
      const Vec3 u = g[j] - g[i];
      const double uu = squared_length(u);
      const double t = uu > 0 ? -dot(g[i], u) / uu : -1;
      if(t > 0 && t < 1) consider(g[i] + t * u);
      for(int k = j + 1; k < n; ++k)
      {
        // m = g_i + s u + t w, with m orthogonal to u and w.
        const Vec3 w = g[k] - g[i];
        const double uw = dot(u, w), ww = squared_length(w), det = uu * ww - uw * uw;
        if(!(det > 1e-24 * uu * ww)) continue;
        const double bu = -dot(g[i], u), bw = -dot(g[i], w);
        const double s = (bu * ww - bw * uw) / det, r = (bw * uu - bu * uw) / det;
        if(s > 0 && r > 0 && s + r < 1) consider(g[i] + s * u + r * w);
      }
    }
  }
  if(best_norm <= 0) return Vec3{0, 0, 0};
  for(int i = 0; i < n; ++i)
    if(dot(g[i], best) < (1 - 1e-9) * best_norm) return Vec3{0, 0, 0};
  return best;
}

using Sym3 = std::array<double, 6>;

inline void add_scaled_identity(Sym3& h, double s) { h[0] += s; h[1] += s; h[2] += s; }
// h += s * (a b^T + b a^T)
inline void add_symmetric_outer(Sym3& h, double s, const Vec3& a, const Vec3& b)
{
  h[0] += 2 * s * a[0] * b[0];
  h[1] += 2 * s * a[1] * b[1];
  h[2] += 2 * s * a[2] * b[2];
  h[3] += s * (a[0] * b[1] + b[0] * a[1]);
  h[4] += s * (a[0] * b[2] + b[0] * a[2]);
  h[5] += s * (a[1] * b[2] + b[1] * a[2]);
}
// h += s * a a^T
inline void add_outer(Sym3& h, double s, const Vec3& a)
{
  h[0] += s * a[0] * a[0];
  h[1] += s * a[1] * a[1];
  h[2] += s * a[2] * a[2];
  h[3] += s * a[0] * a[1];
  h[4] += s * a[0] * a[2];
  h[5] += s * a[1] * a[2];
}
inline Vec3 multiply(const Sym3& h, const Vec3& v)
{
  return {h[0] * v[0] + h[3] * v[1] + h[4] * v[2],
          h[3] * v[0] + h[1] * v[1] + h[5] * v[2],
          h[4] * v[0] + h[5] * v[1] + h[2] * v[2]};
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
