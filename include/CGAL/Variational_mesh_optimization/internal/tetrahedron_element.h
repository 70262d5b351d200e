// SPDX-License-Identifier: GPL-3.0-or-later
// Energies of a tetrahedron (section 4 of Jiao, Wang & Zha) with closed-form
// gradients and Hessians with respect to one vertex, and the geometric
// predicates the kernel needs (step bound, dihedral extremes, exact validity).
//
// Conventions (see doc/design.md): vertices x0..x3 positively oriented in
// CGAL's sense, V = det[x1-x0, x2-x0, x3-x0] (six times the volume).
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_TETRAHEDRON_ELEMENT_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_TETRAHEDRON_ELEMENT_H

#include <CGAL/Variational_mesh_optimization/internal/element_common.h>
#include <CGAL/Variational_mesh_optimization/internal/vec3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

// Cube root of x > 0, to full double precision, about three times faster
// than std::cbrt: a bit-level first guess (a few percent off) and two
// Halley steps (cubic convergence). The kernel takes one per element and vertex.
inline double positive_cbrt(double x)
{
  std::uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  bits = bits / 3 + 0x2A9F7893782DA1CEULL;
  double y;
  std::memcpy(&y, &bits, sizeof y);
  for(int i = 0; i < 2; ++i)
  {
    const double y3 = y * y * y;
    y *= (y3 + 2 * x) / (2 * y3 + x);
  }
  return y;
}

struct Tetrahedron_element : Powered_energy<Tetrahedron_element>
{
  static constexpr int number_of_vertices = 4;
  static constexpr int local_size = 4; // an element's local data: its vertices
  // Ẽθ of the regular tetrahedron, 6 * 2^(1/3), as a literal: it is used per
  // element and vertex, and with -frounding-math (which CGAL requires) the
  // compiler does not fold std::cbrt(2.0). The literal is what 6 *
  // std::cbrt(2.0) gives with glibc (one ulp above the rounded value), so
  // results did not change when the call was replaced.
  static constexpr double ideal_shape_energy() { return 7.5595262993692405; }

  // Even permutations bringing local vertex k to position 0 (an odd one would
  // flip the sign of V).
  static const int* relabel(int k)
  {
    static const int table[4][4] = {{0, 1, 2, 3}, {1, 0, 3, 2}, {2, 3, 0, 1}, {3, 2, 1, 0}};
    return table[k];
  }

  static double det(const Vec3& a, const Vec3& b, const Vec3& c) { return dot(a, cross(b, c)); }

  static double signed_measure(const Vec3* x) { return det(x[1] - x[0], x[2] - x[0], x[3] - x[0]); }
  // The size the isometric energy compares with its ideal.
  static double size(const Vec3* x) { return signed_measure(x); }
  // signed_measure (six times the volume) of a regular tetrahedron with this edge length.
  static double measure_of_regular(double edge) { return edge * edge * edge / std::sqrt(2.0); }

  static double sum_of_squared_edges(const Vec3* x)
  {
    return squared_length(x[1] - x[0]) + squared_length(x[2] - x[0]) + squared_length(x[3] - x[0]) +
           squared_length(x[2] - x[1]) + squared_length(x[3] - x[1]) + squared_length(x[3] - x[2]);
  }

  // E = mu * S / V^(2/3) + (1 - mu) * (V/nu + nu/V); +infinity when V <= 0.
  // `inv_V23` is shape_scale(x), when the caller has it.
  static double energy(const Vec3* x, double mu, double nu, double inv_V23)
  {
    const double V = signed_measure(x);
    if(!(V > 0)) return std::numeric_limits<double>::infinity();
    double e = 0;
    if(mu > 0) e += mu * sum_of_squared_edges(x) * inv_V23;
    if(mu < 1) e += (1 - mu) * (V / nu + nu / V);
    return e;
  }
  static double energy(const Vec3* x, double mu, double nu)
  {
    const double V = signed_measure(x);
    if(!(V > 0)) return std::numeric_limits<double>::infinity();
    const double c = positive_cbrt(V);
    return energy(x, mu, nu, 1.0 / (c * c));
  }

