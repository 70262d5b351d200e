// SPDX-License-Identifier: GPL-3.0-or-later
// Tests on CGAL meshes: the quality measures against CGAL's own, the C3T3
// front end on a raw Mesh_3 mesh of a real CGAL sample (validity of every
// finite cell with CGAL's exact predicate, fixed vertices and connectivity
// kept, worst angle raised), the worst-element guard on an already optimized
// Mesh_3 mesh, the array front end on random Delaunay tetrahedralizations,
// and sliding on Mesh_3 meshes of fandisk, with its features protected and
// without (the vertices at its sharp edges then slide under a deviation bound).
#include "mesh_generation.h"
#include "test_support.h"

#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Mesh_3/min_dihedral_angle.h>
#include <CGAL/Mesh_3/radius_ratio.h>
#include <CGAL/Variational_mesh_optimization/internal/aabb_trees.h>
#include <CGAL/Variational_mesh_optimization/internal/boundary_geometry.h>
#include <CGAL/Variational_mesh_optimization/optimize_tetrahedral_mesh.h>
#include <CGAL/Variational_mesh_optimization/tetrahedral_mesh_quality.h>
#include <CGAL/variational_optimize_mesh_3.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/global_control.h>
#endif

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace VMO = CGAL::Variational_mesh_optimization;
using K = vmo_tools::Kernel;
using Point = K::Point_3;
using vmo_tools::C3T3;
using Triangle_tree = VMO::internal::Triangle_tree_of<K, std::vector<K::Triangle_3>::const_iterator>;
using Segment_tree = VMO::internal::Segment_tree_of<K, std::vector<K::Segment_3>::const_iterator>;

static VMO::Point_array to_array(const Point& p) { return {p.x(), p.y(), p.z()}; }

// Reads a closed surface; a file that cannot be read is a failed check.
static bool read_surface_or_fail(const std::string& file, vmo_tools::Surface& surface)
{
  try { surface = vmo_tools::read_closed_surface(file); }
  catch(const std::exception& e)
  {
    std::printf("%s\n", e.what());
    CHECK(false);
    return false;
  }
  return true;
}

