// SPDX-License-Identifier: GPL-3.0-or-later
// Tests of the shared kernel on plain arrays: every gradient and Hessian the
// code uses against central finite differences, the step bound, and the
// array front end on jittered lattices (validity with CGAL's exact
// predicate, fixed vertices, guard, thread independence, parameters).
#include <CGAL/Variational_mesh_optimization/optimize_tetrahedral_mesh.h>
#include <CGAL/Variational_mesh_optimization/tetrahedral_mesh_quality.h>
#include <CGAL/Variational_mesh_optimization/optimize_triangle_mesh.h>
#include <CGAL/Variational_mesh_optimization/triangle_mesh_quality.h>

#include "test_support.h"

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/global_control.h>
#endif

#include <algorithm>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <cmath>
#include <random>
#include <vector>

namespace VMO = CGAL::Variational_mesh_optimization;
using VMO::internal::Sym3;
using VMO::internal::Tetrahedron_element;
using VMO::internal::Triangle_element;
using VMO::internal::Vec3;
using namespace VMO::internal; // Vec3 arithmetic

static std::mt19937 rng(12345);

static double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); }

// A random positively oriented tetrahedron, from well shaped to nearly flat.
static void random_tetrahedron(Vec3* x)
{
  for(;;)
  {
    for(int k = 0; k < 4; ++k) x[k] = Vec3{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
    double V = Tetrahedron_element::signed_measure(x);
    if(V < 0) { std::swap(x[0], x[1]); V = -V; }
    if(V > 1e-3) return;
  }
}

static void test_regular_tetrahedron()
{
  const double s = 1 / std::sqrt(2.0);
  Vec3 x[4] = {Vec3{1, 0, -s}, Vec3{-1, 0, -s}, Vec3{0, 1, s}, Vec3{0, -1, s}};
  if(Tetrahedron_element::signed_measure(x) < 0) std::swap(x[0], x[1]);
  const double e = Tetrahedron_element::energy(x, 1.0, 1.0);
  CHECK_MSG(std::abs(e - 6 * std::cbrt(2.0)) < 1e-12, "regular tetrahedron energy %.15g", e);
  // The literal ideal energies are the regular elements' own.
  CHECK(std::abs(Tetrahedron_element::ideal_shape_energy() - 6 * std::cbrt(2.0)) < 1e-14);
  CHECK(std::abs(Triangle_element::ideal_shape_energy() - 2 * std::sqrt(3.0)) < 1e-14);
  const double V = Tetrahedron_element::signed_measure(x);
  CHECK(std::abs(Tetrahedron_element::energy(x, 0.0, V) - 2.0) < 1e-12);
  // The regular tetrahedron is a critical point of the angle energy.
  for(int k = 0; k < 4; ++k)
  {
    Vec3 g{0, 0, 0};
    Sym3 H{};
    Tetrahedron_element::add_vertex_derivatives(x, k, 1.0, 1.0, g, H);
    CHECK(std::sqrt(VMO::internal::squared_length(g)) < 1e-12);
  }
}

// Central differences of energy() against add_vertex_derivatives().
static void test_derivatives_against_finite_differences()
{
  const double mus[] = {1.0, 0.5, 0.0, 0.3};
  double worst_gradient = 0, worst_hessian = 0;
  int samples = 0;
  for(int trial = 0; trial < 3000; ++trial)
  {
    Vec3 x[4];
    random_tetrahedron(x);
    const double mu = mus[trial % 4];
    const double nu = Tetrahedron_element::signed_measure(x) * uniform(0.3, 3.0);
    for(int k = 0; k < 4; ++k)
    {
      Vec3 g{0, 0, 0};
      Sym3 H{};
      Tetrahedron_element::add_vertex_derivatives(x, k, mu, nu, g, H);
      const double scale = std::cbrt(Tetrahedron_element::signed_measure(x));
      const double h = 1e-5 * scale;
      // gradient
      Vec3 fd_g;
      for(int c = 0; c < 3; ++c)
      {
        Vec3 xp[4] = {x[0], x[1], x[2], x[3]}, xm[4] = {x[0], x[1], x[2], x[3]};
        xp[k][c] += h;
        xm[k][c] -= h;
        fd_g[c] = (Tetrahedron_element::energy(xp, mu, nu) - Tetrahedron_element::energy(xm, mu, nu)) / (2 * h);
      }
      const double gnorm = std::sqrt(VMO::internal::squared_length(g)) + 1e-8;
      worst_gradient = (std::max)(worst_gradient, std::sqrt(VMO::internal::squared_length(fd_g - g)) / gnorm);
      // Hessian: differences of the analytic gradient.
      double full[3][3] = {{H[0], H[3], H[4]}, {H[3], H[1], H[5]}, {H[4], H[5], H[2]}};
      double fd_h[3][3], norm = 0, err = 0;
      for(int c = 0; c < 3; ++c)
      {
        Vec3 xp[4] = {x[0], x[1], x[2], x[3]}, xm[4] = {x[0], x[1], x[2], x[3]};
        xp[k][c] += h;
        xm[k][c] -= h;
        Vec3 gp{0, 0, 0}, gm{0, 0, 0};
        Sym3 dummy{};
        Tetrahedron_element::add_vertex_derivatives(xp, k, mu, nu, gp, dummy);
        Tetrahedron_element::add_vertex_derivatives(xm, k, mu, nu, gm, dummy);
        for(int r = 0; r < 3; ++r) fd_h[r][c] = (gp[r] - gm[r]) / (2 * h);
      }
      for(int r = 0; r < 3; ++r)
        for(int c = 0; c < 3; ++c)
        {
          norm += full[r][c] * full[r][c];
          err += (full[r][c] - fd_h[r][c]) * (full[r][c] - fd_h[r][c]);
        }
      worst_hessian = (std::max)(worst_hessian, std::sqrt(err / norm));
      ++samples;
    }
  }
  CHECK_MSG(worst_gradient < 1e-5, "worst relative gradient error %.3g over %d samples", worst_gradient, samples);
  CHECK_MSG(worst_hessian < 1e-5, "worst relative Hessian error %.3g over %d samples", worst_hessian, samples);
}

// The optimized element energy (e / e_ideal)^p and its derivatives, for the
// exponents the code uses (1 is the paper's energy, 2 the default).
static void test_powered_derivatives_against_finite_differences()
{
  const double exponents[] = {1.0, 2.0, 3.5};
  double worst_gradient = 0, worst_hessian = 0, worst_value = 0, worst_fused = 0, worst_all = 0;
  bool measure_differs = false;
  for(int trial = 0; trial < 1500; ++trial)
  {
    Vec3 x[4];
    random_tetrahedron(x);
    const double mu = uniform(0, 1), p = exponents[trial % 3];
    const double nu = Tetrahedron_element::signed_measure(x) * uniform(0.3, 3.0);
    auto f = [&](const Vec3* y) { return Tetrahedron_element::powered_energy(y, mu, nu, p, Tetrahedron_element::shape_scale(y)); };
    const double direct = std::pow(Tetrahedron_element::energy(x, mu, nu) / Tetrahedron_element::ideal_energy(mu), p);
    worst_value = (std::max)(worst_value, std::abs(f(x) - direct) / direct);
    const int k = trial % 4;
    Vec3 g{0, 0, 0};
    Sym3 H{};
    Tetrahedron_element::add_powered_vertex_derivatives(x, k, mu, nu, p, Tetrahedron_element::shape_scale(x), g, H);
    {
      // The fused tetrahedron version against the generic chain rule on the element's own derivatives.
      Vec3 g_generic{0, 0, 0};
      Sym3 H_generic{};
      Powered_energy<Tetrahedron_element>::add_powered_vertex_derivatives(x, k, mu, nu, p, Tetrahedron_element::shape_scale(x),
                                                                         g_generic, H_generic);
      double dg = 0, ng = 0, dh = 0, nh = 0;
      for(int c = 0; c < 3; ++c) { dg += (g[c] - g_generic[c]) * (g[c] - g_generic[c]); ng += g[c] * g[c]; }
      for(int c = 0; c < 6; ++c) { dh += (H[c] - H_generic[c]) * (H[c] - H_generic[c]); nh += H[c] * H[c]; }
      worst_fused = (std::max)(worst_fused, (std::max)(std::sqrt(dg / ng), std::sqrt(dh / nh)));
    }
    {
      // The kernel's per-iteration measure of an element gives the separate calls' numbers.
      double scale, energy, c_min, c_max, a_min, a_max;
      Tetrahedron_element::measure_element(x, mu, nu, p, true, scale, energy, c_min, c_max);
      c_min = Tetrahedron_element::cosine_of_key(c_min);
      c_max = Tetrahedron_element::cosine_of_key(c_max);
      Tetrahedron_element::angle_cosine_extremes(x, a_min, a_max);
      const double separate_scale = Tetrahedron_element::shape_scale(x);
      measure_differs = measure_differs || scale != separate_scale ||
                        energy != Tetrahedron_element::powered_energy(x, mu, nu, p, separate_scale) || c_min != a_min ||
                        c_max != a_max;
    }
    {
      // Step control's fused guard and polishing tests give the generic ones' answers.
      const double bounds[4] = {std::cos(uniform(0.0, 0.6)), std::cos(uniform(2.5, 3.1)), std::cos(uniform(0.0, 0.6)),
                                std::cos(uniform(2.5, 3.1))};
      int fused_mark = -1, generic_mark = -1;
      const bool fused = Tetrahedron_element::guard_and_polish_tests(x, bounds[0], bounds[1], bounds[2], bounds[3], fused_mark);
      const bool generic = Powered_energy<Tetrahedron_element>::guard_and_polish_tests(x, bounds[0], bounds[1], bounds[2],
                                                                                        bounds[3], generic_mark);
      measure_differs = measure_differs || fused != generic || fused_mark != generic_mark;
    }
    {
      // The kernel's all-vertices version against the one-vertex one.
      Vec3 g_all[4];
      Sym3 H_all[4];
      Tetrahedron_element::all_powered_vertex_derivatives(x, mu, nu, p, Tetrahedron_element::shape_scale(x), g_all, H_all);
      double dg = 0, ng = 0, dh = 0, nh = 0;
      for(int c = 0; c < 3; ++c) { dg += (g[c] - g_all[k][c]) * (g[c] - g_all[k][c]); ng += g[c] * g[c]; }
      for(int c = 0; c < 6; ++c) { dh += (H[c] - H_all[k][c]) * (H[c] - H_all[k][c]); nh += H[c] * H[c]; }
      worst_all = (std::max)(worst_all, (std::max)(std::sqrt(dg / ng), std::sqrt(dh / nh)));
    }
    const double h = 1e-5 * std::cbrt(Tetrahedron_element::signed_measure(x));
    Vec3 fd_g;
    double fd_h[3][3];
    for(int c = 0; c < 3; ++c)
    {
      Vec3 xp[4] = {x[0], x[1], x[2], x[3]}, xm[4] = {x[0], x[1], x[2], x[3]};
      xp[k][c] += h;
      xm[k][c] -= h;
      fd_g[c] = (f(xp) - f(xm)) / (2 * h);
      Vec3 gp{0, 0, 0}, gm{0, 0, 0};
      Sym3 dummy{};
      Tetrahedron_element::add_powered_vertex_derivatives(xp, k, mu, nu, p, Tetrahedron_element::shape_scale(xp), gp, dummy);
      Tetrahedron_element::add_powered_vertex_derivatives(xm, k, mu, nu, p, Tetrahedron_element::shape_scale(xm), gm, dummy);
      for(int r = 0; r < 3; ++r) fd_h[r][c] = (gp[r] - gm[r]) / (2 * h);
    }
    worst_gradient = (std::max)(worst_gradient, std::sqrt(squared_length(fd_g - g)) / (std::sqrt(squared_length(g)) + 1e-8));
    const double full[3][3] = {{H[0], H[3], H[4]}, {H[3], H[1], H[5]}, {H[4], H[5], H[2]}};
    double err = 0, norm = 0;
    for(int r = 0; r < 3; ++r)
      for(int c = 0; c < 3; ++c)
      {
        err += (full[r][c] - fd_h[r][c]) * (full[r][c] - fd_h[r][c]);
        norm += full[r][c] * full[r][c];
      }
    worst_hessian = (std::max)(worst_hessian, std::sqrt(err / norm));
  }
  CHECK_MSG(worst_value < 1e-12, "powered energy off by %.3g", worst_value);
  CHECK_MSG(worst_fused < 1e-11, "fused tetrahedron derivatives differ from the generic ones by %.3g", worst_fused);
  CHECK_MSG(worst_all < 1e-11, "all-vertex tetrahedron derivatives differ from the one-vertex ones by %.3g", worst_all);
  CHECK_MSG(!measure_differs, "the tetrahedron's measure_element or guard_and_polish_tests differs from the separate calls");
  CHECK_MSG(worst_gradient < 1e-5, "worst relative powered gradient error %.3g", worst_gradient);
  CHECK_MSG(worst_hessian < 1e-5, "worst relative powered Hessian error %.3g", worst_hessian);
}

// DESIGN.md: with the corrected sign the Hessian is positive definite for
// every positively oriented tetrahedron, for every mu in [0, 1].
static void test_hessian_positive_definite()
{
  int not_pd = 0;
  for(int trial = 0; trial < 20000; ++trial)
  {
    Vec3 x[4];
    random_tetrahedron(x);
    const double mu = uniform(0, 1);
    const double nu = Tetrahedron_element::signed_measure(x) * uniform(0.3, 3.0);
    for(int k = 0; k < 4; ++k)
    {
      Vec3 g{0, 0, 0};
      Sym3 H{};
      Tetrahedron_element::add_vertex_derivatives(x, k, mu, nu, g, H);
      // Sylvester's criterion on the leading minors.
      const double m1 = H[0], m2 = H[0] * H[1] - H[3] * H[3];
      const double m3 = H[0] * (H[1] * H[2] - H[5] * H[5]) - H[3] * (H[3] * H[2] - H[5] * H[4]) +
                        H[4] * (H[3] * H[5] - H[1] * H[4]);
      if(!(m1 > 0 && m2 > 0 && m3 > 0)) ++not_pd;
    }
  }
  CHECK_MSG(not_pd == 0, "%d Hessians not positive definite", not_pd);
}

// max_step: the element keeps more than `keep` of its volume all along the
// step, and a longer step would break that.
static void test_max_step()
{
  int violations = 0, not_tight = 0, limited = 0;
  const double keep = 0.1;
  for(int trial = 0; trial < 5000; ++trial)
  {
    Vec3 x[4], d[4];
    random_tetrahedron(x);
    const double amplitude = uniform(0.01, 2.0);
    for(int k = 0; k < 4; ++k) d[k] = Vec3{uniform(-amplitude, amplitude), uniform(-amplitude, amplitude), uniform(-amplitude, amplitude)};
    const double V0 = Tetrahedron_element::signed_measure(x);
    const double t = Tetrahedron_element::max_step(x, d, keep);
    for(int i = 1; i <= 100; ++i)
    {
      const double s = t * i / 100.0;
      Vec3 y[4];
      for(int k = 0; k < 4; ++k) y[k] = x[k] + s * d[k];
      if(!(Tetrahedron_element::signed_measure(y) > keep * V0 * (1 - 1e-9))) { ++violations; break; }
    }
    if(t < 1)
    {
      ++limited;
      Vec3 y[4];
      const double s = (std::min)(1.0, t * 1.001 + 1e-9);
      for(int k = 0; k < 4; ++k) y[k] = x[k] + s * d[k];
      if(Tetrahedron_element::signed_measure(y) > keep * V0 * 1.001) ++not_tight;
    }
  }
  CHECK_MSG(violations == 0, "%d steps lose too much volume", violations);
  CHECK_MSG(not_tight == 0, "%d step bounds are not tight", not_tight);
  CHECK(limited > 100); // the sample exercises the bound
}

// The least-norm point of a convex hull (polishing's direction where several
// angles are active) against Frank-Wolfe iterations on random point sets
// (planar ones too, as the gradients of a vertex sliding on a surface are),
// and zero when the origin is inside.
static void test_min_norm_point_of_hull()
{
  int worse = 0, not_in_hull = 0, missed_origin = 0;
  for(int trial = 0; trial < 3000; ++trial)
  {
    const int n = 1 + trial % 7;
    const bool planar = trial % 3 == 0;
    Vec3 g[7];
    const Vec3 shift{uniform(-1, 1), uniform(-1, 1), planar ? 0.0 : uniform(-1, 1)};
    for(int i = 0; i < n; ++i) g[i] = shift + Vec3{uniform(-1, 1), uniform(-1, 1), planar ? 0.0 : uniform(-1, 1)};
    const Vec3 m = min_norm_point_of_hull(g, n);
    // Frank-Wolfe with exact line search: converges to the least norm from above.
    Vec3 z = g[0];
    for(int it = 0; it < 20000; ++it)
    {
      int best = 0;
      for(int i = 1; i < n; ++i)
        if(dot(g[i], z) < dot(g[best], z)) best = i;
      const Vec3 u = g[best] - z;
      const double uu = squared_length(u);
      if(uu == 0) break;
      const double t = (std::min)(1.0, (std::max)(0.0, -dot(z, u) / uu));
      z = z + t * u;
    }
    const double fw = std::sqrt(squared_length(z)), ours = std::sqrt(squared_length(m));
    if(ours > fw + 1e-6) ++worse;
    if(fw < 1e-4 && ours > 1e-4) ++missed_origin;
    // m is the least-norm point of the hull if and only if g_i . m >= |m|^2
    // for every i; equality holds for the g_i that span m.
    if(ours > 0)
    {
      double lowest = 1e300;
      for(int i = 0; i < n; ++i) lowest = (std::min)(lowest, dot(g[i], m));
      if(std::abs(lowest - squared_length(m)) > 1e-9 * (1 + squared_length(m))) ++not_in_hull;
    }
  }
  CHECK_MSG(worse == 0, "%d least-norm points are farther than Frank-Wolfe's", worse);
  CHECK_MSG(missed_origin == 0, "%d hulls around the origin gave a non-zero point", missed_origin);
  CHECK_MSG(not_in_hull == 0, "%d least-norm points fail the optimality test", not_in_hull);
  const Vec3 around[4] = {{1, 0, 0}, {-1, 1, 0}, {-1, -1, 1}, {-1, -1, -1}};
  CHECK(squared_length(min_norm_point_of_hull(around, 4)) == 0);
  const Vec3 segment[2] = {{1, -1, 0}, {1, 1, 0}};
  const Vec3 mid = min_norm_point_of_hull(segment, 2);
  CHECK(std::abs(mid[0] - 1) < 1e-15 && std::abs(mid[1]) < 1e-15);
}

// A random triangle with a reference normal close to its own (within 60
// degrees), from well shaped to needle-like.
static void random_triangle(Vec3* x)
{
  for(;;)
  {
    for(int k = 0; k < 3; ++k) x[k] = Vec3{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
    const Vec3 c = Triangle_element::area_vector(x);
    const double A = std::sqrt(squared_length(c));
    if(A < 1e-3) continue;
    Vec3 n = (1.0 / A) * c + Vec3{uniform(-0.4, 0.4), uniform(-0.4, 0.4), uniform(-0.4, 0.4)};
    n = (1.0 / std::sqrt(squared_length(n))) * n;
    if(dot(n, c) < 0.5 * A) continue;
    x[3] = n;
    return;
  }
}

// Triangles: the gradient against central differences of the energy in 3D;
// the tangential Hessian against differences of the gradient for motions in
// the triangle's plane, and, with the documented n n^T terms added back, the
// exact Hessian in 3D; the same for the powered energy the kernel minimizes.
static void test_triangle_derivatives_against_finite_differences()
{
  double worst_gradient = 0, worst_plane = 0, worst_exact = 0, worst_powered = 0;
  bool all_vertices_differ = false;
  for(int trial = 0; trial < 3000; ++trial)
  {
    Vec3 x[4];
    random_triangle(x);
    const double mu = trial % 4 == 0 ? 1.0 : trial % 4 == 1 ? 0.5 : uniform(0, 1);
    const double A = Triangle_element::size(x);
    const double a = A * uniform(0.3, 3.0);
    const double p = trial % 3 == 0 ? 1.0 : trial % 3 == 1 ? 2.0 : 3.5;
    const int k = trial % 3;
    const double h = 1e-5 * std::sqrt(A);
    auto energy = [&](const Vec3* y) { return Triangle_element::energy(y, mu, a); };
    auto powered = [&](const Vec3* y) { return Triangle_element::powered_energy(y, mu, a, p, Triangle_element::shape_scale(y)); };
    auto gradient = [&](const Vec3* y, bool is_powered, Vec3& g, Sym3& H) {
      g = Vec3{0, 0, 0};
      H = Sym3{0, 0, 0, 0, 0, 0};
      if(is_powered) Triangle_element::add_powered_vertex_derivatives(y, k, mu, a, p, Triangle_element::shape_scale(y), g, H);
      else Triangle_element::add_vertex_derivatives(y, k, mu, a, g, H);
    };
    for(int is_powered = 0; is_powered < 2; ++is_powered)
    {
      Vec3 g;
      Sym3 H;
      gradient(x, is_powered, g, H);
      Vec3 fd_g;
      double fd_h[3][3];
      for(int c = 0; c < 3; ++c)
      {
        Vec3 xp[4] = {x[0], x[1], x[2], x[3]}, xm[4] = {x[0], x[1], x[2], x[3]};
        xp[k][c] += h;
        xm[k][c] -= h;
        fd_g[c] = is_powered ? (powered(xp) - powered(xm)) / (2 * h) : (energy(xp) - energy(xm)) / (2 * h);
        Vec3 gp, gm;
        Sym3 dummy;
        gradient(xp, is_powered, gp, dummy);
        gradient(xm, is_powered, gm, dummy);
        for(int r = 0; r < 3; ++r) fd_h[r][c] = (gp[r] - gm[r]) / (2 * h);
      }
      const double gerr = std::sqrt(squared_length(fd_g - g)) / (std::sqrt(squared_length(g)) + 1e-8);
      worst_gradient = (std::max)(worst_gradient, gerr);
      // In the plane: u^T H v against u^T (FD Hessian) v for a basis u, v of the plane.
      const Vec3 c = Triangle_element::area_vector(x);
      const Vec3 n = (1.0 / std::sqrt(squared_length(c))) * c;
      Vec3 t1 = x[1] - x[0];
      t1 = (1.0 / std::sqrt(squared_length(t1))) * t1;
      const Vec3 t2 = cross(n, t1);
      const Vec3 basis[2] = {t1, t2};
      const double full[3][3] = {{H[0], H[3], H[4]}, {H[3], H[1], H[5]}, {H[4], H[5], H[2]}};
      auto form = [&](const double m[3][3], const Vec3& u, const Vec3& v) {
        double s = 0;
        for(int r = 0; r < 3; ++r)
          for(int q = 0; q < 3; ++q) s += u[r] * m[r][q] * v[q];
        return s;
      };
      double err = 0, norm = 0;
      for(const Vec3& u : basis)
        for(const Vec3& v : basis)
        {
          const double e = form(full, u, v) - form(fd_h, u, v);
          err += e * e;
          norm += form(full, u, v) * form(full, u, v);
        }
      const double plane_err = std::sqrt(err / norm);
      if(is_powered)
      {
        worst_powered = (std::max)(worst_powered, (std::max)(gerr, plane_err));
        // The kernel's all-vertices call gives the same numbers.
        Vec3 g_all[3];
        Sym3 H_all[3];
        Triangle_element::all_powered_vertex_derivatives(x, mu, a, p, Triangle_element::shape_scale(x), g_all, H_all);
        all_vertices_differ = all_vertices_differ || !(g_all[k] == g) || !(H_all[k] == H);
      }
      else
      {
        worst_plane = (std::max)(worst_plane, plane_err);
        // The exact Hessian: add the dropped terms along n n^T.
        const Vec3 l_k = x[(k + 2) % 3] - x[(k + 1) % 3];
        const double S = Triangle_element::sum_of_squared_edges(x), An = std::sqrt(squared_length(c));
        const double dropped = mu * (-(S / An) * squared_length(l_k) / (An * An)) +
                               (1 - mu) * (1.0 / a - a / (An * An)) * squared_length(l_k) / An;
        double exact[3][3], e2 = 0, n2 = 0;
        for(int r = 0; r < 3; ++r)
          for(int q = 0; q < 3; ++q)
          {
            exact[r][q] = full[r][q] + dropped * n[r] * n[q];
            e2 += (exact[r][q] - fd_h[r][q]) * (exact[r][q] - fd_h[r][q]);
            n2 += exact[r][q] * exact[r][q];
          }
        worst_exact = (std::max)(worst_exact, std::sqrt(e2 / n2));
      }
    }
  }
  CHECK_MSG(worst_gradient < 1e-5, "triangle: worst relative gradient error %.3g", worst_gradient);
  CHECK_MSG(worst_plane < 1e-5, "triangle: worst relative in-plane Hessian error %.3g", worst_plane);
  CHECK_MSG(worst_exact < 1e-5, "triangle: worst relative exact Hessian error %.3g", worst_exact);
  CHECK_MSG(worst_powered < 1e-5, "triangle: worst relative powered derivative error %.3g", worst_powered);
  CHECK_MSG(!all_vertices_differ, "triangle: all-vertex derivatives differ from the one-vertex ones");
}

// The equilateral triangle: energies 2 sqrt(3) and 2, a critical point of
// the angle energy; the tangential Hessian is positive definite in the plane.
static void test_triangle_energy_basics()
{
  Vec3 x[4] = {Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{0.5, std::sqrt(3.0) / 2, 0}, Vec3{0, 0, 1}};
  CHECK(std::abs(Triangle_element::energy(x, 1.0, 1.0) - 2 * std::sqrt(3.0)) < 1e-12);
  CHECK(std::abs(Triangle_element::energy(x, 0.0, Triangle_element::size(x)) - 2.0) < 1e-12);
  CHECK(std::abs(Triangle_element::size(x) - Triangle_element::measure_of_regular(1.0)) < 1e-12);
  double worst_gradient = 0;
  for(int k = 0; k < 3; ++k)
  {
    Vec3 g{0, 0, 0};
    Sym3 H{};
    Triangle_element::add_vertex_derivatives(x, k, 1.0, 1.0, g, H);
    worst_gradient = (std::max)(worst_gradient, std::sqrt(squared_length(g)));
  }
  CHECK(worst_gradient < 1e-12);
  // Flipped against the reference: invalid, infinite energy.
  Vec3 flipped[4] = {x[0], x[2], x[1], x[3]};
  CHECK(Triangle_element::signed_measure(flipped) < 0);
  CHECK(!Triangle_element::is_positive_exact(flipped));
  CHECK(std::isinf(Triangle_element::energy(flipped, 1.0, 1.0)));
  int not_pd = 0;
  for(int trial = 0; trial < 20000; ++trial)
  {
    Vec3 y[4];
    random_triangle(y);
    const double mu = uniform(0, 1), A = Triangle_element::size(y);
    const Vec3 c = Triangle_element::area_vector(y), n = (1.0 / A) * c;
    Vec3 t1 = y[1] - y[0];
    t1 = (1.0 / std::sqrt(squared_length(t1))) * t1;
    const Vec3 t2 = cross(n, t1);
    for(int k = 0; k < 3; ++k)
    {
      Vec3 g{0, 0, 0};
      Sym3 H{};
      Triangle_element::add_vertex_derivatives(y, k, mu, A * uniform(0.3, 3.0), g, H);
      const double h11 = dot(t1, multiply(H, t1)), h12 = dot(t1, multiply(H, t2)), h22 = dot(t2, multiply(H, t2));
      if(!(h11 > 0 && h11 * h22 - h12 * h12 > 0)) ++not_pd;
    }
  }
  CHECK_MSG(not_pd == 0, "%d tangential triangle Hessians not positive definite in the plane", not_pd);
}

// max_step for triangles: the signed area along the reference stays above
// keep times its start all along the step, and the bound is tight.
static void test_triangle_max_step()
{
  int violations = 0, not_tight = 0, limited = 0;
  const double keep = 0.1;
  for(int trial = 0; trial < 5000; ++trial)
  {
    Vec3 x[4], d[4];
    random_triangle(x);
    const double amplitude = uniform(0.01, 2.0);
    for(int k = 0; k < 3; ++k) d[k] = Vec3{uniform(-amplitude, amplitude), uniform(-amplitude, amplitude), uniform(-amplitude, amplitude)};
    d[3] = Vec3{0, 0, 0};
    const double A0 = Triangle_element::signed_measure(x);
    const double t = Triangle_element::max_step(x, d, keep);
    for(int i = 1; i <= 100; ++i)
    {
      const double s = t * i / 100.0;
      Vec3 y[4] = {x[0] + s * d[0], x[1] + s * d[1], x[2] + s * d[2], x[3]};
      if(!(Triangle_element::signed_measure(y) > keep * A0 * (1 - 1e-9))) { ++violations; break; }
    }
    if(t < 1)
    {
      ++limited;
      const double s = (std::min)(1.0, t * 1.001 + 1e-9);
      Vec3 y[4] = {x[0] + s * d[0], x[1] + s * d[1], x[2] + s * d[2], x[3]};
      if(Triangle_element::signed_measure(y) > keep * A0 * 1.001) ++not_tight;
    }
  }
  CHECK_MSG(violations == 0, "%d triangle steps lose too much area", violations);
  CHECK_MSG(not_tight == 0, "%d triangle step bounds are not tight", not_tight);
  CHECK(limited > 100);
}

static void test_positive_cbrt()
{
  double worst = 0;
  for(int i = 0; i < 100000; ++i)
  {
    const double x = std::pow(10.0, uniform(-200, 200));
    worst = (std::max)(worst, std::abs(VMO::internal::positive_cbrt(x) - std::cbrt(x)) / std::cbrt(x));
  }
  CHECK_MSG(worst < 1e-14, "positive_cbrt relative error %.3g", worst);
}

// A lattice of n^3 cubes, each split into six tetrahedra around a diagonal,
// with interior vertices jittered (keeping every tetrahedron valid).
struct Lattice
{
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<int, 4>> tets;
};

// Tries up to `attempts` positions `propose(p)` for vertex v, keeping the
// first with which its tetrahedra stay positive, else `original`.
template <class Propose>
static void move_keeping_valid(Lattice& m, std::size_t v, const std::array<double, 3>& original, int attempts,
                               const Propose& propose)
{
  for(int attempt = 0; attempt < attempts; ++attempt)
  {
    propose(m.points[v]);
    bool ok = true;
    for(const auto& t : m.tets)
      if(std::find(t.begin(), t.end(), int(v)) != t.end())
      {
        const Vec3 x[4] = {m.points[t[0]], m.points[t[1]], m.points[t[2]], m.points[t[3]]};
        ok = ok && Tetrahedron_element::is_positive_exact(x);
      }
    if(ok) return;
    m.points[v] = original;
  }
}

static Lattice jittered_lattice(int n, double jitter)
{
  Lattice m;
  auto id = [n](int i, int j, int k) { return (i * (n + 1) + j) * (n + 1) + k; };
  for(int i = 0; i <= n; ++i)
    for(int j = 0; j <= n; ++j)
      for(int k = 0; k <= n; ++k) m.points.push_back({double(i), double(j), double(k)});
  static const int paths[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for(int i = 0; i < n; ++i)
    for(int j = 0; j < n; ++j)
      for(int k = 0; k < n; ++k)
        for(const auto& path : paths)
        {
          int c[3] = {i, j, k};
          std::array<int, 4> t;
          t[0] = id(c[0], c[1], c[2]);
          for(int s = 0; s < 3; ++s) { ++c[path[s]]; t[s + 1] = id(c[0], c[1], c[2]); }
          const Vec3 x[4] = {m.points[t[0]], m.points[t[1]], m.points[t[2]], m.points[t[3]]};
          if(Tetrahedron_element::signed_measure(x) < 0) std::swap(t[2], t[3]);
          m.tets.push_back(t);
        }
  const auto original = m.points;
  const std::vector<bool> boundary = VMO::boundary_vertices(m.points.size(), m.tets);
  for(std::size_t v = 0; v < m.points.size(); ++v)
  {
    if(boundary[v]) continue;
    move_keeping_valid(m, v, original[v], 50, [&](std::array<double, 3>& p) {
      for(int c = 0; c < 3; ++c) p[c] = original[v][c] + uniform(-jitter, jitter);
    });
  }
  return m;
}

static std::size_t count_invalid(const Lattice& m)
{
  std::size_t bad = 0;
  for(const auto& t : m.tets)
  {
    const Vec3 x[4] = {m.points[t[0]], m.points[t[1]], m.points[t[2]], m.points[t[3]]};
    if(!Tetrahedron_element::is_positive_exact(x)) ++bad;
  }
  return bad;
}

static void test_lattice_optimization()
{
  for(double mu : {1.0, 0.5})
  {
    Lattice m = jittered_lattice(8, 0.45);
    CHECK(count_invalid(m) == 0);
    const auto before = VMO::tetrahedral_mesh_quality(m.points, m.tets);
    const std::vector<bool> boundary = VMO::boundary_vertices(m.points.size(), m.tets);
    const auto start = m.points;
    std::vector<double> min_angles;
    const VMO::Optimization_result r = VMO::optimize_tetrahedral_mesh(
      m.points, m.tets,
      VMO::parameters::mu(mu).convergence_tolerance(0.0).number_of_iterations(15));
    const auto after = VMO::tetrahedral_mesh_quality(m.points, m.tets);
    CHECK(count_invalid(m) == 0);
    CHECK(r.code == CGAL::MAX_ITERATION_NUMBER_REACHED);
    CHECK(r.history.size() == 16);
    bool boundary_kept = true;
    for(std::size_t v = 0; v < m.points.size(); ++v)
      if(boundary[v] && m.points[v] != start[v]) boundary_kept = false;
    CHECK(boundary_kept);
    CHECK_MSG(after.min_dihedral_angle > before.min_dihedral_angle + 5, "mu %.1f: min dihedral %.2f -> %.2f", mu,
              before.min_dihedral_angle, after.min_dihedral_angle);
    CHECK_MSG(after.max_dihedral_angle < before.max_dihedral_angle - 5, "mu %.1f: max dihedral %.2f -> %.2f", mu,
              before.max_dihedral_angle, after.max_dihedral_angle);
    CHECK(after.mean_inverse_mean_ratio < before.mean_inverse_mean_ratio);
    bool guard_held = true;
    for(std::size_t i = 1; i < r.history.size(); ++i)
      if(r.history[i].min_angle < r.history[i - 1].min_angle || r.history[i].max_angle > r.history[i - 1].max_angle)
        guard_held = false;
    CHECK(guard_held);
    if(mu == 1.0)
    {
      bool energy_decreased = r.history.back().energy < r.history.front().energy;
      CHECK(energy_decreased);
    }
  }
}

// Sliding boundary on a cube: vertices inside a face slide in its plane,
// vertices on the cube's edges (features at 90 degrees) slide along them,
// corners stay, the volume is kept.
static void test_sliding_boundary_on_a_cube()
{
  const int n = 6;
  Lattice m = jittered_lattice(n, 0.4);
  // Jitter the vertices inside each face within the face plane.
  auto on_face = [n](double c) { return c == 0.0 || c == double(n); };
  for(auto& p : m.points)
  {
    int faces = 0;
    for(int c = 0; c < 3; ++c) faces += on_face(p[c]);
    if(faces != 1) continue;
    const std::array<double, 3> before = p;
    for(int c = 0; c < 3; ++c)
      if(!on_face(before[c])) p[c] += uniform(-0.3, 0.3);
    bool ok = true;
    for(const auto& t : m.tets)
    {
      const Vec3 x[4] = {m.points[t[0]], m.points[t[1]], m.points[t[2]], m.points[t[3]]};
      ok = ok && Tetrahedron_element::is_positive_exact(x);
    }
    if(!ok) p = before;
  }
  const auto start = m.points;
  Lattice fixed = m;
  VMO::optimize_tetrahedral_mesh(fixed.points, fixed.tets, CGAL::parameters::number_of_iterations(10));
  const VMO::Optimization_result r = VMO::optimize_tetrahedral_mesh(
    m.points, m.tets, VMO::parameters::fixed_boundary(false).number_of_iterations(10));
  CHECK(count_invalid(m) == 0);
  CHECK(r.max_distance_to_input_boundary < 1e-12);
  bool in_plane = true, on_edge = true, corners_kept = true, face_vertices_moved = false, edge_vertices_moved = false;
  for(std::size_t v = 0; v < m.points.size(); ++v)
  {
    int faces = 0;
    for(int c = 0; c < 3; ++c) faces += on_face(start[v][c]);
    if(faces == 3 && m.points[v] != start[v]) corners_kept = false;
    if(faces == 0) continue;
    // The coordinates that put v on the cube's faces stay exactly.
    for(int c = 0; c < 3; ++c)
      if(on_face(start[v][c]) && m.points[v][c] != start[v][c]) (faces == 1 ? in_plane : on_edge) = false;
    if(faces == 1 && m.points[v] != start[v]) face_vertices_moved = true;
    if(faces == 2 && m.points[v] != start[v]) edge_vertices_moved = true;
  }
  CHECK(in_plane);
  CHECK(on_edge);
  CHECK(corners_kept);
  CHECK(face_vertices_moved);
  CHECK(edge_vertices_moved);
  CHECK(r.surface_vertices > 0 && r.curve_vertices > 0 && r.fixed_vertices >= 8);
  CHECK(r.subdomain_volumes.size() == 1 && r.max_relative_volume_change() < 1e-12);
  const auto q_fixed = VMO::tetrahedral_mesh_quality(fixed.points, fixed.tets);
  const auto q_slide = VMO::tetrahedral_mesh_quality(m.points, m.tets);
  CHECK_MSG(q_slide.min_dihedral_angle > q_fixed.min_dihedral_angle, "min dihedral: fixed %.2f, sliding %.2f",
            q_fixed.min_dihedral_angle, q_slide.min_dihedral_angle);
  // Polishing (Newton steps, compass search where they fail) raises the
  // smallest angle; the largest, here far from its 165 degree threshold, may
  // differ a little (another trajectory).
  Lattice plain{start, m.tets};
  VMO::optimize_tetrahedral_mesh(plain.points, plain.tets,
                                 VMO::parameters::fixed_boundary(false).polish_worst_elements(false).number_of_iterations(10));
  const auto q_plain = VMO::tetrahedral_mesh_quality(plain.points, plain.tets);
  CHECK_MSG(q_slide.min_dihedral_angle > q_plain.min_dihedral_angle && q_slide.max_dihedral_angle < q_plain.max_dihedral_angle + 3,
            "without polishing %.2f / %.2f, with %.2f / %.2f", q_plain.min_dihedral_angle, q_plain.max_dihedral_angle,
            q_slide.min_dihedral_angle, q_slide.max_dihedral_angle);
}

// A flat cap on a plane face: on a 4 x 4 x 4 lattice, the tetrahedron of a
// square of the top face (its diagonal b-d lifted by 1e-6 above the
// lattice's a-c, so that it is positive) turns the square's two triangles
// inside. Sliding keeps its four vertices on the plane, so the front end
// hands it to the kernel as a cap kept flat; with the guard and without it,
// the cap keeps at least its own smallest angle and no tetrahedron is
// inverted.
// A time limit that has passed when the set-up ends stops the run before
// its first measure: nothing moves, no iteration is reported (the callback
// never runs), and the result says the set-up was cut.
static void test_time_limit_in_set_up()
{
  Lattice m = jittered_lattice(4, 0.4);
  const auto start = m.points;
  int calls = 0;
  std::function<bool(const VMO::Iteration_report&)> count = [&calls](const VMO::Iteration_report&) { return ++calls > 0; };
  for(bool fixed : {true, false})
  {
    m.points = start;
    calls = 0;
    const VMO::Optimization_result r = VMO::optimize_tetrahedral_mesh(
      m.points, m.tets,
      VMO::parameters::iteration_callback(count).fixed_boundary(fixed).maximum_running_time(1e-12));
    CHECK(r.code == CGAL::TIME_LIMIT_REACHED);
    CHECK(r.time_limit_in_set_up);
    CHECK(r.history.empty());
    CHECK(calls == 0);
    CHECK(m.points == start);
  }
  // A limit that leaves time for the set-up is not a set-up cut.
  m.points = start;
  const VMO::Optimization_result r =
    VMO::optimize_tetrahedral_mesh(m.points, m.tets, CGAL::parameters::maximum_running_time(1000.0).number_of_iterations(2));
  CHECK(!r.time_limit_in_set_up && r.history.size() == 3);
}

static void test_flat_cap_on_a_plane_face()
{
  for(bool guard : {true, false})
  {
    const int n = 4;
    Lattice m = jittered_lattice(n, 0.3);
    auto id = [n](int i, int j, int k) { return (i * (n + 1) + j) * (n + 1) + k; };
    const int a = id(1, 1, n), b = id(2, 1, n), c = id(2, 2, n), d = id(1, 2, n);
    m.points[d][2] += 1e-6;
    std::array<int, 4> cap{a, b, c, d};
    auto cap_points = [&](const Lattice& l, Vec3* x) {
      for(int k = 0; k < 4; ++k) x[k] = l.points[cap[k]];
    };
    Vec3 x[4];
    cap_points(m, x);
    if(Tetrahedron_element::signed_measure(x) < 0) std::swap(cap[2], cap[3]);
    m.tets.push_back(cap);
    CHECK(count_invalid(m) == 0);
    cap_points(m, x);
    const double before = smallest_dihedral_angle(x);
    const VMO::Optimization_result r = VMO::optimize_tetrahedral_mesh(
      m.points, m.tets, VMO::parameters::fixed_boundary(false).worst_element_guard(guard).number_of_iterations(10));
    CHECK_MSG(r.caps_kept_flat == 1, "guard %d: %zu caps kept flat", int(guard), r.caps_kept_flat);
    CHECK(count_invalid(m) == 0);
    cap_points(m, x);
    const double after = smallest_dihedral_angle(x);
    CHECK_MSG(after >= before, "guard %d: the flat cap's smallest angle %.3g -> %.3g degrees", int(guard),
              before * 180 / 3.14159265358979323846, after * 180 / 3.14159265358979323846);
    // On the input surface, which is the plane z = n but for the faces at d.
    CHECK(r.max_distance_to_input_boundary < 1e-12);
    bool near_plane = true;
    for(int v : cap) near_plane = near_plane && std::abs(m.points[v][2] - n) <= 1.5e-6;
    CHECK(near_plane);
  }
}

// The edge polishing moves as a whole: a sliver's diagonal, an edge at a
// cap's apex, the edge opposite a triangle's obtuse angle.
static void test_largest_angle_edge()
{
  auto edge_of = [](const Vec3* x, bool tetrahedron) {
    int a = -1, b = -1;
    if(tetrahedron) Tetrahedron_element::largest_angle_edge(x, a, b);
    else Triangle_element::largest_angle_edge(x, a, b);
    return std::make_pair((std::min)(a, b), (std::max)(a, b));
  };
  const Vec3 sliver[4] = {{0, 0, 0}, {1, 1, 0}, {1, 0, 0.1}, {0, 1, 0.1}};
  const auto s = edge_of(sliver, true);
  CHECK_MSG(s == std::make_pair(0, 1) || s == std::make_pair(2, 3), "sliver edge (%d, %d)", s.first, s.second);
  const Vec3 cap[4] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.3, 0.3, 0.05}};
  const auto c = edge_of(cap, true);
  CHECK_MSG(c.second == 3, "cap edge (%d, %d)", c.first, c.second);
  const Vec3 obtuse[4] = {{0, 0, 0}, {2, 0, 0}, {1, 0.2, 0}, {0, 0, 1}};
  CHECK(edge_of(obtuse, false) == std::make_pair(0, 1));
}

// The 3x3 symmetric eigen-solver behind the normal tensor: A v = lambda v,
// unit vectors, decreasing values.
static void test_symmetric_eigen()
{
  double worst = 0;
  bool ordered = true;
  for(int trial = 0; trial < 200; ++trial)
  {
    Sym3 a{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
    if(trial % 3 == 0) a = Sym3{0, 0, 0, 0, 0, 0}, add_outer(a, 1.0, Vec3{uniform(-1, 1), uniform(-1, 1), 1}); // rank 1
    double lambda[3];
    Vec3 v[3];
    symmetric_eigen(a, lambda, v);
    ordered = ordered && lambda[0] >= lambda[1] && lambda[1] >= lambda[2];
    for(int i = 0; i < 3; ++i)
    {
      const Vec3 r = multiply(a, v[i]) - lambda[i] * v[i];
      worst = std::max({worst, std::sqrt(squared_length(r)), std::abs(squared_length(v[i]) - 1)});
    }
  }
  CHECK(ordered);
  CHECK_MSG(worst < 1e-10, "eigen residual %g", worst);
}

// Vertex classes on a cone: a steep apex is a corner by the normal tensor
// even though no edge is sharp (or, with a cone-tip tolerance, a surface
// vertex whose moves are bounded); a flat apex is a surface vertex; the
// border of the open cone is a feature curve.
static void test_boundary_classes_on_a_cone()
{
  for(double height : {1.0, 0.15})
  {
    const int sides = 16;
    std::vector<Vec3> points{{0, 0, height}};
    Boundary_description d;
    for(int i = 0; i < sides; ++i)
    {
      const double a = 2 * 3.14159265358979323846 * i / sides;
      points.push_back({std::cos(a), std::sin(a), 0});
      d.faces.push_back({0, std::uint32_t(1 + i), std::uint32_t(1 + (i + 1) % sides)});
    }
    std::vector<std::uint8_t> motion(points.size(), 3);
    Boundary_geometry g(points, d, motion);
    CHECK(g.vertex_class(0) == (height > 0.5 ? Boundary_geometry::CORNER : Boundary_geometry::SURFACE));
    CHECK(motion[0] == (height > 0.5 ? 0 : 2));
    bool ring_on_curve = true;
    for(int i = 1; i <= sides; ++i) ring_on_curve = ring_on_curve && g.vertex_class(i) == Boundary_geometry::CURVE && motion[i] == 1;
    CHECK(ring_on_curve);
    CHECK(g.number_of_curves() == 1);
    // A ring vertex projects back onto the ring's polyline, with its tangent.
    Vec3 frame;
    const Vec3 q = g.closest_point(1, Vec3{1.2, 0.05, 0.3}, frame);
    CHECK(std::abs(q[2]) < 1e-15 && std::abs(frame[2]) < 1e-15 && std::abs(squared_length(frame) - 1) < 1e-12);
    if(height < 0.5) continue;
    // With a cone-tip tolerance the steep apex slides on the cone, as far
    // as its star stays within the bound: a move down one side (to a point
    // of the cone) is refused with a tight bound and kept with a loose one.
    for(double tolerance : {0.001, 10.0})
    {
      Boundary_description tip = d;
      tip.cone_tip_tolerance = tolerance;
      std::vector<std::uint8_t> tip_motion(points.size(), 3);
      Boundary_geometry h(points, tip, tip_motion);
      CHECK(h.vertex_class(0) == Boundary_geometry::SURFACE && tip_motion[0] == 2);
      const Vec3 down{0.3, 0.0, 0.7}; // on the side of the cone (radius 1 - z)
      const Vec3 moved = h.project(0, down, frame);
      if(tolerance < 1) CHECK(moved == points[0]);
      else CHECK_MSG(squared_length(moved - down) < 1e-4, "apex at (%g, %g, %g)", moved[0], moved[1], moved[2]);
    }
  }
}

// A sharp crease that fades out: the open surface z = a(x) |y| on a 9 x 5
// grid, a(x) = 2 - 0.45 x down to 0.1, so the faces across the line y = 0
// turn by 2 atan(a): 127 degrees at x = 0, 66 at x = 3, 23 at x = 4. The
// angle alone finds the crease from the border to (3, 0), which ends it: a
// corner, unless cone tips and detected corners slide (as on tetrahedral
// meshes); then it slides like a cone tip. Marked, the crease keeps its end
// a corner; its end on the border stays a corner in any case.
static void test_corner_of_a_detected_crease()
{
  std::vector<Vec3> points;
  for(int x = 0; x <= 8; ++x)
    for(int y = -2; y <= 2; ++y) points.push_back({double(x), double(y), (std::max)(0.1, 2 - 0.45 * x) * std::abs(double(y))});
  auto index = [](int x, int y) { return std::uint32_t(5 * x + y + 2); };
  Boundary_description d;
  for(int x = 0; x < 8; ++x)
    for(int y = -2; y < 2; ++y)
    {
      d.faces.push_back({index(x, y), index(x + 1, y), index(x + 1, y + 1)});
      d.faces.push_back({index(x, y), index(x + 1, y + 1), index(x, y + 1)});
    }
  const std::uint32_t end = index(3, 0), middle = index(1, 0), on_border = index(0, 0);
  // Modes: no cone-tip tolerance; one, with slide_detected_corners; the
  // same with the crease marked; a tolerance without slide_detected_corners.
  for(int mode = 0; mode < 4; ++mode)
  {
    Boundary_description e = d;
    if(mode > 0) e.cone_tip_tolerance = 0.05;
    e.slide_detected_corners = mode == 1 || mode == 2;
    if(mode == 2) e.marked_edges = {{index(0, 0), index(1, 0)}, {index(1, 0), index(2, 0)}, {index(2, 0), index(3, 0)}};
    std::vector<std::uint8_t> motion(points.size(), 3);
    Boundary_geometry g(points, e, motion);
    const auto expected = mode == 1 ? Boundary_geometry::SURFACE : Boundary_geometry::CORNER;
    CHECK_MSG(g.vertex_class(end) == expected, "mode %d: the crease's end has class %d", mode, int(g.vertex_class(end)));
    CHECK_MSG(g.vertex_class(middle) == Boundary_geometry::CURVE, "mode %d: class %d", mode, int(g.vertex_class(middle)));
    CHECK(g.vertex_class(on_border) == Boundary_geometry::CORNER);
    CHECK(motion[end] == (mode == 1 ? 2 : 0));
  }
}

// Caps the boundary keeps flat, on a 7 x 7 grid z = k x^2 whose squares
// are split along a diagonal: the tetrahedron of a square's four corners
// has its two triangles on the surface (a cap). On the plane (k = 0) a
// cap inside the grid and one on its border (two curve vertices, their
// curve in the plane) are kept flat; bent (k = 0.05: the faces turn by
// about 5.7 degrees per column) neither is, nor is a flat tetrahedron with
// a vertex off the surface, nor any cap once vertices may leave the surface.
// With one corner of the inner cap lifted by 5e-4 (its faces still within
// 0.03 degrees of the plane, the cap's smallest angle 0.04 degrees: thick
// enough to be raised), only the border cap is kept flat.
static void test_caps_kept_flat()
{
  auto index = [](int x, int y) { return std::uint32_t(7 * x + y); };
  const std::vector<std::array<std::uint32_t, 4>> tets{{index(3, 3), index(4, 3), index(4, 4), index(3, 4)},
                                                       {index(0, 3), index(1, 3), index(1, 4), index(0, 4)},
                                                       {index(3, 3), index(4, 3), index(4, 4), 49}};
  const std::vector<std::uint32_t> caps{0, 1, 2};
  for(double k : {0.0, 0.05})
    for(double tolerance : {0.0, 0.01})
      for(double lift : {0.0, 5e-4})
      {
        std::vector<Vec3> points;
        for(int x = 0; x < 7; ++x)
          for(int y = 0; y < 7; ++y) points.push_back({double(x), double(y), k * x * x});
        points[index(4, 4)][2] += lift;
        points.push_back({3.5, 3.5, 0.0}); // 49: a vertex inside, not on the surface
        Boundary_description d;
        for(int x = 0; x < 6; ++x)
          for(int y = 0; y < 6; ++y)
          {
            d.faces.push_back({index(x, y), index(x + 1, y), index(x + 1, y + 1)});
            d.faces.push_back({index(x, y), index(x + 1, y + 1), index(x, y + 1)});
          }
        d.surface_tolerance = tolerance;
        std::vector<std::uint8_t> motion(points.size(), 3);
        Boundary_geometry g(points, d, motion);
        CHECK(g.vertex_class(index(0, 3)) == Boundary_geometry::CURVE);
        const std::vector<std::uint32_t> flat = g.caps_kept_flat(tets, caps);
        std::vector<std::uint32_t> expected;
        if(k == 0 && tolerance == 0) expected = lift == 0 ? std::vector<std::uint32_t>{0, 1} : std::vector<std::uint32_t>{1};
        CHECK_MSG(flat == expected, "k %g, tolerance %g, lift %g: %zu caps kept flat", k, tolerance, lift, flat.size());
      }
}

// A flat cap abcd (a, b lifted by 0.05 over the plane of cd: 172 degrees
// at ab) on two tetrahedra acde and bcde: with remove_boundary_caps(170) it
// leaves the energy, and the boundary takes acd and bcd for abc and abd;
// with the default volume tolerance (0.1%) its volume (5% of the mesh) may
// not go, and nothing is taken.
static void test_flat_cap_removed()
{
  const double lift = 0.05;
  const std::vector<std::array<double, 3>> start{{0, 0, lift}, {1, 1, lift}, {1, 0, 0}, {0, 1, 0}, {0.5, 0.5, -1}};
  std::vector<std::array<std::uint32_t, 4>> tets{{0, 1, 2, 3}, {0, 2, 3, 4}, {1, 2, 3, 4}};
  for(auto& t : tets)
  {
    Vec3 p[4];
    for(int k = 0; k < 4; ++k) p[k] = Vec3{start[t[k]][0], start[t[k]][1], start[t[k]][2]};
    if(!VMO::internal::Tetrahedron_element::is_positive_exact(p)) std::swap(t[2], t[3]);
  }
  const Vec3 a{0, 0, lift}, b{1, 1, lift}, c{1, 0, 0}, d{0, 1, 0};
  const double angle = VMO::internal::dihedral_angle_at(a, b, c, d);
  CHECK_MSG(angle > 170 && angle < 175, "the cap's angle at ab is %g", angle);
  for(double tolerance : {1.0, 1e-3})
  {
    std::vector<std::array<double, 3>> points = start;
    const VMO::Optimization_result r = VMO::optimize_tetrahedral_mesh(
      points, tets,
      VMO::parameters::fixed_boundary(false).remove_boundary_caps(170.0).volume_tolerance(tolerance).number_of_iterations(3));
    if(tolerance == 1.0) CHECK_MSG(r.removed_caps == std::vector<std::size_t>{0}, "%zu caps removed", r.removed_caps.size());
    else CHECK_MSG(r.removed_caps.empty(), "%zu caps removed within the volume bound", r.removed_caps.size());
    for(const auto& t : tets) // the cap too: the kernel keeps it valid
    {
      Vec3 p[4];
      for(int k = 0; k < 4; ++k) p[k] = Vec3{points[t[k]][0], points[t[k]][1], points[t[k]][2]};
      CHECK(VMO::internal::Tetrahedron_element::is_positive_exact(p));
    }
    CHECK(r.max_distance_to_input_boundary < 1e-12);
  }
  // The rule at cd, called directly: the cap's angle there is about 172
  // degrees too; a bound above it keeps the cap.
  {
    std::vector<Vec3> p;
    for(const auto& q : start) p.push_back(Vec3{q[0], q[1], q[2]});
    const double at_cd = VMO::internal::dihedral_angle_at(c, d, a, b);
    for(double far : {120.0, at_cd + 1})
    {
      std::vector<std::array<std::uint32_t, 3>> f = VMO::internal::surface_faces(tets);
      std::vector<long long> none;
      const auto taken = VMO::internal::removable_caps(p, tets, tets.size(), f, none, {}, {}, {1e300}, 170.0, far);
      CHECK_MSG(taken.size() == (far == 120.0 ? 1u : 0u), "bound %g at cd (%g there): %zu caps taken", far, at_cd,
                taken.size());
    }
  }
  // The boundary after the removal: the faces of each of the two others that
  // are not on cde, oriented outwards like the input's.
  std::vector<std::array<std::uint32_t, 3>> faces = VMO::internal::surface_faces(tets);
  std::vector<long long> labels(faces.size(), 7);
  VMO::internal::boundary_without_caps(tets, {0}, faces, labels);
  const std::vector<std::array<std::uint32_t, 4>> rest{tets[1], tets[2]};
  std::vector<std::array<std::uint32_t, 3>> expected = VMO::internal::surface_faces(rest);
  auto canonical = [](std::vector<std::array<std::uint32_t, 3>> f) { // same cycle, smallest first
    for(auto& t : f) std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    std::sort(f.begin(), f.end());
    return f;
  };
  CHECK(canonical(faces) == canonical(expected));
  CHECK(labels == std::vector<long long>(6, 7));
  // Inward input faces stay inward.
  for(auto& f : faces) std::swap(f[1], f[2]);
  std::vector<std::array<std::uint32_t, 3>> inward = VMO::internal::surface_faces(tets);
  for(auto& f : inward) std::swap(f[1], f[2]);
  std::vector<long long> none;
  VMO::internal::boundary_without_caps(tets, {0}, inward, none);
  CHECK(canonical(inward) == canonical(faces));
}

// A unit cube with a low pyramid on top (apex 8 at height 1.1), its faces
// oriented outwards, and a volume tolerance of 0.1%.
static void cube_with_pyramid(std::vector<Vec3>& points, Boundary_description& d)
{
  points.clear();
  for(int i = 0; i < 8; ++i) points.push_back({double(i & 1), double((i >> 1) & 1), double((i >> 2) & 1)});
  points.push_back({0.5, 0.5, 1.1});
  d.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 8}, {5, 7, 8}, {7, 6, 8}, {6, 4, 8}, {0, 1, 5}, {0, 5, 4},
             {2, 7, 3}, {2, 6, 7}, {0, 4, 6}, {0, 6, 2}, {1, 7, 5}, {1, 3, 7}};
  d.volume_tolerance = 1e-3;
}

