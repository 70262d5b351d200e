// Tests of the shared kernel on plain arrays: every gradient and Hessian the
// code uses against central finite differences, the step bound, and the
// array front end on jittered lattices (validity with CGAL's exact
// predicate, fixed vertices, guard, thread independence, parameters).
#include <CGAL/Variational_mesh_optimization/optimize_tetrahedral_mesh.h>
#include <CGAL/Variational_mesh_optimization/tetrahedral_mesh_quality.h>

#include "test_support.h"

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/global_control.h>
#endif

#include <algorithm>
#include <functional>
#include <cmath>
#include <random>
#include <vector>

namespace VMO = CGAL::Variational_mesh_optimization;
using VMO::internal::Sym3;
using VMO::internal::Tetrahedron_element;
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
  double worst_gradient = 0, worst_hessian = 0, worst_value = 0;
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
    for(int attempt = 0; attempt < 50; ++attempt)
    {
      for(int c = 0; c < 3; ++c) m.points[v][c] = original[v][c] + uniform(-jitter, jitter);
      bool ok = true;
      for(const auto& t : m.tets)
        if(std::find(t.begin(), t.end(), int(v)) != t.end())
        {
          const Vec3 x[4] = {m.points[t[0]], m.points[t[1]], m.points[t[2]], m.points[t[3]]};
          ok = ok && Tetrahedron_element::is_positive_exact(x);
        }
      if(ok) break;
      m.points[v] = original[v];
    }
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
// even though no edge is sharp; a flat apex is a surface vertex; the border
// of the open cone is a feature curve.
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
  }
}

// Two subdomains in a cube (x below and above the middle): the interface
// slides in its plane, each subdomain keeps its volume.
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
// larger than with a uniform size. Bad sizes are refused.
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
      (cx < 3 ? l : r) += vol[t];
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
  CHECK_MSG(r_growing > r_uniform + 0.01, "right/left volume: uniform %.3f, growing field %.3f", r_uniform, r_growing);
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
#else
  std::printf("TBB not linked: thread independence not tested\n");
#endif
}

int main()
{
  test_regular_tetrahedron();
  test_derivatives_against_finite_differences();
  test_powered_derivatives_against_finite_differences();
  test_hessian_positive_definite();
  test_max_step();
  test_positive_cbrt();
  test_lattice_optimization();
  test_laplacian_rule_keeps_validity();
  test_sliding_boundary_on_a_cube();
  test_symmetric_eigen();
  test_boundary_classes_on_a_cone();
  test_interface_between_subdomains();
  test_sizing_field();
  test_constrained_vertices_stay();
  test_parameter_orders();
  test_bad_input_is_rejected();
  test_threads_do_not_change_the_result();
  return vmo_test::finish();
}