  // 1 / V^(2/3), the scale of the angle energy; the kernel computes it once
  // per element and iteration and hands it to add_vertex_derivatives.
  static double shape_scale(const Vec3* x)
  {
    const double c = positive_cbrt(signed_measure(x));
    return 1.0 / (c * c);
  }

  // Adds the gradient and the exact Hessian of energy() with respect to local
  // vertex k to g and H, and returns energy(). Requires V > 0. `inv_V23` is
  // shape_scale(x).
  static double add_vertex_derivatives(const Vec3* x, int k, double mu, double nu, double inv_V23, Vec3& g, Sym3& H)
  {
    double e = 0;
    const int* p = relabel(k);
    const Vec3& x0 = x[p[0]];
    const Vec3 l1 = x[p[1]] - x0, l2 = x[p[2]] - x0, l3 = x[p[3]] - x0;
    const Vec3 n0 = cross(l3 - l1, l2 - l1); // = grad_{x0} V
    const double V = det(l1, l2, l3);
    const double inv_V = 1.0 / V;
    if(mu > 0)
    {
      const double S = squared_length(l1) + squared_length(l2) + squared_length(l3) +
                       squared_length(l2 - l1) + squared_length(l3 - l1) + squared_length(l3 - l2);
      const double E = S * inv_V23;
      e += mu * E;
      const Vec3 sum_l = l1 + l2 + l3;
      const Vec3 gt = (-2.0 * inv_V23) * sum_l + (-2.0 * E * inv_V / 3.0) * n0;
      g += mu * gt;
      // (6/V^(2/3)) I - (2/(3V)) (g n0^T + n0 g^T) + (2/(9 V^2)) E n0 n0^T
      // (DESIGN.md: the paper's minus sign before the last term is a misprint).
      add_scaled_identity(H, mu * 6.0 * inv_V23);
      add_symmetric_outer(H, -mu * 2.0 * inv_V / 3.0, gt, n0);
      add_outer(H, mu * 2.0 * E * inv_V * inv_V / 9.0, n0);
    }
    if(mu < 1)
    {
      const double w = 1 - mu;
      e += w * (V / nu + nu * inv_V);
      g += (w * (1.0 / nu - nu * inv_V * inv_V)) * n0;
      add_outer(H, w * 2.0 * nu * inv_V * inv_V * inv_V, n0);
    }
    return e;
  }
  static double add_vertex_derivatives(const Vec3* x, int k, double mu, double nu, Vec3& g, Sym3& H)
  {
    return add_vertex_derivatives(x, k, mu, nu, shape_scale(x), g, H);
  }