static double enclosed_volume(const std::vector<Vec3>& points, const Boundary_description& d)
{
  double v = 0;
  for(const auto& f : d.faces) v += dot(points[f[0]], cross(points[f[1]], points[f[2]])) / 6;
  return v;
}

// The volume budget: a unit cube with a low pyramid on top, whose apex (a
// surface vertex) is asked to slide down one of its faces, which cuts the
// pyramid. Its own share of the budget (by area) does not let it go 2% of
// the way; once the budget is shared out to it alone it does, and however
// often it asks, the enclosed volume never changes by more than the whole
// allowance.
// A non-finite trial position is no move: the projection returns the
// vertex's own place (finite, on the input) instead of handing NaN to the
// closest-point query.
static void test_projection_of_a_non_finite_trial()
{
  std::vector<Vec3> points;
  Boundary_description d;
  cube_with_pyramid(points, d);
  std::vector<std::uint8_t> motion(points.size(), 3);
  Boundary_geometry g(points, d, motion);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for(const Vec3& trial : {Vec3{nan, 0.5, 1.0}, Vec3{0.5, inf, 1.0}, Vec3{0.5, 0.5, -inf}})
  {
    Vec3 frame{0, 0, 0};
    const Vec3 q = g.project(8, trial, frame);
    CHECK_MSG(squared_length(q - points[8]) < 1e-24 && std::isfinite(frame[0]) && std::isfinite(frame[1]) &&
                std::isfinite(frame[2]),
              "a non-finite trial went to (%g, %g, %g)", q[0], q[1], q[2]);
  }
}