// Our per-tetrahedron measures agree with CGAL's on every cell of a mesh.
static void test_quality_measures_match_cgal(const C3T3& c3t3)
{
  const auto& tr = c3t3.triangulation();
  double worst_angle = 0, worst_min = 0, worst_rr = 0;
  std::size_t n = 0;
  static const int edges[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
  for(auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c)
  {
    const auto t = tr.tetrahedron(c);
    const auto a = VMO::dihedral_angles(to_array(t[0]), to_array(t[1]), to_array(t[2]), to_array(t[3]));
    double our_min_sine_angle = 180;
    for(int e = 0; e < 6; ++e)
    {
      int o[2], m = 0;
      for(int v = 0; v < 4; ++v)
        if(v != edges[e][0] && v != edges[e][1]) o[m++] = v;
      const double cgal = std::abs(CGAL::approximate_dihedral_angle(t[edges[e][0]], t[edges[e][1]], t[o[0]], t[o[1]]));
      worst_angle = (std::max)(worst_angle, std::abs(cgal - a[e]));
      our_min_sine_angle = (std::min)(our_min_sine_angle, (std::min)(a[e], 180 - a[e]));
    }
    // CGAL's minimum_dihedral_angle is an asin: it folds angles over 90 degrees.
    worst_min = (std::max)(worst_min, std::abs(double(CGAL::Mesh_3::minimum_dihedral_angle(t)) - our_min_sine_angle));
    const double rr = VMO::radius_ratio(to_array(t[0]), to_array(t[1]), to_array(t[2]), to_array(t[3]));
    worst_rr = (std::max)(worst_rr, std::abs(double(CGAL::Mesh_3::radius_ratio(t, K())) - rr));
    ++n;
  }
  CHECK(n > 1000);
  CHECK_MSG(worst_angle < 1e-6, "dihedral angles differ from CGAL's by up to %.3g degrees", worst_angle);
  CHECK_MSG(worst_min < 1e-6, "minimum dihedral differs from CGAL's by up to %.3g degrees", worst_min);
  CHECK_MSG(worst_rr < 1e-9, "radius ratio differs from CGAL's by up to %.3g", worst_rr);
}

struct Cell_record
{
  std::size_t invalid_finite_cells = 0;
  std::size_t points_beyond_hull = 0; // (hull facet, finite vertex) pairs on the wrong side
  double min_angle_movable = 180, max_angle_movable = 0;
  double min_angle_all = 180, max_angle_all = 0;
};

template <class Complex>
static Cell_record inspect(const Complex& c3t3)
{
  const auto& tr = c3t3.triangulation();
  Cell_record r;
  for(auto c = tr.finite_cells_begin(); c != tr.finite_cells_end(); ++c)
  {
    const auto t = tr.tetrahedron(c);
    if(CGAL::orientation(t[0], t[1], t[2], t[3]) != CGAL::POSITIVE) ++r.invalid_finite_cells;
    if(!c3t3.is_in_complex(c)) continue;
    const auto a = VMO::dihedral_angles(to_array(t[0]), to_array(t[1]), to_array(t[2]), to_array(t[3]));
    const double lo = *std::min_element(a.begin(), a.end()), hi = *std::max_element(a.begin(), a.end());
    r.min_angle_all = (std::min)(r.min_angle_all, lo);
    r.max_angle_all = (std::max)(r.max_angle_all, hi);
    bool movable = false;
    for(int k = 0; k < 4; ++k) movable = movable || c3t3.in_dimension(c->vertex(k)) == 3;
    if(!movable) continue;
    r.min_angle_movable = (std::min)(r.min_angle_movable, lo);
    r.max_angle_movable = (std::max)(r.max_angle_movable, hi);
  }
  // Infinite cells are valid while the hull is convex: no finite vertex
  // beyond the plane of a hull facet (as the facet of its finite cell, whose
  // opposite vertex is on the inner side).
  std::vector<typename std::decay_t<decltype(tr)>::Cell_handle> infinite_cells;
  tr.incident_cells(tr.infinite_vertex(), std::back_inserter(infinite_cells));
  for(auto c : infinite_cells)
  {
    const auto n = c->neighbor(c->index(tr.infinite_vertex()));
    const int j = n->index(c);
    Point p[4];
    for(int k = 0; k < 4; ++k) p[k] = tr.point(n->vertex(k)).point();
    for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
    {
      Point q[4] = {p[0], p[1], p[2], p[3]};
      q[j] = tr.point(v).point();
      if(CGAL::orientation(q[0], q[1], q[2], q[3]) == CGAL::NEGATIVE) ++r.points_beyond_hull;
    }
  }
  return r;
}

static void test_c3t3_front_end(C3T3& c3t3)
{
  auto& tr = c3t3.triangulation();
  using Vertex_handle = C3T3::Vertex_handle;
  std::map<Vertex_handle, Point> fixed_points;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
    if(c3t3.in_dimension(v) < 3) fixed_points[v] = tr.point(v).point();
  std::vector<std::array<Vertex_handle, 4>> cells;
  for(auto c = tr.finite_cells_begin(); c != tr.finite_cells_end(); ++c)
    cells.push_back({c->vertex(0), c->vertex(1), c->vertex(2), c->vertex(3)});

  const Cell_record before = inspect(c3t3);
  CHECK(before.invalid_finite_cells == 0);
  std::vector<VMO::Iteration_report> history;
  const auto code = CGAL::variational_optimize_mesh_3(
    c3t3, VMO::parameters::iteration_callback([&](const VMO::Iteration_report& r) {
            history.push_back(r);
            return true;
          }).number_of_iterations(10));
  const Cell_record after = inspect(c3t3);
  CHECK(code == CGAL::MAX_ITERATION_NUMBER_REACHED || code == CGAL::CONVERGENCE_REACHED);
  CHECK_MSG(after.invalid_finite_cells == 0, "%zu finite cells lost their positive orientation",
            after.invalid_finite_cells);
  bool fixed_kept = true;
  for(const auto& [v, p] : fixed_points)
    if(tr.point(v).point() != p) fixed_kept = false;
  CHECK(fixed_kept);
  std::size_t i = 0;
  bool same_cells = tr.number_of_finite_cells() == cells.size();
  for(auto c = tr.finite_cells_begin(); same_cells && c != tr.finite_cells_end(); ++c, ++i)
    for(int k = 0; k < 4; ++k) same_cells = same_cells && c->vertex(k) == cells[i][k];
  CHECK(same_cells);
  CHECK_MSG(after.min_angle_movable > before.min_angle_movable + 1.0,
            "min dihedral over cells with a free vertex %.3f -> %.3f", before.min_angle_movable, after.min_angle_movable);
  CHECK_MSG(after.max_angle_movable < before.max_angle_movable - 1.0,
            "max dihedral over cells with a free vertex %.3f -> %.3f", before.max_angle_movable, after.max_angle_movable);
  CHECK(after.min_angle_all >= before.min_angle_all);
  CHECK(after.max_angle_all <= before.max_angle_all);
  bool monotone = !history.empty();
  for(std::size_t k = 1; k < history.size(); ++k)
    monotone = monotone && history[k].min_angle >= history[k - 1].min_angle &&
               history[k].max_angle <= history[k - 1].max_angle;
  CHECK(monotone);
  // The end's polish of the extremes runs after the callback's last report
  // (with the boundary fixed too) and must not make them worse.
  CHECK_MSG(!history.empty() && after.min_angle_movable >= history.back().min_angle - 1e-6 &&
              after.max_angle_movable <= history.back().max_angle + 1e-6,
            "the end's polish made the extremes worse: %.4f / %.4f -> %.4f / %.4f", history.back().min_angle,
            history.back().max_angle, after.min_angle_movable, after.max_angle_movable);
  std::printf("raw Mesh_3: min dihedral over cells with a free vertex %.2f -> %.2f, max %.2f -> %.2f\n",
              before.min_angle_movable, after.min_angle_movable, before.max_angle_movable, after.max_angle_movable);
}

// The C3T3 front end with sliding surface vertices: every finite cell stays
// positive, curve and corner vertices stay, surface vertices stay on the
// input facets of the complex, and the worst angles do not get worse.
static void test_c3t3_sliding(const vmo_tools::Surface& surface, double size)
{
  C3T3 c3t3;
  vmo_tools::make_raw_mesh_3(surface, size, c3t3);
  auto& tr = c3t3.triangulation();
  using Triangle = K::Triangle_3;
  std::vector<Triangle> input;
  for(auto f = c3t3.facets_in_complex_begin(); f != c3t3.facets_in_complex_end(); ++f)
    input.push_back(tr.triangle(*f));
  Triangle_tree tree(input.begin(), input.end());
  tree.accelerate_distance_queries();
  std::map<C3T3::Vertex_handle, Point> start;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v) start[v] = tr.point(v).point();
  std::vector<C3T3::Vertex_handle> hull;
  tr.adjacent_vertices(tr.infinite_vertex(), std::back_inserter(hull));
  const Cell_record before = inspect(c3t3);
  CHECK(before.points_beyond_hull == 0);
  auto subdomain_volumes = [&] {
    std::map<C3T3::Subdomain_index, double> volume;
    for(auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c)
      volume[c3t3.subdomain_index(c)] += tr.tetrahedron(c).volume();
    return volume;
  };
  const auto volumes_before = subdomain_volumes();
  CGAL::variational_optimize_mesh_3(c3t3, VMO::parameters::fixed_boundary(false).number_of_iterations(10));
  const Cell_record after = inspect(c3t3);
  CHECK(after.invalid_finite_cells == 0);
  // Each subdomain's volume within the default bound, 0.1%.
  const auto volumes_after = subdomain_volumes();
  CHECK(volumes_after.size() == volumes_before.size());
  double largest_change = 0;
  for(const auto& [index, v] : volumes_before)
    largest_change = (std::max)(largest_change, std::abs(volumes_after.at(index) - v) / v);
  CHECK_MSG(largest_change <= 1e-3 * (1 + 1e-9), "a subdomain's volume changed by %.4g%%", 100 * largest_change);
  CHECK_MSG(after.points_beyond_hull == 0, "%zu vertices beyond a hull facet", after.points_beyond_hull);
  std::size_t hull_moved = 0;
  for(auto v : hull) hull_moved += tr.point(v).point() != start[v];
  CHECK_MSG(hull_moved > hull.size() / 4, "%zu of %zu hull vertices moved", hull_moved, hull.size());
  bool curves_kept = true;
  double farthest = 0;
  std::size_t surface_moved = 0;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
  {
    const int d = c3t3.in_dimension(v);
    if(d < 2 && tr.point(v).point() != start[v]) curves_kept = false;
    if(d == 2)
    {
      farthest = (std::max)(farthest, std::sqrt(tree.squared_distance(tr.point(v).point())));
      if(tr.point(v).point() != start[v]) ++surface_moved;
    }
  }
  CHECK(curves_kept);
  CHECK(surface_moved > 100);
  CHECK_MSG(farthest <= 1e-6 * vmo_tools::bounding_box_diagonal(surface), "a surface vertex is %.3g off", farthest);
  CHECK(after.min_angle_all >= before.min_angle_all);
  CHECK(after.max_angle_all <= before.max_angle_all);
  std::printf("C3T3 sliding: %zu surface vertices moved (%zu of %zu on the hull), farthest %.3g; min dihedral %.2f -> "
              "%.2f, max %.2f -> %.2f; volume change %.4f%%\n",
              surface_moved, hull_moved, hull.size(), farthest, before.min_angle_all, after.min_angle_all, before.max_angle_all,
              after.max_angle_all, 100 * largest_change);
}

