// SPDX-License-Identifier: GPL-3.0-or-later
// Energies of a triangle in R^3 (section 3 of Jiao, Wang & Zha) with
// closed-form gradients and tangential Hessians with respect to one vertex,
// and the geometric predicates the kernel needs (step bound, angle extremes,
// validity).
//
// A triangle is valid while its normal does not flip against a reference
// direction: the unit normal of the input face (the kernel keeps one per
// element). So an element's local data is its three vertices x0, x1, x2
// followed by that reference n: `local_size` is 4.
//
// Conventions (DESIGN.md section 2): l_k = x_{k-1} - x_{k+1} is the edge
// opposite x_k, A = |(x1 - x0) x (x2 - x0)| is twice the area, n^ the unit
// normal, and grad_{x_k} A = n^ x l_k.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_TRIANGLE_ELEMENT_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_TRIANGLE_ELEMENT_H

#include <CGAL/Variational_mesh_optimization/internal/element_common.h>
#include <CGAL/Variational_mesh_optimization/internal/vec3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

struct Triangle_element : Powered_energy<Triangle_element>
{
  static constexpr int number_of_vertices = 3;
  static constexpr int local_size = 4; // three vertices, then the reference normal

  // Ẽθ of the equilateral triangle: 2 sqrt(3).
  static constexpr double ideal_shape_energy() { return 3.4641016151377544; } // 2 sqrt(3)
  static double ideal_energy(double mu) { return mu * ideal_shape_energy() + (1 - mu) * 2.0; }

  static Vec3 area_vector(const Vec3* x) { return cross(x[1] - x[0], x[2] - x[0]); }
  // Twice the area, signed by the reference normal x[3].
  static double signed_measure(const Vec3* x) { return dot(area_vector(x), x[3]); }
  // Twice the area.
  static double size(const Vec3* x) { return std::sqrt(squared_length(area_vector(x))); }
  // size() of an equilateral triangle with this edge length.
  static double measure_of_regular(double edge) { return 0.5 * std::sqrt(3.0) * edge * edge; }
  // 1 / A, the scale of the angle energy.
  static double shape_scale(const Vec3* x) { return 1.0 / size(x); }

  static double sum_of_squared_edges(const Vec3* x)
  {
    return squared_length(x[1] - x[0]) + squared_length(x[2] - x[1]) + squared_length(x[0] - x[2]);
  }

  // E = mu * S / A + (1 - mu) * (A / a + a / A); +infinity when the triangle
  // is flat or flipped against its reference.
  static double energy(const Vec3* x, double mu, double a, double inv_A)
  {
    if(!(signed_measure(x) > 0)) return std::numeric_limits<double>::infinity();
    double e = 0;
    if(mu > 0) e += mu * sum_of_squared_edges(x) * inv_A;
    if(mu < 1) e += (1 - mu) * (1.0 / (inv_A * a) + a * inv_A);
    return e;
  }
  static double energy(const Vec3* x, double mu, double a) { return energy(x, mu, a, shape_scale(x)); }

  // Adds the gradient of energy() with respect to local vertex k to g, and
  // its tangential Hessian to H, and returns energy(). The tangential Hessian
  // is the exact Hessian without its terms along n^ n^T (eqs. 13 and 17):
  // exact for motions in the triangle's plane, positive semi-definite, and
  // what a vertex moving on the surface needs. The dropped terms are
  // -Ẽθ |l_k|^2 / A^2 (angle) and (1/a - a/A^2) |l_k|^2 / A (size), times n^ n^T.
  static double add_vertex_derivatives(const Vec3* x, int k, double mu, double a, double inv_A, Vec3& g, Sym3& H)
  {
    const Vec3& xk = x[k];
    const Vec3& xn = x[(k + 1) % 3];
    const Vec3& xp = x[(k + 2) % 3];
    const Vec3 c = area_vector(x);
    const Vec3 unit = inv_A * c;
    const Vec3 l_k = xp - xn, l_next = xk - xp, l_prev = xn - xk;
    const Vec3 grad_A = cross(unit, l_k);
    double e = 0;
    if(mu > 0)
    {
      const double S = squared_length(l_k) + squared_length(l_next) + squared_length(l_prev);
      const double E = S * inv_A;
      e += mu * E;
      const Vec3 gt = inv_A * (2.0 * l_next - 2.0 * l_prev - E * grad_A);
      g += mu * gt;
      add_scaled_identity(H, mu * 4.0 * inv_A);
      add_symmetric_outer(H, -mu * inv_A, gt, grad_A);
    }
    if(mu < 1)
    {
      const double w = 1 - mu;
      e += w * (1.0 / (inv_A * a) + a * inv_A);
      g += (w * (1.0 / a - a * inv_A * inv_A)) * grad_A;
      add_outer(H, w * 2.0 * a * inv_A * inv_A * inv_A, grad_A);
    }
    return e;
  }
  static double add_vertex_derivatives(const Vec3* x, int k, double mu, double a, Vec3& g, Sym3& H)
  {
    return add_vertex_derivatives(x, k, mu, a, shape_scale(x), g, H);
  }