  // The kernel's hot path: the gradient and Hessian of the powered energy
  // f = (e / c)^p (Powered_energy) with respect to a vertex x_k, with
  // s = sum_j (x_j - x_k) and n = grad_{x_k} V. e depends on x_k only
  // through S and V, with grad S = -2 s, hess S = 6 I, grad V = n, hess V = 0, so
  //   grad f = w (e_S grad S + e_V n),
  //   hess f = w (6 e_S I - 2 e_SV (s n^T + n s^T) + e_VV n n^T) + w2 grad e grad e^T,
  // with w = p r^(p-1) / c, w2 = p (p-1) r^(p-2) / c^2: every term lies in
  // span{I, s s^T, s n^T + n s^T, n n^T}, and its coefficients depend on
  // S and V only, the same for the four vertices.
  struct Derivative_terms
  {
    double g_s, g_n;         // grad f = g_s s + g_n n
    double alpha, A, B, C;   // hess f = alpha I + A s s^T + B (s n^T + n s^T) + C n n^T
  };
  static Derivative_terms derivative_terms(double S, double V, double mu, double nu, double p, double inv_V23)
  {
    const double inv_V = 1.0 / V;
    double e = 0, e_S = 0, e_V = 0, e_SV = 0, e_VV = 0;
    if(mu > 0)
    {
      const double E = S * inv_V23;
      e += mu * E;
      e_S = mu * inv_V23;
      e_V = -mu * (2.0 / 3.0) * E * inv_V;
      e_SV = -mu * (2.0 / 3.0) * inv_V23 * inv_V;
      e_VV = mu * (10.0 / 9.0) * E * inv_V * inv_V;
    }
    if(mu < 1)
    {
      const double w = 1 - mu;
      e += w * (V / nu + nu * inv_V);
      e_V += w * (1.0 / nu - nu * inv_V * inv_V);
      e_VV += w * 2.0 * nu * inv_V * inv_V * inv_V;
    }
    const double inv_c = 1.0 / ideal_energy(mu);
    double w, w2;
    if(p == 2) { w = 2 * e * inv_c * inv_c; w2 = 2 * inv_c * inv_c; } // the default exponent
    else
    {
      const double ratio = e * inv_c;
      w = p * power(ratio, p - 1) * inv_c;
      w2 = p == 1 ? 0.0 : p * (p - 1) * power(ratio, p - 2) * inv_c * inv_c;
    }
    const double a = -2 * e_S, b = e_V; // grad e = a s + b n
    return {w * a, w * b, 6 * w * e_S, w2 * a * a, -2 * w * e_SV + w2 * a * b, w * e_VV + w2 * b * b};
  }
  // Adds the terms' gradient and Hessian at (s, n) to g and H.
  static void add_derivatives(const Derivative_terms& t, const Vec3& s, const Vec3& n, Vec3& g, Sym3& H)
  {
    g += t.g_s * s + t.g_n * n;
    // A s s^T + B (s n^T + n s^T) + C n n^T = (A s + B n) s^T + (B s + C n) n^T.
    const Vec3 u = t.A * s + t.B * n, v = t.B * s + t.C * n;
    H[0] += t.alpha + u[0] * s[0] + v[0] * n[0];
    H[1] += t.alpha + u[1] * s[1] + v[1] * n[1];
    H[2] += t.alpha + u[2] * s[2] + v[2] * n[2];
    H[3] += u[0] * s[1] + v[0] * n[1];
    H[4] += u[0] * s[2] + v[0] * n[2];
    H[5] += u[1] * s[2] + v[1] * n[2];
  }

  // With respect to local vertex k: the same values as the generic
  // Powered_energy version (which the tests also check), about half the work.
  static void add_powered_vertex_derivatives(const Vec3* x, int k, double mu, double nu, double p, double inv_V23,
                                             Vec3& g, Sym3& H)
  {
    const int* r = relabel(k);
    const Vec3& x0 = x[r[0]];
    const Vec3 l1 = x[r[1]] - x0, l2 = x[r[2]] - x0, l3 = x[r[3]] - x0;
    const Vec3 n0 = cross(l3 - l1, l2 - l1);
    const Vec3 s = l1 + l2 + l3;
    // V is linear in x0 with gradient n0 and vanishes on the opposite face: V = n0 . (x0 - x1).
    const double V = -dot(n0, l1);
    // Sum of the squared edges: sum |l_i|^2 + sum_{i<j} |l_i - l_j|^2 = 4 sum |l_i|^2 - |s|^2.
    const double S = 4 * (squared_length(l1) + squared_length(l2) + squared_length(l3)) - squared_length(s);
    add_derivatives(derivative_terms(S, V, mu, nu, p, inv_V23), s, n0, g, H);
  }

