// SPDX-License-Identifier: GPL-3.0-or-later
// What every element kind shares: the powered energy f = (e / e_ideal)^p the
// kernel minimizes, with its derivatives from the element's own e, and the
// root search behind each element's step bound.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_ELEMENT_COMMON_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_ELEMENT_COMMON_H

#include <CGAL/Variational_mesh_optimization/internal/vec3.h>

#include <cmath>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

// Base of an element kind `E` (CRTP) that supplies E::energy(x, mu, size,
// scale), E::add_vertex_derivatives(x, k, mu, size, scale, g, H) and
// E::ideal_energy(mu).
template <class E>
struct Powered_energy
{
  // x^p; small whole exponents (polishing uses 8) by repeated squaring, not std::pow.
  static double power(double x, double p)
  {
    if(p == 0) return 1.0;
    if(p == 1) return x;
    if(p == 2) return x * x;
    if(p > 0 && p <= 16 && p == double(int(p)))
    {
      double result = 1, square = x;
      for(int n = int(p); n > 0; n >>= 1, square *= square)
        if(n & 1) result *= square;
      return result;
    }
    return std::pow(x, p);
  }

  // f = (energy / ideal_energy)^p. With p = 1 it is the paper's energy up to
  // a constant factor (1 for an ideal element); p > 1 weighs bad elements
  // more (an L^p norm of the element energies).
  static double powered_energy(const Vec3* x, double mu, double size, double p, double scale)
  {
    return power(E::energy(x, mu, size, scale) / E::ideal_energy(mu), p);
  }

  // Adds the gradient and Hessian of powered_energy() with respect to local
  // vertex k: grad f = p r^(p-1) grad e / c and
  // hess f = p r^(p-1) hess e / c + p (p-1) r^(p-2) grad e grad e^T / c^2,
  // with c = ideal_energy(mu), r = e / c, and hess e the element's own.
  static void add_powered_vertex_derivatives(const Vec3* x, int k, double mu, double size, double p, double scale,
                                             Vec3& g, Sym3& H)
  {
    Vec3 ge{0, 0, 0};
    Sym3 He{0, 0, 0, 0, 0, 0};
    const double c = E::ideal_energy(mu);
    const double r = E::add_vertex_derivatives(x, k, mu, size, scale, ge, He) / c;
    const double w = p * power(r, p - 1) / c;
    g += w * ge;
    for(int i = 0; i < 6; ++i) H[i] += w * He[i];
    if(p != 1) add_outer(H, p * (p - 1) * power(r, p - 2) / (c * c), ge);
  }

  // What the kernel measures of an element each iteration: its shape scale,
  // its powered energy and, with `angles`, keys of its extreme angles: a
  // function of the cosine that increases with it, E::cosine_of_key turns a
  // key back into the cosine (here the key is the cosine). Element kinds
  // whose three share terms (the tetrahedron) supply a faster one that gives
  // the same numbers.
  static double cosine_of_key(double key) { return key; }
  static void measure_element(const Vec3* x, double mu, double size, double p, bool angles, double& scale,
                              double& energy, double& key_min, double& key_max)
  {
    scale = E::shape_scale(x);
    energy = powered_energy(x, mu, size, p, scale);
    if(angles) E::angle_cosine_extremes(x, key_min, key_max);
  }

  // Step control's tests of an element at its moved position x: whether it
  // breaks the guard's bounds (cosines; -2 and 2 for none), and, in
  // `polish_mark`, what polishing's selection would find there (1: an angle
  // below the bound `low`, 2: above `high`, 3: both, 0: neither).
  static bool guard_and_polish_tests(const Vec3* x, double guard_min, double guard_max, double low, double high,
                                     int& polish_mark)
  {
    polish_mark = 0;
    if(E::violates_angle_bounds(x, low, high))
    {
      double c_min, c_max;
      E::angle_cosine_extremes(x, c_min, c_max);
      polish_mark = (c_min > low ? 1 : 0) + (c_max < high ? 2 : 0);
    }
    return E::violates_angle_bounds(x, guard_min, guard_max);
  }

  // The same for every vertex of the element at once: g[k] and H[k] are set
  // to the derivatives with respect to local vertex k. Element kinds with
  // shared terms (the tetrahedron) supply a faster one.
  static void all_powered_vertex_derivatives(const Vec3* x, double mu, double size, double p, double scale, Vec3* g,
                                             Sym3* H)
  {
    for(int k = 0; k < E::number_of_vertices; ++k)
    {
      g[k] = Vec3{0, 0, 0};
      H[k] = Sym3{0, 0, 0, 0, 0, 0};
      E::add_powered_vertex_derivatives(x, k, mu, size, p, scale, g[k], H[k]);
    }
  }
};

// f is positive at 0 and monotone between consecutive `breaks` (0 first, 1
// last). Returns 1 if f stays positive on [0, 1], else the largest s found
// by bisection before f's first root.
template <class F>
double last_positive_step(const F& f, const double* breaks, int count)
{
  for(int i = 1; i < count; ++i)
  {
    if(f(breaks[i]) > 0) continue;
    double lo = breaks[i - 1], hi = breaks[i]; // f(lo) > 0 >= f(hi)
    for(int it = 0; it < 40; ++it)
    {
      const double mid = 0.5 * (lo + hi);
      if(f(mid) > 0) lo = mid; else hi = mid;
    }
    return lo;
  }
  return 1.0;
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
