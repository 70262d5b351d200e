// SPDX-License-Identifier: GPL-3.0-or-later
// Variational optimization of a Mesh_complex_3_in_triangulation_3, such as
// the output of CGAL::make_mesh_3, with fixed connectivity.
#ifndef CGAL_VARIATIONAL_OPTIMIZE_MESH_3_H
#define CGAL_VARIATIONAL_OPTIMIZE_MESH_3_H

#include <CGAL/Variational_mesh_optimization/internal/boundary_caps.h>
#include <CGAL/Variational_mesh_optimization/internal/compact_mesh.h>
#include <CGAL/Variational_mesh_optimization/internal/optimizer_kernel.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedral_boundary.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedron_element.h>
#include <CGAL/Variational_mesh_optimization/internal/working_frame.h>
#include <CGAL/Variational_mesh_optimization/parameters.h>
#include <CGAL/Variational_mesh_optimization/remove_cells_outside_complex.h>
#include <CGAL/Handle_hash_function.h>
#include <CGAL/number_utils.h>
#include <CGAL/Mesh_optimization_return_code.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <cstdint>
#include <iterator>
#include <map>
#include <memory>
#include <stdexcept>
#include <unordered_map>
#include <vector>

namespace CGAL {

/// Improves the shape (and, with `mu < 1`, the size) of the tetrahedra of
/// `c3t3` by the variational method of Jiao, Wang & Zha, moving vertices only:
/// the triangulation keeps its combinatorics (but see `remove_outside_cells`;
/// and with `remove_boundary_caps(A)` flat boundary caps leave the complex,
/// their other facets joining it), and every finite cell of the triangulation (in the complex or not) stays
/// positively oriented.
///
/// The elements are the cells in the complex. Vertices of dimension 3 (inside
/// a subdomain) move. With `fixed_boundary(false)`, vertices of dimension 2
/// slide on the facets in the complex of their surface patch (the input
/// surface as it was; interfaces between subdomains too), vertices of
/// dimension 1 along the edges in the complex of their curve, each projected
/// back after every move (unless `do_project(false)`); corners (dimension 0)
/// stay, and so do vertices the normal-tensor test of
/// internal/boundary_geometry.h finds at a sharp point (`feature_angle`,
/// default 60 degrees). Vertices on the convex hull of the triangulation move
/// only as far as the hull stays convex (so the infinite cells stay valid),
/// unless `remove_outside_cells(true)`: the triangulation is then first cut
/// down to the domain (Variational_mesh_optimization/remove_cells_outside_complex.h),
/// and neither the outside cells nor the hull hold boundary vertices back;
/// vertices with `get(vertex_is_constrained_map, v)` true always stay.
///
/// Moving vertices breaks the Delaunay (regular) property of the
/// triangulation: do not run CGAL's refinement or ODT / Lloyd / exude after it.
///
/// Named parameters: see `Variational_mesh_optimization::optimize_tetrahedral_mesh`;
/// `vertex_is_constrained_map` here maps `Vertex_handle` to `bool`.
///
/// Returns why the run stopped: `MAX_ITERATION_NUMBER_REACHED`,
/// `CONVERGENCE_REACHED`, `TIME_LIMIT_REACHED`, `CANT_IMPROVE_ANYMORE`,
/// `ALL_VERTICES_FROZEN`, or `BOUND_REACHED` when the callback stopped it.
template <class C3T3, class NamedParameters = parameters::Default_named_parameters>
Mesh_optimization_return_code variational_optimize_mesh_3(C3T3& c3t3,
                                                          const NamedParameters& np = parameters::default_values())
{
  namespace VMO = Variational_mesh_optimization;
  using VMO::internal::Vec3;
  using Kernel = VMO::internal::Optimizer_kernel<VMO::internal::Tetrahedron_element>;
  using Tr = typename C3T3::Triangulation;
  using Vertex_handle = typename Tr::Vertex_handle;
  using GT = typename Tr::Geom_traits;

  VMO::internal::Kernel_options options = VMO::internal::kernel_options_from(np);
  Tr& tr = c3t3.triangulation();
  using parameters::choose_parameter;
  using parameters::get_parameter;
  // Once the triangulation covers the domain only, its hull need not stay convex.
  const bool hull_is_boundary =
    choose_parameter(get_parameter(np, VMO::internal_np::remove_outside_cells), false) && tr.dimension() == 3;
  if(hull_is_boundary) VMO::remove_cells_outside_complex(c3t3);

  std::unordered_map<Vertex_handle, std::uint32_t, Handle_hash_function> index;
  std::vector<Vertex_handle> handles;
  std::vector<Vec3> x;
  index.reserve(tr.number_of_vertices());
  for(auto vit = tr.finite_vertices_begin(); vit != tr.finite_vertices_end(); ++vit)
  {
    const auto p = tr.geom_traits().construct_point_3_object()(tr.point(vit));
    index.emplace(vit, std::uint32_t(handles.size()));
    handles.push_back(vit);
    x.push_back(Vec3{CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z())});
  }