  // For the four vertices at once (the kernel sums them into per-vertex
  // accumulators): the face normals, S, V and the terms are shared; per
  // vertex k only s_k = sum_j x_j - 4 x_k and n_k = N_k differ.
  static void all_powered_vertex_derivatives(const Vec3* x, double mu, double nu, double p, double inv_V23, Vec3* g,
                                             Sym3* H)
  {
    Vec3 N[4];
    face_normals(x, N);
    const Vec3 e1 = x[1] - x[0], e2 = x[2] - x[0], e3 = x[3] - x[0];
    const double S = squared_length(e1) + squared_length(e2) + squared_length(e3) + squared_length(e2 - e1) +
                     squared_length(e3 - e1) + squared_length(e3 - e2);
    const Derivative_terms t = derivative_terms(S, dot(e1, N[1]), mu, nu, p, inv_V23);
    const Vec3 sum = (x[0] + x[1]) + (x[2] + x[3]);
    for(int k = 0; k < 4; ++k)
    {
      g[k] = Vec3{0, 0, 0};
      H[k] = Sym3{0, 0, 0, 0, 0, 0};
      add_derivatives(t, sum - 4.0 * x[k], N[k], g[k], H[k]);
    }
  }

  // The energy of the ideal element for weight mu: mu * 6 * 2^(1/3) + (1 - mu) * 2.
  static double ideal_energy(double mu) { return mu * ideal_shape_energy() + (1 - mu) * 2.0; }

  // Largest t in (0, 1] such that V(x + s d) > keep * V(x) for all s in [0, t].
  // V along the motion is a cubic in s.
  static double max_step(const Vec3* x, const Vec3* d, double keep)
  {
    const Vec3 l1 = x[1] - x[0], l2 = x[2] - x[0], l3 = x[3] - x[0];
    const Vec3 m1 = d[1] - d[0], m2 = d[2] - d[0], m3 = d[3] - d[0];
    const double c0 = det(l1, l2, l3);
    {
      // Most moves are small next to the element: by Hadamard's inequality,
      // |V(s) - V(0)| <= prod (|l_i| + s |m_i|) - prod |l_i| <= (L + M)^3 - L^3
      // for s in [0, 1] (L, M: the longest l_i, m_i), so if that is below
      // (1 - keep) V(0) the whole step is safe, without the cubic.
      const double L = std::sqrt((std::max)({squared_length(l1), squared_length(l2), squared_length(l3)}));
      const double M = std::sqrt((std::max)({squared_length(m1), squared_length(m2), squared_length(m3)}));
      const double change = M * (3 * L * L + M * (3 * L + M)); // (L + M)^3 - L^3
      if(change < (1 - keep) * c0) return 1.0;
    }
    const double c1 = det(m1, l2, l3) + det(l1, m2, l3) + det(l1, l2, m3);
    const double c2 = det(l1, m2, m3) + det(m1, l2, m3) + det(m1, m2, l3);
    const double c3 = det(m1, m2, m3);
    const double f0 = (1 - keep) * c0;
    auto f = [&](double s) { return ((c3 * s + c2) * s + c1) * s + f0; };
    // Split [0,1] at the critical points so that f is monotone on each piece.
    double breaks[4];
    int nb = 0;
    breaks[nb++] = 0;
    const double a = 3 * c3, b = 2 * c2, c = c1;
    if(a != 0)
    {
      const double disc = b * b - 4 * a * c;
      if(disc >= 0)
      {
        const double r = std::sqrt(disc);
        const double q = -0.5 * (b + (b >= 0 ? r : -r));
        double r1 = q / a, r2 = (q != 0) ? c / q : r1;
        if(r1 > r2) std::swap(r1, r2);
        if(r1 > 0 && r1 < 1) breaks[nb++] = r1;
        if(r2 > 0 && r2 < 1 && r2 != r1) breaks[nb++] = r2;
      }
    }
    else if(b != 0)
    {
      const double r1 = -c / b;
      if(r1 > 0 && r1 < 1) breaks[nb++] = r1;
    }
    breaks[nb++] = 1;
    return last_positive_step(f, breaks, nb);
  }

  // Inward face normals: N_k = grad_{x_k} V, the normal of the face opposite x_k.
  static void face_normals(const Vec3* x, Vec3* N)
  {
    // With e_i = x_i - x0: N1 = e2 x e3, N2 = e3 x e1, N3 = e1 x e2, and the
    // four sum to zero (V does not change under translation).
    const Vec3 e1 = x[1] - x[0], e2 = x[2] - x[0], e3 = x[3] - x[0];
    N[1] = cross(e2, e3);
    N[2] = cross(e3, e1);
    N[3] = cross(e1, e2);
    N[0] = Vec3{-(N[1][0] + N[2][0] + N[3][0]), -(N[1][1] + N[2][1] + N[3][1]), -(N[1][2] + N[2][2] + N[3][2])};
  }