static void test_volume_budget_shared_again()
{
  std::vector<Vec3> points;
  Boundary_description d;
  cube_with_pyramid(points, d);
  auto volume = [&] { return enclosed_volume(points, d); };
  const double start_volume = volume(), allowance = d.volume_tolerance * start_volume;
  CHECK(std::abs(start_volume - (1 + 0.1 / 3)) < 1e-12);
  std::vector<std::uint8_t> motion(points.size(), 3);
  Boundary_geometry g(points, d, motion);
  CHECK(g.vertex_class(8) == Boundary_geometry::SURFACE);
  CHECK(g.bounded_volumes().size() == 1 && std::abs(g.bounded_volumes()[0] - start_volume) < 1e-12);
  const Vec3 apex = points[8], down{0.75, 0.5, 1.05}; // on the face (5, 7, 8)
  // 2% of the way down: a volume change of about a third of the allowance.
  const Vec3 short_way = apex + 0.02 * (down - apex);
  Vec3 frame;
  const Vec3 own_share = g.project(8, short_way, frame);
  CHECK_MSG(squared_length(own_share - short_way) > 1e-8, "went the whole way on its own share");
  std::vector<float> only_apex(points.size(), 0.0f);
  only_apex[8] = 1;
  g.share_budget(only_apex);
  const Vec3 shared = g.project(8, short_way, frame);
  g.accept(8, shared);
  points[8] = shared;
  CHECK_MSG(squared_length(shared - short_way) < 1e-20, "moved to (%g, %g, %g) with the whole budget", shared[0], shared[1],
            shared[2]);
  bool within = std::abs(volume() - start_volume) <= allowance * (1 + 1e-9);
  // `times` shares, each followed by a move of the apex towards `target`.
  auto head_for = [&](const Vec3& target, int times) {
    for(int i = 0; i < times; ++i)
    {
      g.share_budget(only_apex);
      points[8] = g.project(8, target, frame);
      g.accept(8, points[8]);
      within = within && std::abs(volume() - start_volume) <= allowance * (1 + 1e-9);
    }
  };
  head_for(down, 40);
  CHECK_MSG(within, "volume change %g, allowance %g", std::abs(volume() - start_volume), allowance);
  // Each share hands out most of what is left: the apex gets close to the allowance.
  CHECK_MSG(std::abs(volume() - start_volume) > 0.99 * allowance, "volume change %g, allowance %g",
            std::abs(volume() - start_volume), allowance);
  // The allowance is a range around the start: having lost it all, the apex
  // may gain it back at once (the whole way up, almost twice the room a
  // bound on the size of the change left), and no more.
  const double low = volume();
  head_for(apex, 1);
  CHECK_MSG(volume() - low > 0.99 * allowance, "gained back %g of %g", volume() - low, allowance);
  CHECK_MSG(squared_length(points[8] - apex) < 1e-20, "stopped at (%g, %g, %g)", points[8][0], points[8][1], points[8][2]);
  head_for(Vec3{0.5, 0.75, 1.05}, 40); // on the face (7, 6, 8): going on loses volume again
  CHECK_MSG(within, "volume change %g, allowance %g", std::abs(volume() - start_volume), allowance);
}