  // Cells in the complex carry energy; the other finite cells only have to
  // stay valid. CGAL's finite cells are positively oriented.
  std::vector<Kernel::Element_vertices> elements;
  elements.reserve(tr.number_of_finite_cells());
  auto add_cell = [&](auto c) {
    Kernel::Element_vertices e;
    for(int k = 0; k < 4; ++k) e[k] = index.at(c->vertex(k));
    elements.push_back(e);
  };
  std::vector<typename Tr::Cell_handle> complex_cells; // the energy elements' cells
  for(auto cit = c3t3.cells_in_complex_begin(); cit != c3t3.cells_in_complex_end(); ++cit)
  {
    add_cell(cit);
    complex_cells.push_back(cit);
  }
  const std::size_t number_of_energy_elements = elements.size();
  for(auto cit = tr.finite_cells_begin(); cit != tr.finite_cells_end(); ++cit)
    if(!c3t3.is_in_complex(cit)) add_cell(cit);

  // Vertices on the convex hull of the triangulation move too, but an
  // infinite cell stays valid only while no point lies beyond its finite
  // facet: the hull must stay convex. Each hull facet, with any hull vertex
  // next to one of its corners in place of the cell's opposite vertex, makes
  // one more element without energy that must stay positive; a closed surface
  // that is convex at every facet's neighbourhood is convex. Where such a
  // neighbour is already in the facet's plane (flat parts of the hull), the
  // element is flat and only has to stay not negative (the kernel's rule for
  // elements without energy that start flat).
  std::vector<Vertex_handle> stuck_on_hull;
  if(tr.dimension() == 3 && !hull_is_boundary)
  {
    std::vector<typename Tr::Facet> hull_facets; // as the facet of the finite cell
    std::unordered_map<Vertex_handle, std::vector<Vertex_handle>, Handle_hash_function> hull_neighbours;
    std::vector<typename Tr::Cell_handle> infinite_cells;
    tr.incident_cells(tr.infinite_vertex(), std::back_inserter(infinite_cells));
    for(auto c : infinite_cells)
    {
      const auto n = c->neighbor(c->index(tr.infinite_vertex()));
      const int j = n->index(c);
      hull_facets.push_back({n, j});
      for(int a = 0; a < 4; ++a)
        for(int b = 0; b < 4; ++b)
          if(a != j && b != j && a != b) hull_neighbours[n->vertex(a)].push_back(n->vertex(b));
    }
    auto point = [&](Vertex_handle v) { return tr.geom_traits().construct_point_3_object()(tr.point(v)); };
    for(const auto& [n, j] : hull_facets)
    {
      std::vector<Vertex_handle> near;
      for(int a = 0; a < 4; ++a)
        if(a != j)
          for(Vertex_handle w : hull_neighbours[n->vertex(a)])
            if(w != n->vertex(0) && w != n->vertex(1) && w != n->vertex(2) && w != n->vertex(3)) near.push_back(w);
      std::sort(near.begin(), near.end(), [&](Vertex_handle a, Vertex_handle b) { return index.at(a) < index.at(b); });
      near.erase(std::unique(near.begin(), near.end()), near.end());
      for(Vertex_handle w : near)
      {
        Kernel::Element_vertices e;
        typename GT::Point_3 p[4];
        for(int k = 0; k < 4; ++k)
        {
          const Vertex_handle v = k == j ? w : n->vertex(k);
          e[k] = index.at(v);
          p[k] = point(v);
        }
        if(tr.geom_traits().orientation_3_object()(p[0], p[1], p[2], p[3]) != NEGATIVE)
          elements.push_back(e);
        else // not convex there (not from a valid triangulation): keep it as it is
          for(int k = 0; k < 4; ++k) stuck_on_hull.push_back(k == j ? w : n->vertex(k));
      }
    }
  }