  // Cosines of the smallest and largest dihedral angles: the smallest angle
  // has the largest cosine. The extremes are taken on c |c| = a |a| / m
  // (a = -N_i.N_j, m = |N_i|^2 |N_j|^2), which is monotone in c, and
  // compared as fractions (m > 0), so only the two winners need a division
  // and a square root. This runs on every element in every iteration.
  static void angle_cosine_extremes(const Vec3* x, double& cos_of_min_angle, double& cos_of_max_angle)
  {
    Vec3 N[4];
    face_normals(x, N);
    angle_cosine_extremes_from_normals(N, cos_of_min_angle, cos_of_max_angle);
  }
  static void angle_cosine_extremes_from_normals(const Vec3* N, double& cos_of_min_angle, double& cos_of_max_angle)
  {
    angle_key_extremes_from_normals(N, cos_of_min_angle, cos_of_max_angle);
    cos_of_min_angle = cosine_of_key(cos_of_min_angle);
    cos_of_max_angle = cosine_of_key(cos_of_max_angle);
  }
  // The extremes as keys c |c|: the kernel reduces keys over the mesh and
  // takes the two square roots once (the root is monotone and correctly
  // rounded, so the root of the largest key is the largest root).
  static double cosine_of_key(double key) { return key >= 0 ? std::sqrt(key) : -std::sqrt(-key); }
  static void angle_key_extremes_from_normals(const Vec3* N, double& key_of_min_angle, double& key_of_max_angle)
  {
    double nn[4];
    for(int k = 0; k < 4; ++k) nn[k] = squared_length(N[k]);
    double hi_num = -1, hi_den = 1, lo_num = 1, lo_den = 1;
    for(int i = 0; i < 4; ++i)
      for(int j = i + 1; j < 4; ++j)
      {
        const double a = -dot(N[i], N[j]);
        const double num = a * std::abs(a), den = nn[i] * nn[j];
        if(num * hi_den > hi_num * den) { hi_num = num; hi_den = den; }
        if(num * lo_den < lo_num * den) { lo_num = num; lo_den = den; }
      }
    key_of_min_angle = hi_num / hi_den;
    key_of_max_angle = lo_num / lo_den;
  }

  // Powered_energy::measure_element with the face normals computed once:
  // V = e1 . N1 is signed_measure's arithmetic, so the numbers are the same.
  static void measure_element(const Vec3* x, double mu, double nu, double p, bool angles, double& scale,
                              double& energy, double& key_min, double& key_max)
  {
    Vec3 N[4];
    face_normals(x, N);
    const double V = dot(x[1] - x[0], N[1]);
    const double c = positive_cbrt(V);
    scale = 1.0 / (c * c);
    double e = std::numeric_limits<double>::infinity();
    if(V > 0)
    {
      e = 0;
      if(mu > 0) e += mu * sum_of_squared_edges(x) * scale;
      if(mu < 1) e += (1 - mu) * (V / nu + nu / V);
    }
    energy = power(e / ideal_energy(mu), p);
    if(angles) angle_key_extremes_from_normals(N, key_min, key_max);
  }

  // The local vertices (a, b) of the edge with the largest dihedral angle:
  // the diagonal of a sliver, the edge a cap folds along.
  static void largest_angle_edge(const Vec3* x, int& a, int& b)
  {
    Vec3 N[4];
    face_normals(x, N);
    double lo = 2;
    for(int i = 0; i < 4; ++i)
      for(int j = i + 1; j < 4; ++j)
      {
        const double m = squared_length(N[i]) * squared_length(N[j]);
        const double c = m > 0 ? -dot(N[i], N[j]) / std::sqrt(m) : -1.0;
        if(c < lo)
        {
          lo = c;
          // The edge of faces i and j (opposite vertices i and j) joins the other two.
          a = (i == 0 ? (j == 1 ? 2 : 1) : 0);
          b = 6 - i - j - a;
        }
      }
  }