// remove_boundary_caps(170) on the raw hand: flat caps leave the complex,
// the facets in the complex stay exactly the faces between a cell in it and
// one outside, every cell stays positive and the hull convex, surface
// vertices stay on the input, and the worst angles beat the run without.
// With remove_outside_cells(true) too, the caps leave the triangulation.
static void test_c3t3_removing_caps(const vmo_tools::Surface& surface, double size)
{
  const double diagonal = vmo_tools::bounding_box_diagonal(surface);
  C3T3 plain, capped, peeled;
  vmo_tools::make_raw_mesh_3(surface, size, plain);
  vmo_tools::make_raw_mesh_3(surface, size, capped);
  vmo_tools::make_raw_mesh_3(surface, size, peeled);
  using Triangle = K::Triangle_3;
  std::vector<Triangle> input;
  for(auto f = plain.facets_in_complex_begin(); f != plain.facets_in_complex_end(); ++f)
    input.push_back(plain.triangulation().triangle(*f));
  Triangle_tree tree(input.begin(), input.end());
  tree.accelerate_distance_queries();
  const std::size_t cells = plain.number_of_cells_in_complex();
  CHECK(std::size_t(capped.number_of_cells_in_complex()) == cells);
  CGAL::variational_optimize_mesh_3(plain, VMO::parameters::fixed_boundary(false));
  CGAL::variational_optimize_mesh_3(capped, VMO::parameters::fixed_boundary(false).remove_boundary_caps(170.0));
  CGAL::variational_optimize_mesh_3(
    peeled, VMO::parameters::fixed_boundary(false).remove_boundary_caps(170.0).remove_outside_cells(true));
  const Cell_record a = inspect(plain), b = inspect(capped), c = inspect(peeled);
  const std::size_t removed = cells - capped.number_of_cells_in_complex();
  CHECK_MSG(removed > 0 && removed < cells / 100, "%zu of %zu cells removed", removed, cells);
  CHECK(b.invalid_finite_cells == 0 && b.points_beyond_hull == 0 && c.invalid_finite_cells == 0);
  // Facets in the complex that bound no cell of it (Mesh_3 leaves a few)
  // are not the caps' business: their number must not change.
  auto facet_counts = [](const C3T3& m, std::size_t& unmarked_boundary, std::size_t& stray) {
    unmarked_boundary = stray = 0;
    const auto& tr = m.triangulation();
    for(auto f = tr.finite_facets_begin(); f != tr.finite_facets_end(); ++f)
    {
      const bool in = m.is_in_complex(f->first), out = m.is_in_complex(f->first->neighbor(f->second));
      if(in != out && !m.is_in_complex(*f)) ++unmarked_boundary;
      if(in == out && m.is_in_complex(*f)) ++stray;
    }
  };
  std::size_t plain_unmarked, plain_stray;
  facet_counts(plain, plain_unmarked, plain_stray);
  for(const C3T3* m : {&capped, &peeled})
  {
    std::size_t unmarked, stray;
    facet_counts(*m, unmarked, stray);
    CHECK_MSG(unmarked == 0 && stray == plain_stray,
              "%zu facets between the complex and the outside not in it, %zu in it that bound nothing (%zu before)",
              unmarked, stray, plain_stray);
    const auto& tr = m->triangulation();
    double farthest = 0;
    for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
      if(m->in_dimension(v) == 2) farthest = (std::max)(farthest, std::sqrt(tree.squared_distance(tr.point(v).point())));
    CHECK_MSG(farthest <= 1e-6 * diagonal, "a surface vertex is %.3g off", farthest);
  }
  CHECK(peeled.triangulation().number_of_finite_cells() == std::size_t(peeled.number_of_cells_in_complex()));
  CHECK(b.min_angle_all >= a.min_angle_all && b.max_angle_all < a.max_angle_all);
  std::printf("C3T3 remove_boundary_caps(170): %zu of %zu cells removed; min / max dihedral %.2f / %.2f (without: %.2f / "
              "%.2f; outside cells removed too: %.2f / %.2f)\n",
              removed, cells, b.min_angle_all, b.max_angle_all, a.min_angle_all, a.max_angle_all, c.min_angle_all,
              c.max_angle_all);
}