// A search projects several trials and takes the best, not always the last:
// the budget commits the change of the move taken. On cube_with_pyramid,
// with the whole share (3/4 of the allowance) given to the apex, a trial
// that spends 0.6 of the allowance is taken after a later one that spends
// almost nothing was projected; asked to go as far again, the apex then has
// only 0.15 of the allowance left, and the volume stays within it.
// The volume budget goes first to the worst few tetrahedra, then to the other
// bad ones: four separate tetrahedra, each one flatter than the last, and a
// vertex shared by two takes the larger weight.
static void test_volume_budget_weights()
{
  std::vector<Vec3> points;
  std::vector<std::array<std::uint32_t, 4>> tets;
  // Apex height h over a right triangle: the lower, the smaller the angles.
  const double heights[4] = {0.9, 0.1, 0.05, 0.035};
  for(int t = 0; t < 4; ++t)
  {
    const double x = 3.0 * t;
    const std::uint32_t b = std::uint32_t(points.size());
    points.push_back({x, 0, 0});
    points.push_back({x + 1, 0, 0});
    points.push_back({x, 1, 0});
    points.push_back({x + 0.3, 0.3, heights[t]});
    tets.push_back({b, b + 1, b + 2, b + 3});
  }
  double min_angle[4];
  for(int t = 0; t < 4; ++t)
  {
    const std::vector<std::array<std::uint32_t, 4>> one(1, tets[t]);
    std::vector<std::array<double, 3>> p;
    for(const Vec3& q : points) p.push_back({q[0], q[1], q[2]});
    min_angle[t] = VMO::tetrahedral_mesh_quality(p, one).min_dihedral_angle;
  }
  // The set-up: good, bad, within 5 degrees of the worst, the worst.
  CHECK_MSG(min_angle[0] > 20 && min_angle[1] < 20 && min_angle[1] > min_angle[3] + 5 &&
              min_angle[2] < min_angle[3] + 5 && min_angle[2] > min_angle[3],
            "min angles %g %g %g %g", min_angle[0], min_angle[1], min_angle[2], min_angle[3]);
  std::vector<float> w = volume_budget_weights(points, tets, tets.size());
  const float expected[4] = {0.01f, 0.2f, 1.0f, 1.0f};
  for(int t = 0; t < 4; ++t)
    for(int k = 0; k < 4; ++k) CHECK_MSG(w[tets[t][k]] == expected[t], "tet %d vertex %d: weight %g", t, k, w[tets[t][k]]);
  // A regular tetrahedron on a corner of the worst one: that corner keeps 1.
  const std::uint32_t n = std::uint32_t(points.size());
  points.push_back({9, -1, -1});
  points.push_back({8, 0, -1});
  points.push_back({8, -1, 0});
  tets.push_back({tets[3][0], n, n + 1, n + 2});
  w = volume_budget_weights(points, tets, tets.size());
  CHECK(w[tets[3][0]] == 1.0f && w[n] == 0.01f && w[n + 1] == 0.01f && w[n + 2] == 0.01f);
  // Only the first `count` tetrahedra count (the others are not optimized).
  w = volume_budget_weights(points, tets, 2);
  CHECK(w[tets[1][0]] == 1.0f && w[tets[3][0]] == 0.01f);
}