  auto constrained = choose_parameter(get_parameter(np, internal_np::vertex_is_constrained),
                                      Constant_property_map<Vertex_handle, bool>(false));
  const bool fixed = choose_parameter(get_parameter(np, VMO::internal_np::fixed_boundary), true);
  const bool project = choose_parameter(get_parameter(np, internal_np::do_project), true);
  const double feature_angle = choose_parameter(get_parameter(np, VMO::internal_np::feature_angle), 60.0);
  if(!(feature_angle > 0 && feature_angle <= 180)) throw std::invalid_argument("feature_angle must lie in (0, 180]");
  std::vector<std::uint8_t> motion(handles.size(), 0);
  for(std::size_t i = 0; i < handles.size(); ++i)
  {
    const Vertex_handle v = handles[i];
    const int dimension = c3t3.in_dimension(v);
    if((dimension == 3 || (dimension >= 1 && !fixed)) && !get(constrained, v)) motion[i] = 3;
  }
  for(Vertex_handle v : stuck_on_hull) motion[index.at(v)] = 0;
  const double cap_angle = choose_parameter(get_parameter(np, VMO::internal_np::remove_boundary_caps), 0.0);
  if(!(cap_angle >= 0 && cap_angle < 180)) throw std::invalid_argument("remove_boundary_caps must lie in (0, 180) degrees");
  const bool remove_caps = cap_angle > 0 && !fixed;