  // Largest t in (0, 1] such that the signed measure along x + s d stays
  // above keep times its value at s = 0 for all s in [0, t]; it is a
  // quadratic in s. d[3] is ignored (the reference does not move).
  static double max_step(const Vec3* x, const Vec3* d, double keep)
  {
    const Vec3& n = x[3];
    const Vec3 l1 = x[1] - x[0], l2 = x[2] - x[0];
    const Vec3 m1 = d[1] - d[0], m2 = d[2] - d[0];
    const double c0 = dot(cross(l1, l2), n);
    const double c1 = dot(cross(m1, l2) + cross(l1, m2), n);
    const double c2 = dot(cross(m1, m2), n);
    const double f0 = (1 - keep) * c0;
    auto f = [&](double s) { return (c2 * s + c1) * s + f0; };
    double breaks[3];
    int nb = 0;
    breaks[nb++] = 0;
    if(c2 != 0)
    {
      const double s = -c1 / (2 * c2); // the parabola's vertex: f is monotone on each side
      if(s > 0 && s < 1) breaks[nb++] = s;
    }
    breaks[nb++] = 1;
    return last_positive_step(f, breaks, nb);
  }

  // Cosines of the smallest and largest angles of the triangle (the smallest
  // angle has the largest cosine).
  static void angle_cosine_extremes(const Vec3* x, double& cos_of_min_angle, double& cos_of_max_angle)
  {
    double hi = -1, lo = 1;
    for(int k = 0; k < 3; ++k)
    {
      const Vec3 u = x[(k + 1) % 3] - x[k], w = x[(k + 2) % 3] - x[k];
      const double m = squared_length(u) * squared_length(w);
      const double c = m > 0 ? dot(u, w) / std::sqrt(m) : 1.0;
      hi = (std::max)(hi, c);
      lo = (std::min)(lo, c);
    }
    cos_of_min_angle = hi;
    cos_of_max_angle = lo;
  }

  // The local vertices (a, b) of the edge opposite the largest angle.
  static void largest_angle_edge(const Vec3* x, int& a, int& b)
  {
    double lo = 2;
    for(int k = 0; k < 3; ++k)
    {
      const Vec3 u = x[(k + 1) % 3] - x[k], w = x[(k + 2) % 3] - x[k];
      const double m = squared_length(u) * squared_length(w);
      const double c = m > 0 ? dot(u, w) / std::sqrt(m) : 1.0;
      if(c < lo)
      {
        lo = c;
        a = (k + 1) % 3;
        b = (k + 2) % 3;
      }
    }
  }

  static bool violates_angle_bounds(const Vec3* x, double cos_of_min_bound, double cos_of_max_bound)
  {
    double c_min, c_max;
    angle_cosine_extremes(x, c_min, c_max);
    return c_min > cos_of_min_bound || c_max < cos_of_max_bound;
  }

  // CGAL's exact orientation predicate on x0, x1, x2 and x0 + n: the sign of
  // det[x1 - x0, x2 - x0, n], i.e. of the signed measure.
  static CGAL::Orientation exact_orientation(const Vec3* x)
  {
    typedef CGAL::Exact_predicates_inexact_constructions_kernel::Point_3 P;
    const Vec3 top = x[0] + x[3];
    return CGAL::orientation(P(x[0][0], x[0][1], x[0][2]), P(x[1][0], x[1][1], x[1][2]),
                             P(x[2][0], x[2][1], x[2][2]), P(top[0], top[1], top[2]));
  }
  static bool is_positive_exact(const Vec3* x) { return exact_orientation(x) == CGAL::POSITIVE; }

  static bool needs_exact_check(const Vec3* x, double measure)
  {
    const double L2 = (std::max)(squared_length(x[1] - x[0]), squared_length(x[2] - x[0]));
    return measure * measure <= 1e-20 * L2 * L2;
  }
};

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