static void test_volume_budget_commits_the_move_taken()
{
  std::vector<Vec3> points;
  Boundary_description d;
  cube_with_pyramid(points, d);
  auto volume = [&] { return enclosed_volume(points, d); };
  const double start_volume = volume(), allowance = d.volume_tolerance * start_volume;
  std::vector<std::uint8_t> motion(points.size(), 3);
  Boundary_geometry g(points, d, motion);
  std::vector<float> only_apex(points.size(), 0.0f);
  only_apex[8] = 1;
  g.share_budget(only_apex);
  // The volume is linear in the apex: the change per unit of the way down.
  const Vec3 apex = points[8], down{0.75, 0.5, 1.05};
  points[8] = down;
  const double per_unit = std::abs(volume() - start_volume);
  points[8] = apex;
  auto way_down = [&](double share_of_allowance) { return apex + (share_of_allowance * allowance / per_unit) * (down - apex); };
  Vec3 frame;
  const Vec3 taken = g.project(8, way_down(0.6), frame);
  const Vec3 later = g.project(8, way_down(0.01), frame);
  CHECK(squared_length(taken - way_down(0.6)) < 1e-20 && squared_length(later - way_down(0.01)) < 1e-20);
  points[8] = taken;
  g.accept(8, taken);
  points[8] = g.project(8, way_down(1.2), frame);
  g.accept(8, points[8]);
  const double change = std::abs(volume() - start_volume);
  CHECK_MSG(change <= Volume_budget::shared_fraction * allowance * (1 + 1e-9), "volume change %g, share %g", change,
            Volume_budget::shared_fraction * allowance);
  CHECK_MSG(change > 0.7 * allowance, "volume change %g: the apex stopped short of its share", change);
}

// Moves accepted one by one can together change the volume by more (their
// cross terms). On a square pyramid (apex down), opposite corners 0 and 2
// of the square each move along a direction that leaves the volume as it is
// when the other stays; together, they change it by 4/3 of the product of
// their lengths. Short moves' cross term fits in what the share kept back;
// long moves' does not, and the step is refused.
static void test_volume_budget_concurrent_cross_terms()
{
  const std::vector<Vec3> points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, -1}};
  const std::vector<std::array<std::uint32_t, 3>> faces = {{0, 1, 2}, {0, 2, 3}, {0, 4, 1}, {1, 4, 2}, {2, 4, 3}, {3, 4, 0}};
  const std::vector<std::uint32_t> subdomain(faces.size(), 0);
  auto volume_after = [&](const std::vector<Vec3>& moves) {
    std::vector<Vec3> q = points;
    for(std::size_t v = 0; v < q.size(); ++v) q[v] += moves[v];
    return Volume_budget(q, faces, subdomain, 1).volumes()[0];
  };
  const double v0 = 1.0 / 3, tolerance = 0.01;
  for(double length : {0.01, 0.1})
  {
    Volume_budget budget(points, faces, subdomain, tolerance);
    budget.share({});
    CHECK(std::abs(budget.volumes()[0] - v0) < 1e-12);
    std::vector<Vec3> moves(points.size(), Vec3{0, 0, 0}), only_0(moves), only_2(moves);
    moves[0] = only_0[0] = Vec3{length, length, 2 * length};
    moves[2] = only_2[2] = Vec3{length, length, -2 * length};
    CHECK(std::abs(volume_after(only_0) - v0) < 1e-15 && std::abs(volume_after(only_2) - v0) < 1e-15);
    CHECK(budget.record(0, points[0], points[0] + moves[0]));
    CHECK(budget.record(2, points[2], points[2] + moves[2]));
    const double cross_term = volume_after(moves) - v0;
    CHECK_MSG(std::abs(cross_term - 4 * length * length / 3) < 1e-12, "cross term %g", cross_term);
    const double kept_back = (1 - Volume_budget::shared_fraction) * tolerance * v0;
    CHECK((cross_term <= kept_back) == (length == 0.01));
    CHECK_MSG(budget.concurrent_step_fits(moves) == (length == 0.01), "length %g: cross term %g, kept back %g", length,
              cross_term, kept_back);
  }
}

// Each subdomain's volume is bounded, not just the total: a ball of
// subdomain 2 inside a cube of subdomain 1, both sliding (the ball's
// surface is an interface). With the bound lifted the ball's volume changes
// by more than the tolerance; with it, neither subdomain's does.
static void test_volume_bound_per_subdomain()
{
  const int n = 6;
  const Lattice start = jittered_lattice(n, 0.35);
  std::vector<int> label(start.tets.size());
  for(std::size_t t = 0; t < start.tets.size(); ++t)
  {
    Vec3 c{0, 0, 0};
    for(int v : start.tets[t]) c += 0.25 * start.points[v];
    label[t] = squared_length(c - Vec3{3, 3, 3}) < 2.2 * 2.2 ? 2 : 1;
  }
  auto run = [&](double tolerance, Lattice& m) {
    m = start;
    return VMO::optimize_tetrahedral_mesh(m.points, m.tets,
                                          VMO::parameters::fixed_boundary(false)
                                            .tetrahedron_subdomains(std::cref(label))
                                            .volume_tolerance(tolerance)
                                            .number_of_iterations(10));
  };
  Lattice free_run, bounded_run;
  const VMO::Optimization_result free_result = run(1e9, free_run), bounded = run(1e-4, bounded_run);
  CHECK(count_invalid(free_run) == 0 && count_invalid(bounded_run) == 0);
  CHECK(bounded.subdomain_volumes.size() == 2);
  CHECK_MSG(free_result.max_relative_volume_change() > 1e-3, "free run changed the volumes by only %g",
            free_result.max_relative_volume_change());
  for(const auto& s : bounded.subdomain_volumes)
    CHECK_MSG(std::abs(s.after - s.before) <= 1e-4 * s.before * (1 + 1e-9), "subdomain volume %g -> %g", s.before, s.after);
  std::printf("  per-subdomain volume bound: free %.3g%%, bounded %.3g%%\n", 100 * free_result.max_relative_volume_change(),
              100 * bounded.max_relative_volume_change());
}