// Mesh_3's full pipeline (perturb + exude) output is already good: the
// guard must keep the worst angles from getting worse, for both energies.
static void test_guard_on_optimized_mesh(const vmo_tools::Surface& surface, double size)
{
  for(double mu : {1.0, 0.5})
  {
    vmo_tools::Domain domain(surface);
    namespace P = CGAL::parameters;
#if CGAL_VERSION_MAJOR >= 6
    vmo_tools::Criteria criteria(P::facet_angle(25).facet_size(size).facet_distance(size / 10).cell_radius_edge_ratio(3).cell_size(size));
    C3T3 c3t3 = CGAL::make_mesh_3<C3T3>(domain, criteria);
#else
    vmo_tools::Criteria criteria(P::facet_angle = 25, P::facet_size = size, P::facet_distance = size / 10,
                                 P::cell_radius_edge_ratio = 3, P::cell_size = size);
    C3T3 c3t3 = CGAL::make_mesh_3<C3T3>(domain, criteria);
#endif
    const Cell_record before = inspect(c3t3);
    CGAL::variational_optimize_mesh_3(c3t3, VMO::parameters::mu(mu).number_of_iterations(10));
    const Cell_record after = inspect(c3t3);
    CHECK(after.invalid_finite_cells == 0);
    CHECK_MSG(after.min_angle_all >= before.min_angle_all && after.max_angle_all <= before.max_angle_all,
              "mu %.1f: optimized Mesh_3 mesh: min %.3f -> %.3f, max %.3f -> %.3f", mu, before.min_angle_all,
              after.min_angle_all, before.max_angle_all, after.max_angle_all);
  }
}

// Sliding the boundary of a raw Mesh_3 mesh (as arrays): the mesh stays
// valid, boundary vertices stay on the input boundary (checked with an AABB
// tree of the input boundary faces built here), the worst angles of the mesh
// do not get worse, and fewer slivers are left than with the boundary fixed.
static void test_sliding_boundary(const VMO::IO::Medit_mesh& raw, double diagonal)
{
  using Triangle = K::Triangle_3;
  const auto faces = VMO::internal::boundary_faces(raw.tetrahedra);
  std::vector<Triangle> input;
  std::vector<char> on_boundary(raw.vertices.size(), 0);
  auto P = [&](int v) { return Point(raw.vertices[v][0], raw.vertices[v][1], raw.vertices[v][2]); };
  for(const auto& f : faces)
  {
    input.push_back(Triangle(P(f[0]), P(f[1]), P(f[2])));
    for(auto v : f) on_boundary[v] = 1;
  }
  Triangle_tree tree(input.begin(), input.end());
  tree.accelerate_distance_queries();

  auto fixed = raw.vertices, sliding = raw.vertices;
  VMO::optimize_tetrahedral_mesh(fixed, raw.tetrahedra, CGAL::parameters::number_of_iterations(10));
  // The callback sees each iteration's report before the end's polish of
  // the extremes, which must not make them worse.
  VMO::Iteration_report last_seen;
  const auto r = VMO::optimize_tetrahedral_mesh(
    sliding, raw.tetrahedra,
    VMO::parameters::fixed_boundary(false)
      .iteration_callback([&](const VMO::Iteration_report& report) {
        last_seen = report;
        return true;
      })
      .number_of_iterations(10));
  CHECK(last_seen.iteration == r.history.back().iteration);
  CHECK_MSG(r.history.back().min_angle >= last_seen.min_angle && r.history.back().max_angle <= last_seen.max_angle,
            "the end's polish made the extremes worse: %.4f / %.4f -> %.4f / %.4f", last_seen.min_angle,
            last_seen.max_angle, r.history.back().min_angle, r.history.back().max_angle);
#ifdef CGAL_LINKED_WITH_TBB
  {
    // One thread gives the same mesh: projection, the volume budget and
    // polishing's joint moves (its random searches are seeded by their edge).
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    auto single = raw.vertices;
    VMO::optimize_tetrahedral_mesh(single, raw.tetrahedra, VMO::parameters::fixed_boundary(false).number_of_iterations(10));
    CHECK_MSG(single == sliding, "the sliding run on a raw Mesh_3 mesh differs between 1 and 2 threads");
  }
#endif
  const auto q_raw = VMO::tetrahedral_mesh_quality(raw.vertices, raw.tetrahedra);
  const auto q_fixed = VMO::tetrahedral_mesh_quality(fixed, raw.tetrahedra);
  const auto q_slide = VMO::tetrahedral_mesh_quality(sliding, raw.tetrahedra);
  CHECK(q_slide.inverted_or_flat == 0);
  double worst = 0;
  std::size_t moved = 0;
  for(std::size_t v = 0; v < sliding.size(); ++v)
  {
    if(!on_boundary[v]) continue;
    worst = (std::max)(worst, std::sqrt(tree.squared_distance(Point(sliding[v][0], sliding[v][1], sliding[v][2]))));
    if(sliding[v] != raw.vertices[v]) ++moved;
  }
  CHECK(moved > 100);
  CHECK_MSG(worst <= 1e-6 * diagonal, "a boundary vertex is %.3g from the input boundary", worst);
  CHECK(r.max_distance_to_input_boundary <= 1e-6 * diagonal);
  // Caps, tetrahedra with two faces on the boundary, keep the shape the
  // surface gives them (DESIGN notes): compare the others.
  std::map<std::array<std::uint32_t, 3>, int> boundary_face;
  for(auto f : faces)
  {
    std::sort(f.begin(), f.end());
    boundary_face[f] = 1;
  }
  std::vector<char> cap(raw.tetrahedra.size(), 0);
  std::size_t caps = 0;
  for(std::size_t t = 0; t < raw.tetrahedra.size(); ++t)
  {
    int on = 0;
    for(int k = 0; k < 4; ++k)
    {
      std::array<std::uint32_t, 3> f;
      int m = 0;
      for(int j = 0; j < 4; ++j)
        if(j != k) f[m++] = std::uint32_t(raw.tetrahedra[t][j]);
      std::sort(f.begin(), f.end());
      on += int(boundary_face.count(f));
    }
    cap[t] = on >= 2;
    caps += cap[t];
  }
  auto not_cap = [&](std::size_t t) { return !cap[t]; };
  const auto n_raw = VMO::tetrahedral_mesh_quality(raw.vertices, raw.tetrahedra, not_cap);
  const auto n_fixed = VMO::tetrahedral_mesh_quality(fixed, raw.tetrahedra, not_cap);
  const auto n_slide = VMO::tetrahedral_mesh_quality(sliding, raw.tetrahedra, not_cap);
  // The guard's bound leaves the caps out, so the other tetrahedra do not
  // fall to a cap's level: their worst angles do not get worse.
  CHECK_MSG(n_slide.min_dihedral_angle >= n_raw.min_dihedral_angle && n_slide.max_dihedral_angle <= n_raw.max_dihedral_angle,
            "tetrahedra that are not caps: raw %.2f / %.2f, sliding %.2f / %.2f", n_raw.min_dihedral_angle,
            n_raw.max_dihedral_angle, n_slide.min_dihedral_angle, n_slide.max_dihedral_angle);
  CHECK(q_slide.min_dihedral_angle >= q_raw.min_dihedral_angle);
  CHECK(q_slide.max_dihedral_angle <= q_raw.max_dihedral_angle);
  // Sliding is not yet better than the fixed boundary on every measure (see
  // the notes of issue 3); what it must do already is fix more slivers.
  CHECK_MSG(q_slide.tetrahedra_with_min_angle_below_10 < q_fixed.tetrahedra_with_min_angle_below_10,
            "tetrahedra under 10 degrees: fixed %zu, sliding %zu", q_fixed.tetrahedra_with_min_angle_below_10,
            q_slide.tetrahedra_with_min_angle_below_10);
  std::printf("sliding boundary, %zu caps left out: min dihedral fixed %.2f, sliding %.2f; max %.2f, %.2f\n", caps,
              n_fixed.min_dihedral_angle, n_slide.min_dihedral_angle, n_fixed.max_dihedral_angle,
              n_slide.max_dihedral_angle);
  std::printf("sliding boundary: min dihedral raw %.2f, fixed %.2f, sliding %.2f; max %.2f, %.2f, %.2f; %zu boundary "
              "vertices moved, farthest %.3g from the input\n",
              q_raw.min_dihedral_angle, q_fixed.min_dihedral_angle, q_slide.min_dihedral_angle, q_raw.max_dihedral_angle,
              q_fixed.max_dihedral_angle, q_slide.max_dihedral_angle, moved, worst);
}