  std::vector<Vec3> user_points, initial;
  const VMO::internal::Working_frame frame = VMO::internal::enter_working_frame(x, options, user_points, initial);
  VMO::internal::Compact_mesh<4> mesh =
    VMO::internal::make_compact_mesh<4>(x, elements, number_of_energy_elements, motion);
  std::vector<Vec3>().swap(x);
  std::vector<Kernel::Element_vertices>().swap(elements);
  // Sliding: the facets in the complex are the input surface, one patch per
  // surface patch index (interfaces between subdomains included), the edges
  // in the complex the input curves, one per curve index; vertices of
  // dimension 0 are corners. CGAL's data decides: no sharp-edge detection.
  std::unique_ptr<VMO::internal::Boundary_geometry> geometry;
  VMO::internal::Boundary_motion sliding;
  VMO::internal::Boundary_description boundary;
  std::vector<std::array<std::uint32_t, 3>> cap_faces;
  std::vector<long long> cell_labels; // subdomain numbers of complex_cells
  const bool out_of_time = options.time_is_up(); // the boundary geometry is the longest phase
  if(!fixed && !out_of_time)
  {
    boundary.feature_angle = feature_angle;
    boundary.detect_feature_edges = false;
    boundary.project = project;
    boundary.surface_tolerance =
      frame.length_to_working(choose_parameter(get_parameter(np, VMO::internal_np::surface_tolerance), 0.0));
    boundary.volume_tolerance = choose_parameter(get_parameter(np, VMO::internal_np::volume_tolerance), 1e-3);
    if(!(boundary.surface_tolerance >= 0)) throw std::invalid_argument("surface_tolerance must not be negative");
    if(!(boundary.volume_tolerance >= 0)) throw std::invalid_argument("volume_tolerance must not be negative");
    // Vertices where the boundary is sharp but no feature edge passes (a
    // smooth-domain mesh of a sharp object) slide, kept from cutting it.
    boundary.cone_tip_tolerance = choose_parameter(get_parameter(np, VMO::internal_np::deviation_tolerance), 0.05);
    boundary.slide_detected_corners = true; // no detection here: for consistency with the array front end
    if(!(boundary.cone_tip_tolerance >= 0)) throw std::invalid_argument("deviation_tolerance must not be negative");
    // Each subdomain's boundary, for the volume bound: the facets of its
    // cells that no cell of the same subdomain shares, out of the cell.
    std::map<typename C3T3::Subdomain_index, std::uint32_t> subdomain_number;
    for(auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c)
      subdomain_number.emplace(c3t3.subdomain_index(c), 0);
    std::uint32_t next_subdomain = 0;
    for(auto& entry : subdomain_number) entry.second = next_subdomain++;
    if(remove_caps)
      for(auto c : complex_cells) cell_labels.push_back(subdomain_number.at(c3t3.subdomain_index(c)));
    for(auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c)
      for(int i = 0; i < 4; ++i)
      {
        const auto mirror = c->neighbor(i);
        if(c3t3.is_in_complex(mirror) && c3t3.subdomain_index(mirror) == c3t3.subdomain_index(c)) continue;
        const int* p = VMO::internal::Tetrahedron_element::relabel(i);
        std::array<std::uint32_t, 3> t;
        for(int k = 0; k < 3; ++k) t[k] = mesh.position_of[index.at(c->vertex(p[k + 1]))];
        boundary.volume_faces.push_back(t);
        boundary.volume_face_subdomain.push_back(subdomain_number.at(c3t3.subdomain_index(c)));
      }
    std::map<typename C3T3::Surface_patch_index, long long> patch_number;
    for(auto f = c3t3.facets_in_complex_begin(); f != c3t3.facets_in_complex_end(); ++f)
    {
      // Orient the facet out of its cell in the complex (of the smaller
      // subdomain index, for an interface), so the enclosed volume is measured.
      auto c = f->first;
      int i = f->second;
      const auto mirror = c->neighbor(i);
      if(!c3t3.is_in_complex(c) && !c3t3.is_in_complex(mirror)) continue; // bounds no element
      if(!c3t3.is_in_complex(c) ||
         (c3t3.is_in_complex(mirror) && c3t3.subdomain_index(mirror) < c3t3.subdomain_index(c)))
      {
        i = mirror->index(c);
        c = mirror;
      }
      const int* p = VMO::internal::Tetrahedron_element::relabel(i);
      std::array<std::uint32_t, 3> t;
      for(int k = 0; k < 3; ++k) t[k] = mesh.position_of[index.at(c->vertex(p[k + 1]))];
      boundary.faces.push_back(t);
      const auto it = patch_number.emplace(c3t3.surface_patch_index(*f), (long long)patch_number.size()).first;
      boundary.face_label.push_back(it->second);
    }
    std::map<typename C3T3::Curve_index, long long> curve_number;
    for(auto e = c3t3.edges_in_complex_begin(); e != c3t3.edges_in_complex_end(); ++e)
    {
      const auto c = e->first;
      boundary.marked_edges.push_back({mesh.position_of[index.at(c->vertex(e->second))],
                                       mesh.position_of[index.at(c->vertex(e->third))]});
      const auto it = curve_number.emplace(c3t3.curve_index(*e), (long long)curve_number.size()).first;
      boundary.edge_label.push_back(it->second);
    }
    boundary.corner.assign(handles.size(), 0);
    for(std::size_t i = 0; i < handles.size(); ++i)
      if(c3t3.in_dimension(handles[i]) == 0) boundary.corner[mesh.position_of[i]] = 1;
    // Spend the volume budget where it buys quality.
    boundary.budget_weight = VMO::internal::volume_budget_weights(mesh.points, mesh.elements, mesh.number_of_energy_elements);
    geometry = std::make_unique<VMO::internal::Boundary_geometry>(mesh.points, boundary, mesh.motion);
    sliding.frames = geometry->frames();
    sliding.on_geometry = geometry->on_geometry();
    sliding.caps = VMO::internal::cap_elements(mesh.elements, mesh.number_of_energy_elements, boundary.faces);
    sliding.flat_caps = geometry->caps_kept_flat(mesh.elements, sliding.caps);
    if(remove_caps) cap_faces = boundary.faces;
    VMO::internal::Boundary_geometry* g = geometry.get();
    sliding.project = [g](std::uint32_t v, const Vec3& p, Vec3& frame) { return g->project(v, p, frame); };
    sliding.accept = [g](std::uint32_t v, const Vec3& y) { g->accept(v, y); };
    // Each iteration, the budget left goes to the vertices of the elements
    // that are still bad, most to those of the worst.
    sliding.before_iteration = [g, &mesh] {
      g->share_budget(VMO::internal::volume_budget_weights(mesh.points, mesh.elements, mesh.number_of_energy_elements));
    };
    sliding.concurrent_step_fits = [g](const std::vector<Vec3>& moves) { return g->concurrent_step_fits(moves); };
  }
  VMO::Optimization_result result;
  if(out_of_time) result = VMO::internal::time_limit_in_set_up();
  else if(remove_caps)
    result = VMO::internal::optimize_removing_caps(mesh, cell_labels, true, cap_faces, boundary, *geometry,
                                                   sliding, (std::max)(cap_angle, 180 - feature_angle), options);
  else
  {
    Kernel kernel(mesh.points, mesh.elements, mesh.number_of_energy_elements, mesh.motion, fixed ? nullptr : &sliding);
    result = kernel.run(options);
  }