// Two subdomains in a cube (x below and above the middle): the interface
// slides in its plane, each subdomain keeps its volume.
// The face matching used by the boundary and the volume bound (buckets by
// smallest vertex, sorted in parallel) against a plain reference: every face
// counted with a map. Tetrahedra shuffled and labelled at random.
static void test_face_matching_against_a_map()
{
  Lattice m = jittered_lattice(5, 0.3);
  std::shuffle(m.tets.begin(), m.tets.end(), rng);
  std::vector<long long> label(m.tets.size());
  for(auto& l : label) l = std::uniform_int_distribution<int>(1, 3)(rng);
  using Face = std::array<std::uint32_t, 3>;
  std::map<Face, std::vector<std::pair<Face, std::size_t>>> uses; // sorted key -> (outward face, tet)
  for(std::size_t t = 0; t < m.tets.size(); ++t)
    for(int k = 0; k < 4; ++k)
    {
      const int* p = Tetrahedron_element::relabel(k);
      const Face f = {std::uint32_t(m.tets[t][p[1]]), std::uint32_t(m.tets[t][p[2]]), std::uint32_t(m.tets[t][p[3]])};
      Face key = f;
      std::sort(key.begin(), key.end());
      uses[key].push_back({f, t});
    }
  std::vector<Face> expected;             // surface_faces with labels, in key order
  std::vector<std::pair<Face, std::uint32_t>> expected_sides; // subdomain_boundary_faces
  for(const auto& [key, u] : uses)
  {
    if(u.size() == 1) { expected.push_back(u[0].first); expected_sides.push_back({u[0].first, std::uint32_t(label[u[0].second] - 1)}); }
    if(u.size() == 2 && label[u[0].second] != label[u[1].second])
    {
      const bool first_smaller = label[u[0].second] < label[u[1].second];
      expected.push_back(first_smaller ? u[0].first : u[1].first);
      for(int i : {first_smaller ? 0 : 1, first_smaller ? 1 : 0})
        expected_sides.push_back({u[i].first, std::uint32_t(label[u[i].second] - 1)});
    }
  }
  CHECK(VMO::internal::surface_faces(m.tets, &label) == expected);
  std::vector<Face> faces;
  std::vector<std::uint32_t> subdomain;
  VMO::internal::subdomain_boundary_faces(m.tets, m.tets.size(), &label, faces, subdomain);
  bool same = faces.size() == expected_sides.size();
  for(std::size_t i = 0; same && i < faces.size(); ++i)
    same = faces[i] == expected_sides[i].first && subdomain[i] == expected_sides[i].second;
  CHECK(same);
  VMO::internal::Misplaced_face bad;
  CHECK(!VMO::internal::find_misplaced_face(m.tets, bad));
  std::vector<std::array<int, 4>> repeated = m.tets;
  repeated.push_back(m.tets[7]);
  CHECK(VMO::internal::find_misplaced_face(repeated, bad) && bad.kind == VMO::internal::Misplaced_face::REPEATED_TETRAHEDRON &&
        bad.first_tet == 7 && bad.second_tet == m.tets.size());
}

static void test_interface_between_subdomains()
{
  const int n = 6;
  Lattice m = jittered_lattice(n, 0.4);
  std::vector<int> label(m.tets.size());
  for(std::size_t t = 0; t < m.tets.size(); ++t)
  {
    double cx = 0;
    for(int v : m.tets[t]) cx += m.points[v][0] / 4;
    label[t] = cx < n / 2.0 ? 1 : 2;
  }
  // Put the interface vertices back on the plane x = n/2 (the lattice jitter moved them).
  std::vector<char> on_interface(m.points.size(), 0);
  {
    std::vector<char> in1(m.points.size(), 0), in2(m.points.size(), 0);
    for(std::size_t t = 0; t < m.tets.size(); ++t)
      for(int v : m.tets[t]) (label[t] == 1 ? in1 : in2)[v] = 1;
    for(std::size_t v = 0; v < m.points.size(); ++v) on_interface[v] = in1[v] && in2[v];
  }
  Lattice lattice = jittered_lattice(n, 0.0);
  for(std::size_t v = 0; v < m.points.size(); ++v)
    if(on_interface[v]) m.points[v] = lattice.points[v];
  CHECK(count_invalid(m) == 0);
  const auto start = m.points;
  const VMO::Optimization_result r = VMO::optimize_tetrahedral_mesh(
    m.points, m.tets, VMO::parameters::fixed_boundary(false).tetrahedron_subdomains(std::cref(label)).number_of_iterations(10));
  CHECK(count_invalid(m) == 0);
  bool in_plane = true, interface_moved = false;
  for(std::size_t v = 0; v < m.points.size(); ++v)
    if(on_interface[v])
    {
      in_plane = in_plane && m.points[v][0] == start[v][0];
      interface_moved = interface_moved || m.points[v] != start[v];
    }
  CHECK(in_plane);
  CHECK(interface_moved);
  CHECK(r.subdomain_volumes.size() == 2);
  CHECK_MSG(r.max_relative_volume_change() < 1e-12, "volume change %g", r.max_relative_volume_change());
}

// Sizing: with the size energy alone (mu = 0) and one edge length for the
// whole mesh, element volumes become more uniform than with sizes from the
// neighbours; a field that grows with x makes the elements on the right
// larger than with a uniform size (right and left thirds compared). Bad sizes are refused.
static void test_sizing_field()
{
  auto volumes = [](const Lattice& m) {
    std::vector<double> v;
    for(const auto& t : m.tets)
    {
      const Vec3 x[4] = {m.points[t[0]], m.points[t[1]], m.points[t[2]], m.points[t[3]]};
      v.push_back(Tetrahedron_element::signed_measure(x) / 6);
    }
    return v;
  };
  auto spread = [](const std::vector<double>& v) {
    double mean = 0, var = 0;
    for(double x : v) mean += x / v.size();
    for(double x : v) var += (x - mean) * (x - mean) / v.size();
    return std::sqrt(var) / mean;
  };
  auto right_over_left = [](const Lattice& m, const std::vector<double>& vol) {
    double l = 0, r = 0;
    for(std::size_t t = 0; t < m.tets.size(); ++t)
    {
      double cx = 0;
      for(int v : m.tets[t]) cx += m.points[v][0] / 4;
      // Outer thirds (x in [0, 6]): the fixed boundary pins the halves'
      // totals, so the halves barely differ (1-3%, seed-dependent); the
      // thirds differ by 9-12% on every seed from 1 to 8.
      if(cx < 2) l += vol[t];
      if(cx > 4) r += vol[t];
    }
    return r / l;
  };
  const Lattice start = jittered_lattice(6, 0.4);
  Lattice neighbours = start, uniform_size = start, growing = start;
  // The guard would refuse any move that trades angles for sizes.
  auto base = VMO::parameters::mu(0.0).convergence_tolerance(0.0).worst_element_guard(false);
  VMO::optimize_tetrahedral_mesh(neighbours.points, neighbours.tets, base.number_of_iterations(20));
  VMO::optimize_tetrahedral_mesh(uniform_size.points, uniform_size.tets,
                                 base.sizing_field(VMO::Uniform_size()).number_of_iterations(20));
  VMO::optimize_tetrahedral_mesh(growing.points, growing.tets,
                                 base.sizing_field([](const std::array<double, 3>& p) { return 0.6 + 0.3 * p[0]; })
                                   .number_of_iterations(20));
  CHECK(count_invalid(neighbours) == 0 && count_invalid(uniform_size) == 0 && count_invalid(growing) == 0);
  const double s_start = spread(volumes(start)), s_uniform = spread(volumes(uniform_size));
  CHECK_MSG(s_uniform < 0.8 * s_start, "volume spread: start %.3f, uniform size %.3f", s_start, s_uniform);
  const double r_uniform = right_over_left(uniform_size, volumes(uniform_size));
  const double r_growing = right_over_left(growing, volumes(growing));
  CHECK_MSG(r_growing > r_uniform + 0.05, "right/left volume: uniform %.3f, growing field %.3f", r_uniform, r_growing);
  bool thrown = false;
  Lattice m = start;
  try { VMO::optimize_tetrahedral_mesh(m.points, m.tets, VMO::parameters::mu(0.5).sizing_field(-1.0)); }
  catch(const std::invalid_argument&) { thrown = true; }
  CHECK(thrown);
  thrown = false;
  try
  {
    VMO::optimize_tetrahedral_mesh(m.points, m.tets,
                                   VMO::parameters::mu(0.5).sizing_field([](const std::array<double, 3>&) { return 0.0; }));
  }
  catch(const std::invalid_argument&) { thrown = true; }
  CHECK(thrown);
  CHECK(m.points == start.points);
}

static void test_laplacian_rule_keeps_validity()
{
  Lattice m = jittered_lattice(6, 0.45);
  VMO::optimize_tetrahedral_mesh(m.points, m.tets,
                                 VMO::parameters::direction_rule(VMO::Direction_rule::LAPLACIAN)
                                   .worst_element_guard(false)
                                   .number_of_iterations(10));
  CHECK(count_invalid(m) == 0);
}

static void test_constrained_vertices_stay()
{
  Lattice m = jittered_lattice(5, 0.4);
  std::vector<char> fixed(m.points.size(), 0);
  for(std::size_t v = 0; v < fixed.size(); v += 3) fixed[v] = 1;
  const auto start = m.points;
  VMO::optimize_tetrahedral_mesh(
    m.points, m.tets,
    CGAL::parameters::vertex_is_constrained_map(CGAL::make_property_map(fixed)).number_of_iterations(5));
  bool kept = true, some_moved = false;
  for(std::size_t v = 0; v < fixed.size(); ++v)
  {
    if(fixed[v] && m.points[v] != start[v]) kept = false;
    if(!fixed[v] && m.points[v] != start[v]) some_moved = true;
  }
  CHECK(kept);
  CHECK(some_moved);
}

// maximum_running_time counts from the call: a limit shorter than the setup
// stops the run before its first iteration, with the mesh as it was; a
// generous one lets every iteration run.
static void test_time_limit()
{
  Lattice m = jittered_lattice(5, 0.4);
  const auto start = m.points;
  const VMO::Optimization_result none = VMO::optimize_tetrahedral_mesh(
    m.points, m.tets, CGAL::parameters::maximum_running_time(1e-9).number_of_iterations(5));
  CHECK(none.code == CGAL::TIME_LIMIT_REACHED);
  CHECK(none.history.empty() && none.time_limit_in_set_up); // cut before the first measure
  CHECK(m.points == start);
  const VMO::Optimization_result all = VMO::optimize_tetrahedral_mesh(
    m.points, m.tets,
    VMO::parameters::convergence_tolerance(0.0).maximum_running_time(1000.0).number_of_iterations(3));
  CHECK(all.code == CGAL::MAX_ITERATION_NUMBER_REACHED);
  CHECK(all.history.size() == 4);
  bool increasing = true;
  for(std::size_t i = 1; i < all.history.size(); ++i) increasing = increasing && all.history[i].seconds >= all.history[i - 1].seconds;
  CHECK(increasing);
}

static void test_parameter_orders()
{
  Lattice a = jittered_lattice(4, 0.4), b = a;
  const auto ra = VMO::optimize_tetrahedral_mesh(
    a.points, a.tets, VMO::parameters::mu(0.5).convergence_tolerance(0.0).number_of_iterations(3));
  const auto rb = VMO::optimize_tetrahedral_mesh(
    b.points, b.tets,
    VMO::parameters::convergence_tolerance(0.0, VMO::parameters::mu(0.5, CGAL::parameters::number_of_iterations(3))));
  CHECK(ra.history.size() == 4);
  CHECK(rb.history.size() == 4);
  CHECK(a.points == b.points);
  int calls = 0;
  Lattice c = jittered_lattice(4, 0.4);
  const auto rc = VMO::optimize_tetrahedral_mesh(
    c.points, c.tets, VMO::parameters::iteration_callback([&](const VMO::Iteration_report& r) {
                        ++calls;
                        return r.iteration < 2;
                      }).number_of_iterations(10));
  CHECK(calls == 3);
  CHECK(rc.code == CGAL::BOUND_REACHED);
}

static void test_bad_input_is_rejected()
{
  Lattice m = jittered_lattice(3, 0.2);
  const auto start = m.points;
  auto bad_index = m.tets;
  bad_index[5][2] = int(m.points.size());
  bool thrown = false;
  try { VMO::optimize_tetrahedral_mesh(m.points, bad_index); } catch(const std::invalid_argument&) { thrown = true; }
  CHECK(thrown);
  auto inverted = m.tets;
  std::swap(inverted[7][0], inverted[7][1]);
  thrown = false;
  try { VMO::optimize_tetrahedral_mesh(m.points, inverted); } catch(const std::invalid_argument&) { thrown = true; }
  CHECK(thrown);
  CHECK(m.points == start);
  thrown = false;
  try { VMO::optimize_tetrahedral_mesh(m.points, m.tets, VMO::parameters::mu(1.5)); } catch(const std::invalid_argument&) { thrown = true; }
  CHECK(thrown);
  auto message = [&](std::vector<std::array<double, 3>>& points, const std::vector<std::array<int, 4>>& tets) {
    try { VMO::optimize_tetrahedral_mesh(points, tets); }
    catch(const std::invalid_argument& e) { return std::string(e.what()); }
    return std::string();
  };
  auto repeated = m.tets;
  repeated.push_back(repeated[3]);
  CHECK(message(m.points, repeated).find("tetrahedra 3 and " + std::to_string(m.tets.size()) + " have the same vertices") !=
        std::string::npos);
  // A tetrahedron on each face of the first one, towards its centroid: on
  // its boundary faces the two overlap, on its inner faces three share one.
  auto points = m.points;
  std::array<double, 3> centroid{0, 0, 0};
  for(int v : m.tets[0])
    for(int c = 0; c < 3; ++c) centroid[c] += 0.25 * m.points[v][c];
  points.push_back(centroid);
  int overlaps = 0, shared_by_three = 0;
  for(int k = 0; k < 4; ++k)
  {
    std::array<int, 4> t = m.tets[0];
    t[k] = int(points.size()) - 1; // replaces the vertex opposite the face: same orientation
    auto tets = m.tets;
    tets.push_back(t);
    const std::string what = message(points, tets);
    overlaps += what.find("overlap: both lie on the same side of their face") != std::string::npos;
    shared_by_three += what.find("is shared by 3 tetrahedra") != std::string::npos;
  }
  CHECK_MSG(overlaps > 0 && shared_by_three > 0 && overlaps + shared_by_three == 4, "%d overlaps, %d shared by three",
            overlaps, shared_by_three);
  points = m.points;
  points[4][1] = std::numeric_limits<double>::quiet_NaN();
  CHECK(message(points, m.tets) == "point 4 has a non-finite coordinate");
  CHECK(m.points == start);
}