// Delaunay tetrahedralizations of random points: the hull is the boundary.
static void test_random_delaunay_meshes()
{
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  for(int trial = 0; trial < 4; ++trial)
  {
    CGAL::Delaunay_triangulation_3<K> dt;
    for(int i = 0; i < 3000; ++i) dt.insert(Point(u(rng), u(rng), u(rng)));
    std::map<CGAL::Delaunay_triangulation_3<K>::Vertex_handle, int> id;
    std::vector<std::array<double, 3>> points;
    for(auto v = dt.finite_vertices_begin(); v != dt.finite_vertices_end(); ++v)
    {
      id[v] = int(points.size());
      points.push_back(to_array(v->point()));
    }
    std::vector<std::array<int, 4>> tets;
    for(auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c)
      tets.push_back({id[c->vertex(0)], id[c->vertex(1)], id[c->vertex(2)], id[c->vertex(3)]});
    const auto before = VMO::tetrahedral_mesh_quality(points, tets);
    const bool newton = trial % 2 == 0;
    if(newton)
      VMO::optimize_tetrahedral_mesh(points, tets, VMO::parameters::mu(trial == 0 ? 1.0 : 0.5).number_of_iterations(10));
    else // the step control alone, with a rule that would invert cells unchecked
      VMO::optimize_tetrahedral_mesh(points, tets,
                                     VMO::parameters::direction_rule(VMO::Direction_rule::LAPLACIAN)
                                       .worst_element_guard(false)
                                       .number_of_iterations(10));
    const auto after = VMO::tetrahedral_mesh_quality(points, tets);
    CHECK_MSG(after.inverted_or_flat == 0, "trial %d: %zu inverted tetrahedra", trial, after.inverted_or_flat);
    if(newton)
      CHECK_MSG(after.min_dihedral_angle >= before.min_dihedral_angle, "trial %d: min dihedral %.3f -> %.3f", trial,
                before.min_dihedral_angle, after.min_dihedral_angle);
  }
}