  // True if some dihedral angle has a cosine above `cos_of_min_bound` (an
  // angle below the bound) or below `cos_of_max_bound` (an angle above it).
  // Compares squares, so it needs no square root or division.
  static bool violates_angle_bounds(const Vec3* x, double cos_of_min_bound, double cos_of_max_bound)
  {
    Vec3 N[4];
    face_normals(x, N);
    return violates_angle_bounds_from_normals(N, cos_of_min_bound, cos_of_max_bound);
  }
  static bool violates_angle_bounds_from_normals(const Vec3* N, double cos_of_min_bound, double cos_of_max_bound)
  {
    double nn[4];
    for(int k = 0; k < 4; ++k) nn[k] = squared_length(N[k]);
    const double b1 = cos_of_min_bound * std::abs(cos_of_min_bound);
    const double b2 = cos_of_max_bound * std::abs(cos_of_max_bound);
    for(int i = 0; i < 4; ++i)
      for(int j = i + 1; j < 4; ++j)
      {
        // c = a / sqrt(m); c |c| = a |a| / m is monotone in c.
        const double a = -dot(N[i], N[j]), m = nn[i] * nn[j];
        const double signed_square = a * std::abs(a);
        if(signed_square > b1 * m || signed_square < b2 * m) return true;
      }
    return false;
  }

  // Powered_energy::guard_and_polish_tests on one set of face normals (the
  // same answers).
  static bool guard_and_polish_tests(const Vec3* x, double guard_min, double guard_max, double low, double high,
                                     int& polish_mark)
  {
    Vec3 N[4];
    face_normals(x, N);
    double nn[4];
    for(int k = 0; k < 4; ++k) nn[k] = squared_length(N[k]);
    // violates_angle_bounds' test, for both pairs of bounds in one loop.
    const double g1 = guard_min * std::abs(guard_min), g2 = guard_max * std::abs(guard_max);
    const double p1 = low * std::abs(low), p2 = high * std::abs(high);
    bool breaks_guard = false, outside = false;
    for(int i = 0; i < 4; ++i)
      for(int j = i + 1; j < 4; ++j)
      {
        const double a = -dot(N[i], N[j]), m = nn[i] * nn[j];
        const double signed_square = a * std::abs(a);
        breaks_guard = breaks_guard || signed_square > g1 * m || signed_square < g2 * m;
        outside = outside || signed_square > p1 * m || signed_square < p2 * m;
      }
    polish_mark = 0;
    if(outside)
    {
      double c_min, c_max;
      angle_cosine_extremes_from_normals(N, c_min, c_max);
      polish_mark = (c_min > low ? 1 : 0) + (c_max < high ? 2 : 0);
    }
    return breaks_guard;
  }

  // CGAL's exact orientation predicate: the final word on validity.
  static CGAL::Orientation exact_orientation(const Vec3* x)
  {
    typedef CGAL::Exact_predicates_inexact_constructions_kernel::Point_3 P;
    return CGAL::orientation(P(x[0][0], x[0][1], x[0][2]), P(x[1][0], x[1][1], x[1][2]),
                             P(x[2][0], x[2][1], x[2][2]), P(x[3][0], x[3][1], x[3][2]));
  }
  static bool is_positive_exact(const Vec3* x) { return exact_orientation(x) == CGAL::POSITIVE; }

  // Relative floating-point size below which the exact predicate is consulted.
  static bool needs_exact_check(const Vec3* x, double V)
  {
    const double L2 = (std::max)({squared_length(x[1] - x[0]), squared_length(x[2] - x[0]),
                                  squared_length(x[3] - x[0])});
    return V * V <= 1e-20 * L2 * L2 * L2;
  }
};

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