  auto weight = tr.geom_traits().compute_weight_3_object();
  auto make_weighted = tr.geom_traits().construct_weighted_point_3_object();
  using Bare_point = typename GT::Point_3;
  for(std::size_t i = 0; i < handles.size(); ++i)
  {
    if(mesh.motion[mesh.position_of[i]] == 0) continue;
    const Vertex_handle v = handles[i];
    const Vec3& q = mesh.points[mesh.position_of[i]];
    if(!frame.identity && q == initial[i]) continue; // given back exactly as it came
    const Vec3 p = frame.to_user(q);
    v->set_point(make_weighted(Bare_point(p[0], p[1], p[2]), weight(tr.point(v))));
  }
  // Caps taken out leave the complex, in the order they were taken: their
  // facets in the complex leave it, the two others join it with their patch.
  for(std::size_t t : result.removed_caps)
  {
    const auto cell = complex_cells[t];
    typename C3T3::Surface_patch_index patch{};
    bool found = false;
    for(int i = 0; i < 4; ++i)
      if(c3t3.is_in_complex(cell, i))
      {
        if(!found) patch = c3t3.surface_patch_index(cell, i);
        found = true;
        c3t3.remove_from_complex(cell, i);
      }
    for(int i = 0; i < 4; ++i)
      if(!c3t3.is_in_complex(cell, i) && found && c3t3.is_in_complex(cell->neighbor(i))) c3t3.add_to_complex(cell, i, patch);
    c3t3.remove_from_complex(cell);
  }
  if(hull_is_boundary && !result.removed_caps.empty()) VMO::remove_cells_outside_complex(c3t3);
  return result.code;
}

} // namespace CGAL

#endif