// A Mesh_3 mesh with protected features (fandisk, detect_features at 60
// degrees): with the boundary sliding, corners do not move, curve vertices
// stay on the input curves (the edges in the complex), surface vertices on
// the input surface, no finite cell is inverted, and the worst angle is
// better than with the boundary fixed.
static void test_c3t3_with_features(const std::string& file)
{
  vmo_tools::Surface surface;
  if(!read_surface_or_fail(file, surface)) return;
  const double diagonal = vmo_tools::bounding_box_diagonal(surface), size = diagonal / 30;
  vmo_tools::Feature_c3t3 fixed, sliding;
  vmo_tools::make_raw_mesh_3_with_features(surface, size, fixed);
  vmo_tools::make_raw_mesh_3_with_features(surface, size, sliding);
  auto& tr = sliding.triangulation();
  using Triangle = K::Triangle_3;
  using Segment = K::Segment_3;
  std::vector<Triangle> facets;
  std::vector<Segment> curves;
  for(auto f = sliding.facets_in_complex_begin(); f != sliding.facets_in_complex_end(); ++f) facets.push_back(tr.triangle(*f));
  for(auto e = sliding.edges_in_complex_begin(); e != sliding.edges_in_complex_end(); ++e)
    curves.push_back(Segment(tr.point(e->first->vertex(e->second)).point(), tr.point(e->first->vertex(e->third)).point()));
  Triangle_tree facet_tree(
    facets.begin(), facets.end());
  Segment_tree curve_tree(
    curves.begin(), curves.end());
  std::map<vmo_tools::Feature_c3t3::Vertex_handle, Point> start;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v) start[v] = tr.point(v).point();
  CHECK(!curves.empty() && sliding.number_of_vertices_in_complex() > 0);
  // Fandisk's hull has flat parts (its flat faces): those vertices slide too.
  std::vector<vmo_tools::Feature_c3t3::Vertex_handle> hull;
  tr.adjacent_vertices(tr.infinite_vertex(), std::back_inserter(hull));

  CGAL::variational_optimize_mesh_3(fixed, CGAL::parameters::number_of_iterations(10));
  CGAL::variational_optimize_mesh_3(sliding, VMO::parameters::fixed_boundary(false).number_of_iterations(10));
  const Cell_record f = inspect(fixed), s = inspect(sliding);
  CHECK(s.invalid_finite_cells == 0 && f.invalid_finite_cells == 0);
  CHECK(s.points_beyond_hull == 0 && f.points_beyond_hull == 0);
  bool corners_kept = true;
  double off_curve = 0, off_surface = 0;
  std::size_t curve_moved = 0, surface_moved = 0;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
  {
    const Point p = tr.point(v).point();
    const int d = sliding.in_dimension(v);
    if(d == 0 && p != start[v]) corners_kept = false;
    if(d == 1)
    {
      off_curve = (std::max)(off_curve, std::sqrt(curve_tree.squared_distance(p)));
      curve_moved += p != start[v];
    }
    if(d == 2)
    {
      off_surface = (std::max)(off_surface, std::sqrt(facet_tree.squared_distance(p)));
      surface_moved += p != start[v];
    }
  }
  std::size_t hull_moved = 0;
  for(auto v : hull) hull_moved += tr.point(v).point() != start[v];
  CHECK(corners_kept);
  CHECK(curve_moved > 20 && surface_moved > 100);
  CHECK_MSG(hull_moved > hull.size() / 4, "%zu of %zu hull vertices moved", hull_moved, hull.size());
  CHECK_MSG(off_curve <= 1e-6 * diagonal, "a curve vertex is %.3g off its input curve", off_curve);
  CHECK_MSG(off_surface <= 1e-6 * diagonal, "a surface vertex is %.3g off the input surface", off_surface);
  CHECK_MSG(s.min_angle_all > f.min_angle_all, "min dihedral: fixed %.2f, sliding %.2f", f.min_angle_all, s.min_angle_all);
  std::printf("features (%s): %zu curve and %zu surface vertices moved (%zu of %zu on the hull); min / max dihedral "
              "fixed %.2f / %.2f, sliding %.2f / %.2f\n", file.c_str(), curve_moved, surface_moved, hull_moved, hull.size(),
              f.min_angle_all, f.max_angle_all, s.min_angle_all, s.max_angle_all);
}

// With remove_outside_cells, the triangulation keeps only what covers the
// domain: all of it goes for fandisk (a ball), and the result is a valid
// triangulation data structure with every finite cell positive; features are
// kept as before, and boundary vertices are no longer held back by flat
// outside cells or the hull's convexity. The elephant's boundary has genus 3:
// peeling keeps the outside cells of its tunnels, and the result is valid too.
template <class Complex>
static bool covers_domain_only(const Complex& c3t3, std::size_t cells_in_complex, std::size_t vertices,
                               std::size_t outside_left)
{
  const auto& tr = c3t3.triangulation();
  bool facets_bound_cells = true;
  for(auto f = c3t3.facets_in_complex_begin(); f != c3t3.facets_in_complex_end(); ++f)
    facets_bound_cells = facets_bound_cells && (c3t3.is_in_complex(f->first) || c3t3.is_in_complex(f->first->neighbor(f->second)));
  bool hull_on_region = true; // each infinite cell lies on a cell left
  std::vector<typename std::decay_t<decltype(tr)>::Cell_handle> infinite_cells;
  tr.incident_cells(tr.infinite_vertex(), std::back_inserter(infinite_cells));
  for(auto c : infinite_cells) hull_on_region = hull_on_region && !tr.is_infinite(c->neighbor(c->index(tr.infinite_vertex())));
  return tr.tds().is_valid() && facets_bound_cells && hull_on_region && infinite_cells.size() == tr.number_of_cells() - tr.number_of_finite_cells() &&
         c3t3.number_of_cells_in_complex() == cells_in_complex && tr.number_of_vertices() == vertices &&
         tr.number_of_finite_cells() == cells_in_complex + outside_left;
}