// A fan: every tetrahedron shares one vertex (an off-centre point inside a
// cube whose faces are split into 2 * 40 * 40 triangles each), so every
// chunk of elements shares a vertex with every other and the chunk colouring
// needs more than its 64 colours at a time.
static Lattice cube_fan(int n)
{
  Lattice m;
  m.points.push_back({0.21, -0.13, 0.08});
  // Surface grid points, shared by the faces that meet at an edge of the cube.
  std::map<std::array<int, 3>, int> index;
  auto point = [&](std::array<int, 3> g) {
    auto it = index.find(g);
    if(it != index.end()) return it->second;
    m.points.push_back({-1 + 2.0 * g[0] / n, -1 + 2.0 * g[1] / n, -1 + 2.0 * g[2] / n});
    return index[g] = int(m.points.size()) - 1;
  };
  for(int axis = 0; axis < 3; ++axis)
    for(int side : {0, n})
    {
      auto at = [&](int i, int j) {
        std::array<int, 3> g;
        g[axis] = side;
        g[(axis + 1) % 3] = i;
        g[(axis + 2) % 3] = j;
        return point(g);
      };
      for(int i = 0; i < n; ++i)
        for(int j = 0; j < n; ++j)
          for(const std::array<int, 3>& t : {std::array<int, 3>{at(i, j), at(i + 1, j), at(i + 1, j + 1)},
                                             std::array<int, 3>{at(i, j), at(i + 1, j + 1), at(i, j + 1)}})
          {
            std::array<int, 4> tet = {0, t[0], t[1], t[2]};
            Vec3 x[4];
            for(int k = 0; k < 4; ++k) x[k] = m.points[tet[k]];
            if(Tetrahedron_element::signed_measure(x) < 0) std::swap(tet[2], tet[3]);
            m.tets.push_back(tet);
          }
    }
  return m;
}

static void test_many_colours()
{
  Lattice a = cube_fan(40), b = a;
  CHECK(a.tets.size() == 19200); // 75 chunks of 256, all sharing vertex 0
#ifdef CGAL_LINKED_WITH_TBB
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    VMO::optimize_tetrahedral_mesh(a.points, a.tets, VMO::parameters::fixed_boundary(true).number_of_iterations(5));
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    VMO::optimize_tetrahedral_mesh(b.points, b.tets, VMO::parameters::fixed_boundary(true).number_of_iterations(5));
  }
  CHECK(a.points == b.points);
#else
  VMO::optimize_tetrahedral_mesh(a.points, a.tets, VMO::parameters::fixed_boundary(true).number_of_iterations(5));
#endif
  CHECK(count_invalid(a) == 0);
  // The one free vertex moves towards the centre, where the fan is best.
  const double r2 = a.points[0][0] * a.points[0][0] + a.points[0][1] * a.points[0][1] + a.points[0][2] * a.points[0][2];
  CHECK_MSG(r2 < 0.5 * (0.21 * 0.21 + 0.13 * 0.13 + 0.08 * 0.08), "the fan's centre did not move inwards (r^2 = %.3g)", r2);
}

// Invariants over a few hundred random meshes (seeded, so every run sees
// the same ones): cube lattices of 2 to 5 cells a side, interior vertices
// jittered by up to 0.45 cells or by 1e-9 (nearly degenerate), face vertices
// jittered within their faces; fixed or sliding boundary, conformal or
// isometric, 5 to 30 iterations. Every run must end with every tetrahedron
// positive (exact predicate), every coordinate finite, the worst angle no
// lower (the guard), the fixed vertices exactly in place and the sliding
// ones on the cube's faces and edges, each subdomain's volume within
// the default bound, and the same output on one thread and on two.
static void test_invariants_over_random_meshes()
{
  std::mt19937 random(20261224);
  auto uniform_in = [&random](double a, double b) { return std::uniform_real_distribution<double>(a, b)(random); };
  int failures = 0;
  for(int trial = 0; trial < 300 && failures < 5; ++trial)
  {
    const int n = 2 + trial % 4;
    const bool fixed = trial % 2 == 0, near_degenerate = trial % 5 == 4;
    const double mu = (trial / 2) % 2 ? 0.5 : 1.0, jitter = near_degenerate ? 1e-9 : uniform_in(0.05, 0.45);
    const int iterations = near_degenerate ? 30 : 5 + trial % 3 * 5;
    Lattice m = jittered_lattice(n, 0);
    const Lattice grid = m;
    auto on_face = [n](double c) { return c == 0.0 || c == double(n); };
    auto faces_of = [&](const std::array<double, 3>& p) {
      int f = 0;
      for(int c = 0; c < 3; ++c) f += on_face(p[c]);
      return f;
    };
    for(std::size_t v = 0; v < m.points.size(); ++v)
    {
      const int faces = faces_of(grid.points[v]);
      if(faces > 1) continue; // edges and corners of the cube stay on them
      move_keeping_valid(m, v, grid.points[v], 20, [&](std::array<double, 3>& p) {
        for(int c = 0; c < 3; ++c)
          if(!on_face(grid.points[v][c])) p[c] = grid.points[v][c] + uniform_in(-jitter, jitter);
      });
    }
    const Lattice start = m;
    const VMO::Tetrahedral_mesh_quality before = VMO::tetrahedral_mesh_quality(m.points, m.tets);
    auto run = [&](Lattice& mesh) {
      return VMO::optimize_tetrahedral_mesh(
        mesh.points, mesh.tets, VMO::parameters::mu(mu).fixed_boundary(fixed).number_of_iterations(iterations));
    };
    Lattice other = start;
    VMO::Optimization_result r;
#ifdef CGAL_LINKED_WITH_TBB
    {
      tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
      r = run(m);
    }
    {
      tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
      run(other);
    }
#else
    r = run(m);
    run(other);
#endif
    const VMO::Tetrahedral_mesh_quality after = VMO::tetrahedral_mesh_quality(m.points, m.tets);
    bool finite = true, kept = true, on_input = true;
    for(std::size_t v = 0; v < m.points.size(); ++v)
    {
      for(double c : m.points[v]) finite = finite && std::isfinite(c);
      const int faces = faces_of(start.points[v]);
      if((fixed && faces > 0) || faces == 3) kept = kept && m.points[v] == start.points[v];
      // On the input: within rounding of the face planes (the projection
      // lands on them up to the last bits of a closest-point computation).
      for(int c = 0; c < 3; ++c)
        if(on_face(start.points[v][c]) && !(std::abs(m.points[v][c] - start.points[v][c]) <= 1e-12 * n))
        {
          if(on_input)
            std::printf("    trial %d: vertex %zu (%g %g %g) left its face: coordinate %d %.17g -> %.17g\n", trial, v,
                        start.points[v][0], start.points[v][1], start.points[v][2], c, start.points[v][c], m.points[v][c]);
          on_input = false;
        }
    }
    const bool ok = count_invalid(m) == 0 && finite && kept && on_input &&
                    after.min_dihedral_angle >= before.min_dihedral_angle - 1e-9 &&
                    r.max_relative_volume_change() <= 1e-3 * (1 + 1e-9) && m.points == other.points;
    CHECK_MSG(ok,
              "trial %d (n %d, %s, mu %.1f, jitter %.3g, %d iterations): invalid %zu, finite %d, kept %d, on input %d, "
              "min angle %.4f -> %.4f, volume change %.3g, threads agree %d",
              trial, n, fixed ? "fixed" : "sliding", mu, jitter, iterations, count_invalid(m), finite, kept, on_input,
              before.min_dihedral_angle, after.min_dihedral_angle, r.max_relative_volume_change(),
              m.points == other.points);
    failures += ok ? 0 : 1;
  }
}

static void test_threads_do_not_change_the_result()
{
#ifdef CGAL_LINKED_WITH_TBB
  Lattice a = jittered_lattice(10, 0.45), b = a;
  VMO::Optimization_result ra, rb;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    ra = VMO::optimize_tetrahedral_mesh(a.points, a.tets, VMO::parameters::mu(0.5).number_of_iterations(5));
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    rb = VMO::optimize_tetrahedral_mesh(b.points, b.tets, VMO::parameters::mu(0.5).number_of_iterations(5));
  }
  CHECK(a.points == b.points);
  CHECK(ra.history.back().energy == rb.history.back().energy);
  // With the boundary sliding (projection, volume budget and the joint
  // moves of an element's edge in the polishing).
  Lattice c = jittered_lattice(10, 0.45), d = c;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    VMO::optimize_tetrahedral_mesh(c.points, c.tets, VMO::parameters::fixed_boundary(false).number_of_iterations(5));
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    VMO::optimize_tetrahedral_mesh(d.points, d.tets, VMO::parameters::fixed_boundary(false).number_of_iterations(5));
  }
  CHECK(c.points == d.points);
  CHECK(count_invalid(c) == 0);
#else
  std::printf("TBB not linked: thread independence not tested\n");
#endif
}

// Triangle surfaces held as arrays.
struct Surface
{
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<int, 3>> triangles;
};

static Vec3 as_vec(const std::array<double, 3>& p) { return Vec3{p[0], p[1], p[2]}; }