static void test_removing_outside_cells(const std::string& folder)
{
  vmo_tools::Surface surface;
  if(!read_surface_or_fail(folder + "fandisk.off", surface)) return;
  const double diagonal = vmo_tools::bounding_box_diagonal(surface), size = diagonal / 30;
  vmo_tools::Feature_c3t3 kept, removed;
  vmo_tools::make_raw_mesh_3_with_features(surface, size, kept);
  vmo_tools::make_raw_mesh_3_with_features(surface, size, removed);
  auto& tr = removed.triangulation();
  const std::size_t cells = removed.number_of_cells_in_complex(), vertices = tr.number_of_vertices();
  CHECK(tr.number_of_finite_cells() > cells);
  std::map<vmo_tools::Feature_c3t3::Vertex_handle, Point> start;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v) start[v] = tr.point(v).point();
  std::vector<K::Triangle_3> facets;
  for(auto f = removed.facets_in_complex_begin(); f != removed.facets_in_complex_end(); ++f) facets.push_back(tr.triangle(*f));
  Triangle_tree facet_tree(
    facets.begin(), facets.end());

  const std::size_t left = VMO::remove_cells_outside_complex(removed);
  CHECK_MSG(left == 0, "%zu outside cells left on a ball", left);
  CHECK(covers_domain_only(removed, cells, vertices, left));
  CHECK(VMO::remove_cells_outside_complex(removed) == 0); // nothing more to do

  const auto options = VMO::parameters::fixed_boundary(false).number_of_iterations(10);
  CGAL::variational_optimize_mesh_3(kept, options);
  CGAL::variational_optimize_mesh_3(removed, VMO::parameters::remove_outside_cells(true, options));
  const Cell_record k = inspect(kept), r = inspect(removed);
  CHECK(r.invalid_finite_cells == 0 && k.invalid_finite_cells == 0);
  CHECK(covers_domain_only(removed, cells, vertices, 0));
  bool corners_kept = true;
  double off_surface = 0;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
  {
    const Point p = tr.point(v).point();
    if(removed.in_dimension(v) == 0 && p != start[v]) corners_kept = false;
    if(removed.in_dimension(v) == 2) off_surface = (std::max)(off_surface, std::sqrt(facet_tree.squared_distance(p)));
  }
  CHECK(corners_kept);
  CHECK_MSG(off_surface <= 1e-6 * diagonal, "a surface vertex is %.3g off the input surface", off_surface);
  CHECK_MSG(r.min_angle_all > k.min_angle_all, "min dihedral: outside cells kept %.2f, removed %.2f", k.min_angle_all,
            r.min_angle_all);
  // With a surface tolerance too, caps can open by denting the boundary,
  // which the hull's convexity forbade: each surface vertex stays within the
  // tolerance of the input surface.
  vmo_tools::Feature_c3t3 tolerant;
  vmo_tools::make_raw_mesh_3_with_features(surface, size, tolerant);
  const double tolerance = 1e-3 * diagonal;
  CGAL::variational_optimize_mesh_3(tolerant, VMO::parameters::remove_outside_cells(
                                                true, VMO::parameters::surface_tolerance(tolerance, options)));
  const Cell_record t = inspect(tolerant);
  CHECK(t.invalid_finite_cells == 0 && covers_domain_only(tolerant, cells, vertices, 0));
  double off_tolerant = 0;
  for(auto v = tolerant.triangulation().finite_vertices_begin(); v != tolerant.triangulation().finite_vertices_end(); ++v)
    if(tolerant.in_dimension(v) == 2)
      off_tolerant = (std::max)(off_tolerant, std::sqrt(facet_tree.squared_distance(tolerant.triangulation().point(v).point())));
  CHECK_MSG(off_tolerant <= tolerance * (1 + 1e-9), "a surface vertex is %.3g off, beyond the tolerance %.3g",
            off_tolerant, tolerance);
  CHECK_MSG(t.min_angle_all > r.min_angle_all, "min dihedral: on the surface %.2f, within the tolerance %.2f",
            r.min_angle_all, t.min_angle_all);
  std::printf("remove_outside_cells (fandisk with features): min / max dihedral kept %.2f / %.2f, removed %.2f / %.2f, "
              "removed with surface tolerance 1e-3 of the diagonal %.2f / %.2f (%.2g off)\n",
              k.min_angle_all, k.max_angle_all, r.min_angle_all, r.max_angle_all, t.min_angle_all, t.max_angle_all,
              off_tolerant / diagonal);

  vmo_tools::Surface elephant;
  if(!read_surface_or_fail(folder + "elephant.off", elephant)) return;
  C3T3 handles;
  vmo_tools::make_raw_mesh_3(elephant, vmo_tools::bounding_box_diagonal(elephant) / 30, handles);
  const std::size_t elephant_cells = handles.number_of_cells_in_complex();
  const std::size_t elephant_vertices = handles.triangulation().number_of_vertices();
  const std::size_t outside = handles.triangulation().number_of_finite_cells() - elephant_cells;
  const std::size_t elephant_left = VMO::remove_cells_outside_complex(handles);
  CHECK_MSG(elephant_left > 0 && elephant_left < outside / 2, "%zu of %zu outside cells left", elephant_left, outside);
  CHECK(covers_domain_only(handles, elephant_cells, elephant_vertices, elephant_left));
  const Cell_record before = inspect(handles);
  CGAL::variational_optimize_mesh_3(handles, VMO::parameters::remove_outside_cells(true, options));
  const Cell_record after = inspect(handles);
  CHECK(after.invalid_finite_cells == 0);
  CHECK(covers_domain_only(handles, elephant_cells, elephant_vertices, elephant_left));
  CHECK(after.min_angle_all > before.min_angle_all && after.max_angle_all < before.max_angle_all);
  std::printf("remove_outside_cells (elephant, genus 3): %zu of %zu outside cells left; min / max dihedral %.2f / %.2f -> "
              "%.2f / %.2f\n", elephant_left, outside, before.min_angle_all, before.max_angle_all, after.min_angle_all,
              after.max_angle_all);
}

// Fandisk meshed as a smooth domain (no protected features): Mesh_3's
// facets cut its sharp edges, and vertices there have normals spread like a
// cone tip but no feature edge. They slide (they used to stay), and the
// deviation bound keeps the boundary from cutting the sharp edges further:
// the result's boundary facets (sampled) stay within the bound of the input
// facets, and each such vertex's input position within it of the result.
static void test_sharp_object_meshed_smooth(const std::string& file)
{
  vmo_tools::Surface surface;
  if(!read_surface_or_fail(file, surface)) return;
  const double diagonal = vmo_tools::bounding_box_diagonal(surface);
  C3T3 fixed, sliding;
  vmo_tools::make_raw_mesh_3(surface, diagonal / 30, fixed);
  vmo_tools::make_raw_mesh_3(surface, diagonal / 30, sliding);
  auto& tr = sliding.triangulation();
  // The input boundary, and its vertices' classes as the geometry sees them
  // with cone tips kept as corners.
  std::map<C3T3::Vertex_handle, std::uint32_t> id;
  std::vector<VMO::internal::Vec3> points;
  std::vector<C3T3::Vertex_handle> handles;
  VMO::internal::Boundary_description d;
  using Triangle = K::Triangle_3;
  std::vector<Triangle> input;
  double edge_sum = 0;
  for(auto f = sliding.facets_in_complex_begin(); f != sliding.facets_in_complex_end(); ++f)
  {
    const Triangle t = tr.triangle(*f);
    input.push_back(t);
    std::array<std::uint32_t, 3> face;
    for(int k = 0, j = 0; k < 4; ++k)
    {
      if(k == f->second) continue;
      const auto v = f->first->vertex(k);
      auto it = id.find(v);
      if(it == id.end())
      {
        it = id.emplace(v, std::uint32_t(points.size())).first;
        points.push_back(to_array(tr.point(v).point()));
        handles.push_back(v);
      }
      face[j++] = it->second;
    }
    d.faces.push_back(face);
    for(int k = 0; k < 3; ++k) edge_sum += std::sqrt(CGAL::squared_distance(t[k], t[(k + 1) % 3]));
  }
  const double mean_edge = edge_sum / (3.0 * input.size());
  d.detect_feature_edges = false;
  std::vector<std::uint8_t> motion(points.size(), 3);
  const VMO::internal::Boundary_geometry classes(points, d, motion);
  std::vector<C3T3::Vertex_handle> tips;
  for(std::size_t v = 0; v < points.size(); ++v)
    if(classes.vertex_class(v) == VMO::internal::Boundary_geometry::CORNER) tips.push_back(handles[v]);
  std::map<C3T3::Vertex_handle, Point> start;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v) start[v] = tr.point(v).point();

  CGAL::variational_optimize_mesh_3(fixed, CGAL::parameters::number_of_iterations(10));
  CGAL::variational_optimize_mesh_3(sliding, VMO::parameters::fixed_boundary(false).number_of_iterations(10));
  const Cell_record f = inspect(fixed), s = inspect(sliding);
  CHECK(s.invalid_finite_cells == 0 && s.points_beyond_hull == 0);
  std::size_t tips_moved = 0;
  for(auto v : tips) tips_moved += tr.point(v).point() != start[v];
  CHECK_MSG(tips.size() > 20 && tips_moved > tips.size() / 4, "%zu of %zu cone tips moved", tips_moved, tips.size());

  Triangle_tree input_tree(input.begin(), input.end());
  input_tree.accelerate_distance_queries();
  std::vector<Triangle> result;
  for(auto c = sliding.facets_in_complex_begin(); c != sliding.facets_in_complex_end(); ++c) result.push_back(tr.triangle(*c));
  Triangle_tree result_tree(result.begin(), result.end());
  result_tree.accelerate_distance_queries();
  double off_surface = 0, away = 0, uncovered = 0;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
    if(sliding.in_dimension(v) == 2) off_surface = (std::max)(off_surface, std::sqrt(input_tree.squared_distance(tr.point(v).point())));
  for(const Triangle& t : result) // centroids and quarters of the edges
  {
    away = (std::max)(away, std::sqrt(input_tree.squared_distance(CGAL::centroid(t))));
    for(int k = 0; k < 3; ++k)
      for(double w : {0.25, 0.5, 0.75})
        away = (std::max)(away, std::sqrt(input_tree.squared_distance(t[k] + w * (t[(k + 1) % 3] - t[k]))));
  }
  for(auto v : tips) uncovered = (std::max)(uncovered, std::sqrt(result_tree.squared_distance(start[v])));
  // The bound: 0.05 of the mean edge, three times that where the star is
  // poor. It holds a cone tip's own input position (with the bound lifted,
  // deviation_tolerance 10, one ended 0.17 edges off the result). The
  // surface vertices around the sharp edges slide unbounded, on the
  // facets that cut them: the facets move up to 0.13 edges off the input
  // even with the cone tips held (deviation_tolerance 0); 0.18 here.
  const double bound = 3 * 0.05 * mean_edge;
  CHECK_MSG(off_surface <= 1e-6 * diagonal, "a surface vertex is %.3g off the input surface", off_surface);
  CHECK_MSG(away <= 0.25 * mean_edge, "the boundary is %.3g (%.3g edges) off its input", away, away / mean_edge);
  CHECK_MSG(uncovered <= bound, "a cone tip's input position is %.3g (%.3g edges) off the result", uncovered, uncovered / mean_edge);
  CHECK_MSG(s.min_angle_all > f.min_angle_all, "min dihedral: fixed %.2f, sliding %.2f", f.min_angle_all, s.min_angle_all);
  std::printf("smooth-domain fandisk: %zu of %zu cone tips moved; boundary within %.3f edges of the input, tips within "
              "%.3f; min / max dihedral fixed %.2f / %.2f, sliding %.2f / %.2f\n", tips_moved, tips.size(), away / mean_edge,
              uncovered / mean_edge, f.min_angle_all, f.max_angle_all, s.min_angle_all, s.max_angle_all);
}

int main(int argc, char** argv)
{
  const std::string file = argc > 1 ? argv[1] : "hand.off";
  vmo_tools::Surface surface;
  if(!read_surface_or_fail(file, surface)) return vmo_test::finish();
  const double size = vmo_tools::bounding_box_diagonal(surface) / 30;
  C3T3 c3t3;
  vmo_tools::make_raw_mesh_3(surface, size, c3t3);
  std::printf("%s: raw Mesh_3 mesh with %zu cells\n", file.c_str(), std::size_t(c3t3.number_of_cells_in_complex()));
  test_quality_measures_match_cgal(c3t3);
  test_sliding_boundary(VMO::IO::c3t3_to_medit(c3t3), vmo_tools::bounding_box_diagonal(surface));
  test_c3t3_front_end(c3t3);
  test_guard_on_optimized_mesh(surface, size);
  test_c3t3_sliding(surface, size);
  test_c3t3_removing_caps(surface, size);
  test_random_delaunay_meshes();
  const std::size_t slash = file.find_last_of('/');
  const std::string folder = slash == std::string::npos ? std::string() : file.substr(0, slash + 1);
  test_c3t3_with_features(folder + "fandisk.off");
  test_sharp_object_meshed_smooth(folder + "fandisk.off");
  test_removing_outside_cells(folder);
  return vmo_test::finish();
}