// An icosphere (icosahedron subdivided `levels` times, on the unit sphere)
// with each vertex pushed tangentially by up to `jitter` edge lengths.
static Surface jittered_sphere(int levels, double jitter)
{
  const double t = (1 + std::sqrt(5.0)) / 2;
  Surface s;
  s.points = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
              {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  s.triangles = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                 {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                 {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  auto normalize = [](std::array<double, 3>& p) {
    const double l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for(double& c : p) c /= l;
  };
  for(auto& p : s.points) normalize(p);
  for(int level = 0; level < levels; ++level)
  {
    std::map<std::pair<int, int>, int> middle;
    auto mid = [&](int a, int b) {
      const auto key = std::make_pair((std::min)(a, b), (std::max)(a, b));
      auto it = middle.find(key);
      if(it != middle.end()) return it->second;
      std::array<double, 3> p;
      for(int c = 0; c < 3; ++c) p[c] = 0.5 * (s.points[a][c] + s.points[b][c]);
      normalize(p);
      s.points.push_back(p);
      return middle[key] = int(s.points.size() - 1);
    };
    std::vector<std::array<int, 3>> finer;
    for(const auto& f : s.triangles)
    {
      const int a = mid(f[0], f[1]), b = mid(f[1], f[2]), c = mid(f[2], f[0]);
      finer.push_back({f[0], a, c});
      finer.push_back({f[1], b, a});
      finer.push_back({f[2], c, b});
      finer.push_back({a, b, c});
    }
    s.triangles = finer;
  }
  const double edge = 1.1 / std::pow(2.0, levels);
  for(auto& p : s.points)
  {
    for(double& c : p) c += jitter * edge * uniform(-1, 1);
    normalize(p);
  }
  return s;
}

static void surface_angles(const Surface& s, double& min_angle, double& max_angle)
{
  min_angle = 180;
  max_angle = 0;
  for(const auto& f : s.triangles)
  {
    const Vec3 x[4] = {as_vec(s.points[f[0]]), as_vec(s.points[f[1]]), as_vec(s.points[f[2]]), Vec3{0, 0, 0}};
    double c_min, c_max;
    Triangle_element::angle_cosine_extremes(x, c_min, c_max);
    min_angle = (std::min)(min_angle, std::acos(c_min) * 180 / 3.14159265358979323846);
    max_angle = (std::max)(max_angle, std::acos(c_max) * 180 / 3.14159265358979323846);
  }
}

// Triangles whose normal flipped against the start, or became flat, by
// CGAL's exact predicate (orientation against the start's normal).
static int count_flipped(const Surface& start, const Surface& end)
{
  int flipped = 0;
  for(const auto& f : start.triangles)
  {
    Vec3 a[4] = {as_vec(start.points[f[0]]), as_vec(start.points[f[1]]), as_vec(start.points[f[2]]), Vec3{0, 0, 0}};
    const Vec3 c = Triangle_element::area_vector(a);
    Vec3 b[4] = {as_vec(end.points[f[0]]), as_vec(end.points[f[1]]), as_vec(end.points[f[2]]),
                 (1.0 / std::sqrt(squared_length(c))) * c};
    if(!Triangle_element::is_positive_exact(b)) ++flipped;
  }
  return flipped;
}

// On a jittered icosphere: no flip, vertices stay on the input triangles,
// the worst angles improve, the energy decreases, for both energies.
// Results do not depend on the units: a mesh scaled by 10^k, and moved far
// from the origin, ends with the worst angles it ends with at unit size
// (rounding differs, so within a small tolerance), valid, with its fixed
// vertices exactly in place and its quality measured the same before.
static void test_results_do_not_depend_on_units()
{
  const Lattice lattice = jittered_lattice(4, 0.4);
  const Surface sphere = jittered_sphere(2, 0.35);
  auto moved = [](auto points, double scale, double offset) {
    for(auto& p : points)
      for(double& c : p) c = c * scale + offset * scale;
    return points;
  };
  for(bool fixed : {true, false})
  {
    Lattice unit = lattice;
    const VMO::Tetrahedral_mesh_quality q0 = VMO::tetrahedral_mesh_quality(unit.points, unit.tets);
    const VMO::Optimization_result r0 = VMO::optimize_tetrahedral_mesh(
      unit.points, unit.tets, VMO::parameters::fixed_boundary(fixed).number_of_iterations(10));
    const VMO::Tetrahedral_mesh_quality q1 = VMO::tetrahedral_mesh_quality(unit.points, unit.tets);
    Surface unit_sphere = sphere;
    VMO::optimize_triangle_mesh(unit_sphere.points, unit_sphere.triangles, CGAL::parameters::number_of_iterations(10));
    const VMO::Triangle_mesh_quality s0 = VMO::triangle_mesh_quality(sphere.points, sphere.triangles);
    const VMO::Triangle_mesh_quality s1 = VMO::triangle_mesh_quality(unit_sphere.points, unit_sphere.triangles);
    for(double scale : {1e-300, 1e-60, 1e-20, 1e20, 1e60, 1e150, 1e300})
      for(double offset : {0.0, 1e7})
      {
        // Far from the origin the input itself is rounded at the offset's magnitude.
        const double ratio_tolerance = offset == 0 ? 1e-9 : 1e-5, angle_tolerance = offset == 0 ? 1e-9 : 1e-5;
        Lattice m = lattice;
        m.points = moved(lattice.points, scale, offset);
        const auto start = m.points;
        const VMO::Tetrahedral_mesh_quality before = VMO::tetrahedral_mesh_quality(m.points, m.tets);
        CHECK_MSG(std::abs(before.min_dihedral_angle - q0.min_dihedral_angle) < angle_tolerance &&
                    std::abs(before.max_dihedral_angle - q0.max_dihedral_angle) < angle_tolerance &&
                    std::abs(before.volume_ratio / q0.volume_ratio - 1) < ratio_tolerance,
                  "scale %g offset %g: quality before %.6f/%.6f volume ratio %.9g, at unit size %.6f/%.6f %.9g", scale,
                  offset, before.min_dihedral_angle, before.max_dihedral_angle, before.volume_ratio,
                  q0.min_dihedral_angle, q0.max_dihedral_angle, q0.volume_ratio);
        const VMO::Optimization_result r = VMO::optimize_tetrahedral_mesh(
          m.points, m.tets, VMO::parameters::fixed_boundary(fixed).number_of_iterations(10));
        const VMO::Tetrahedral_mesh_quality after = VMO::tetrahedral_mesh_quality(m.points, m.tets);
        CHECK(after.inverted_or_flat == 0);
        CHECK_MSG(std::abs(after.min_dihedral_angle - q1.min_dihedral_angle) < 2 &&
                    std::abs(after.max_dihedral_angle - q1.max_dihedral_angle) < 2 &&
                    r.history.size() + 2 >= r0.history.size(),
                  "%s, scale %g offset %g: %.3f/%.3f after %zu iterations, at unit size %.3f/%.3f after %zu",
                  fixed ? "fixed" : "sliding", scale, offset, after.min_dihedral_angle, after.max_dihedral_angle,
                  r.history.size() - 1, q1.min_dihedral_angle, q1.max_dihedral_angle, r0.history.size() - 1);
        bool kept = true;
        for(std::size_t v = 0; v < m.points.size(); ++v)
        {
          bool corner = true;
          for(int c = 0; c < 3; ++c) corner = corner && (lattice.points[v][c] == 0 || lattice.points[v][c] == 4);
          if((fixed ? VMO::boundary_vertices(m.points.size(), m.tets)[v] : corner) && m.points[v] != start[v]) kept = false;
        }
        CHECK_MSG(kept, "scale %g offset %g: a vertex that must stay moved", scale, offset);
        if(fixed) continue; // the surface once is enough
        Surface s = sphere;
        s.points = moved(sphere.points, scale, offset);
        const auto surface_start = s.points;
        const VMO::Triangle_mesh_quality sb = VMO::triangle_mesh_quality(s.points, s.triangles);
        CHECK_MSG(std::abs(sb.min_angle - s0.min_angle) < angle_tolerance && std::abs(sb.area_ratio / s0.area_ratio - 1) < ratio_tolerance,
                  "surface, scale %g offset %g: quality before %.6f area ratio %.9g, at unit size %.6f %.9g", scale,
                  offset, sb.min_angle, sb.area_ratio, s0.min_angle, s0.area_ratio);
        VMO::optimize_triangle_mesh(s.points, s.triangles, CGAL::parameters::number_of_iterations(10));
        const VMO::Triangle_mesh_quality sa = VMO::triangle_mesh_quality(s.points, s.triangles);
        CHECK_MSG(std::abs(sa.min_angle - s1.min_angle) < 2 && std::abs(sa.max_angle - s1.max_angle) < 2 &&
                    VMO::flipped_triangles(surface_start, s.points, s.triangles) == 0,
                  "surface, scale %g offset %g: %.3f/%.3f, at unit size %.3f/%.3f, %zu flipped", scale, offset,
                  sa.min_angle, sa.max_angle, s1.min_angle, s1.max_angle,
                  VMO::flipped_triangles(surface_start, s.points, s.triangles));
      }
  }
}

static void test_surface_sphere()
{
  const Surface start = jittered_sphere(3, 0.35);
  double min0, max0;
  surface_angles(start, min0, max0);
  CGAL::Exact_predicates_inexact_constructions_kernel::Point_3 origin(0, 0, 0);
  for(double mu : {1.0, 0.5})
  {
    Surface s = start;
    const VMO::Optimization_result r = VMO::optimize_triangle_mesh(s.points, s.triangles,
                                                                   VMO::parameters::mu(mu).number_of_iterations(15));
    double min1, max1;
    surface_angles(s, min1, max1);
    CHECK_MSG(count_flipped(start, s) == 0, "mu %.1f: %d triangles flipped", mu, count_flipped(start, s));
    CHECK_MSG(min1 > min0 + 10 && max1 < max0 - 10, "mu %.1f: angles %.2f/%.2f -> %.2f/%.2f", mu, min0, max0, min1, max1);
    CHECK(r.history.back().energy < r.history.front().energy);
    CHECK_MSG(r.max_distance_to_input_boundary < 1e-9, "mu %.1f: distance to the input %.3g", mu,
              r.max_distance_to_input_boundary);
    CHECK(r.surface_vertices == s.points.size() && r.fixed_vertices == 0);
    // The input's vertices are on the unit sphere; the output's within the chord error.
    double worst = 0;
    for(const auto& p : s.points) worst = (std::max)(worst, std::abs(std::sqrt(squared_length(as_vec(p))) - 1));
    CHECK_MSG(worst < 0.02, "mu %.1f: off the sphere by %.3g", mu, worst);
  }
}

// An open square grid jittered in its plane: border edges are features,
// border vertices slide along the sides, the four corners stay, every
// vertex stays in the plane; with fixed_boundary(true) the border stays.
static void test_surface_open_square()
{
  const int n = 12;
  Surface start;
  for(int j = 0; j <= n; ++j)
    for(int i = 0; i <= n; ++i)
    {
      const bool border_x = i == 0 || i == n, border_y = j == 0 || j == n;
      const double dx = border_x ? 0 : 0.35 * uniform(-1, 1), dy = border_y ? 0 : 0.35 * uniform(-1, 1);
      start.points.push_back({(i + dx) / n, (j + dy) / n, 0});
    }
  for(int j = 0; j < n; ++j)
    for(int i = 0; i < n; ++i)
    {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      start.triangles.push_back({a, b, d});
      start.triangles.push_back({a, d, c});
    }
  // Push border vertices along their side.
  for(int k = 1; k < n; ++k)
  {
    start.points[k][0] += 0.3 / n * uniform(-1, 1);
    start.points[n * (n + 1) + k][0] += 0.3 / n * uniform(-1, 1);
  }
  double min0, max0;
  surface_angles(start, min0, max0);
  Surface s = start;
  const VMO::Optimization_result r = VMO::optimize_triangle_mesh(s.points, s.triangles, CGAL::parameters::number_of_iterations(20));
  double min1, max1;
  surface_angles(s, min1, max1);
  CHECK(count_flipped(start, s) == 0);
  CHECK_MSG(min1 > min0 + 5, "open square: min angle %.2f -> %.2f", min0, min1);
  CHECK_MSG(r.fixed_vertices == 4 && r.curve_vertices == std::size_t(4 * (n - 1)), "fixed %zu curve %zu surface %zu free %zu code %d its %zu", r.fixed_vertices, r.curve_vertices, r.surface_vertices, r.free_vertices, int(r.code), r.history.size());
  bool in_plane = true, on_sides = true, corners = true, border_moved = false;
  for(int j = 0; j <= n; ++j)
    for(int i = 0; i <= n; ++i)
    {
      const auto& p = s.points[j * (n + 1) + i];
      const auto& q = start.points[j * (n + 1) + i];
      in_plane = in_plane && std::abs(p[2]) < 1e-12;
      if(i == 0 || i == n) on_sides = on_sides && std::abs(p[0] - q[0]) < 1e-12;
      if(j == 0 || j == n) on_sides = on_sides && std::abs(p[1] - q[1]) < 1e-12;
      if((i == 0 || i == n) && (j == 0 || j == n)) corners = corners && p == q;
      else if(j == 0 || j == n) border_moved = border_moved || std::abs(p[0] - q[0]) > 1e-4;
    }
  CHECK(in_plane);
  CHECK(on_sides);
  CHECK(corners);
  CHECK(border_moved);
  Surface fixed = start;
  VMO::optimize_triangle_mesh(fixed.points, fixed.triangles, VMO::parameters::fixed_boundary(true));
  bool border_kept = true;
  for(int j = 0; j <= n; ++j)
    for(int i = 0; i <= n; ++i)
      if(i == 0 || i == n || j == 0 || j == n)
        border_kept = border_kept && fixed.points[j * (n + 1) + i] == start.points[j * (n + 1) + i];
  CHECK(border_kept);
}

static void test_surface_bad_input_is_rejected()
{
  auto message = [](std::vector<std::array<double, 3>> points, std::vector<std::array<int, 3>> triangles) {
    try { VMO::optimize_triangle_mesh(points, triangles); }
    catch(const std::invalid_argument& e) { return std::string(e.what()); }
    return std::string();
  };
  const std::vector<std::array<double, 3>> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {-1, -1, 0}, {-1, 0, 0}};
  CHECK(message(p, {{0, 1, 2}, {0, 1, 3}, {1, 0, 4}}).find("shared by 3 triangles") != std::string::npos);
  CHECK(message(p, {{0, 1, 2}, {0, 1, 3}}).find("not consistently oriented") != std::string::npos);
  CHECK(message(p, {{0, 1, 2}, {0, 5, 6}}).find("several fans") != std::string::npos);
  CHECK(message(p, {{0, 1, 9}}).find("refers to vertex 9") != std::string::npos);
  CHECK(message(p, {{0, 1, 1}}).find("repeats a vertex") != std::string::npos);
  std::vector<std::array<double, 3>> nan_points = p;
  nan_points[2][1] = std::nan("");
  CHECK(message(nan_points, {{0, 1, 2}}).find("not finite") != std::string::npos);
}

// The projection's walk (Boundary_geometry's local_projection) on an
// icosphere, a convex surface, from points above the surface up to about
// two edges away from where the vertex was last put: the closest point it
// finds is the closest point of the whole surface (every face tried), and
// the frame is the normal of a face through that point. (Below a convex
// surface the walk ends in the first face that holds the foot of p on its
// plane: a local minimum, which need not be the global one.)
static void test_projection_walk_finds_the_closest_point()
{
  std::mt19937 generator(20261225);
  auto draw = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(generator); };
  const int levels = 3;
  const Surface sphere = jittered_sphere(levels, 0.0);
  std::vector<Vec3> points;
  for(const auto& p : sphere.points) points.push_back(as_vec(p));
  Boundary_description d;
  for(const auto& f : sphere.triangles) d.faces.push_back({std::uint32_t(f[0]), std::uint32_t(f[1]), std::uint32_t(f[2])});
  d.local_projection = true;
  std::vector<std::uint8_t> motion(points.size(), 3);
  Boundary_geometry g(points, d, motion);
  const double edge = 1.1 / std::pow(2.0, levels);
  int worse = 0, bad_frames = 0, trials = 0;
  double worst_excess = 0;
  for(std::uint32_t v = 0; v < points.size(); ++v)
  {
    CHECK(g.vertex_class(v) == Boundary_geometry::SURFACE);
    Vec3 at = points[v];
    for(int step = 0; step < 20; ++step, ++trials)
    {
      Vec3 p = at + Vec3{draw(-edge, edge), draw(-edge, edge), draw(-edge, edge)};
      p = (1 + draw(0.0, 0.5) * edge) / std::sqrt(squared_length(p)) * p;
      Vec3 frame{0, 0, 0};
      const Vec3 q = g.closest_point(v, p, frame);
      double nearest = std::numeric_limits<double>::infinity(), plane_offset = std::numeric_limits<double>::infinity();
      for(const auto& f : d.faces)
      {
        const Vec3 a = points[f[0]], b = points[f[1]], c = points[f[2]];
        nearest = (std::min)(nearest, squared_distance_to_triangle(p, a, b, c));
        const Vec3 n = cross(b - a, c - a);
        if(squared_distance_to_triangle(q, a, b, c) < 1e-24)
          plane_offset = (std::min)(plane_offset, std::abs(dot(frame, n) / std::sqrt(squared_length(n)) - 1));
      }
      const double excess = std::sqrt(squared_length(q - p)) - std::sqrt(nearest);
      worst_excess = (std::max)(worst_excess, excess);
      if(excess > 1e-12) ++worse;
      if(!(plane_offset < 1e-12)) ++bad_frames;
      at = q;
    }
  }
  CHECK_MSG(worse == 0, "%d of %d projections are farther than the closest point (by up to %g)", worse, trials, worst_excess);
  CHECK_MSG(bad_frames == 0, "%d of %d frames are not the normal of a face through the point", bad_frames, trials);
}

int main()
{
  test_regular_tetrahedron();
  test_derivatives_against_finite_differences();
  test_powered_derivatives_against_finite_differences();
  test_hessian_positive_definite();
  test_max_step();
  test_min_norm_point_of_hull();
  test_positive_cbrt();
  test_lattice_optimization();
  test_laplacian_rule_keeps_validity();
  test_sliding_boundary_on_a_cube();
  test_largest_angle_edge();
  test_symmetric_eigen();
  test_boundary_classes_on_a_cone();
  test_corner_of_a_detected_crease();
  test_caps_kept_flat();
  test_flat_cap_removed();
  test_flat_cap_on_a_plane_face();
  test_volume_budget_shared_again();
  test_volume_budget_weights();
  test_volume_budget_commits_the_move_taken();
  test_volume_budget_concurrent_cross_terms();
  test_face_matching_against_a_map();
  test_interface_between_subdomains();
  test_sizing_field();
  test_constrained_vertices_stay();
  test_parameter_orders();
  test_bad_input_is_rejected();
  test_threads_do_not_change_the_result();
  test_many_colours();
  test_triangle_energy_basics();
  test_triangle_derivatives_against_finite_differences();
  test_triangle_max_step();
  test_surface_sphere();
  test_surface_open_square();
  test_surface_bad_input_is_rejected();
  test_time_limit(); // last: the tests above draw their inputs from one random sequence
  test_volume_bound_per_subdomain(); // after it: draws from the sequence too
  // Last, as they draw from the shared generator the tests above use.
  test_time_limit_in_set_up();
  test_projection_of_a_non_finite_trial();
  test_results_do_not_depend_on_units();
  test_invariants_over_random_meshes();
  test_projection_walk_finds_the_closest_point();
  return vmo_test::finish();
}
