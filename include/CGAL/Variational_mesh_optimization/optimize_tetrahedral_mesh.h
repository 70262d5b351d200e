// SPDX-License-Identifier: GPL-3.0-or-later
// Front end for codes that hold a tetrahedral mesh as plain arrays.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_OPTIMIZE_TETRAHEDRAL_MESH_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_OPTIMIZE_TETRAHEDRAL_MESH_H

#include <CGAL/Variational_mesh_optimization/internal/boundary_caps.h>
#include <CGAL/Variational_mesh_optimization/internal/compact_mesh.h>
#include <CGAL/Variational_mesh_optimization/internal/optimizer_kernel.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedral_boundary.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedron_element.h>
#include <CGAL/Variational_mesh_optimization/internal/working_frame.h>
#include <CGAL/Variational_mesh_optimization/parameters.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <type_traits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {

/// Marks the vertices that lie on a boundary face of the mesh (a face of
/// exactly one tetrahedron).
template <class TetRange>
std::vector<bool> boundary_vertices(std::size_t number_of_points, const TetRange& tets)
{
  std::vector<bool> on_boundary(number_of_points, false);
  for(const auto& f : internal::boundary_faces(tets))
    for(std::uint32_t v : f) on_boundary[v] = true;
  return on_boundary;
}

namespace internal {

// The optional ranges of the array front end, copied into plain vectors of
// vertex indices (checked) and labels.
template <class NamedParameters>
void read_boundary_ranges(const NamedParameters& np, std::size_t n, std::size_t number_of_tets,
                          std::vector<std::array<std::uint32_t, 3>>& triangles, std::vector<long long>& triangle_labels,
                          std::vector<std::array<std::uint32_t, 2>>& edges, std::vector<long long>& edge_labels,
                          std::vector<long long>& tet_labels, bool& has_tet_labels)
{
  using CGAL::parameters::get_parameter_reference;
  auto index = [n](long long v, const char* what, std::size_t i) {
    if(v < 0 || static_cast<unsigned long long>(v) >= n)
      throw std::invalid_argument(std::string(what) + " " + std::to_string(i) + " refers to vertex " + std::to_string(v) +
                                  " but there are " + std::to_string(n) + " points");
    return std::uint32_t(v);
  };
  auto read_triangles = [&](const auto& range) {
    std::size_t i = 0;
    for(const auto& t : range)
    {
      triangles.push_back({index((long long)t[0], "boundary triangle", i), index((long long)t[1], "boundary triangle", i),
                           index((long long)t[2], "boundary triangle", i)});
      triangle_labels.push_back((long long)t[3]);
      ++i;
    }
  };
  auto read_edges = [&](const auto& range) {
    std::size_t i = 0;
    for(const auto& e : range)
    {
      edges.push_back({index((long long)e[0], "feature edge", i), index((long long)e[1], "feature edge", i)});
      edge_labels.push_back((long long)e[2]);
      ++i;
    }
  };
  auto read_labels = [&](const auto& range) {
    for(const auto& l : range) tet_labels.push_back((long long)l);
    if(tet_labels.size() != number_of_tets)
      throw std::invalid_argument("tetrahedron_subdomains has " + std::to_string(tet_labels.size()) +
                                  " labels for " + std::to_string(number_of_tets) + " tetrahedra");
    has_tet_labels = true;
  };
  auto dispatch = [](const auto& value, const auto& reader) {
    if constexpr(!std::is_same<std::decay_t<decltype(value)>, CGAL::internal_np::Param_not_found>::value) reader(value);
  };
  dispatch(get_parameter_reference(np, internal_np::boundary_triangles), read_triangles);
  dispatch(get_parameter_reference(np, internal_np::feature_edges), read_edges);
  dispatch(get_parameter_reference(np, internal_np::tetrahedron_subdomains), read_labels);
}

template <class Elements>
std::vector<Optimization_result::Subdomain_volume> subdomain_volumes(const std::vector<Vec3>& points,
                                                                     const Elements& tets,
                                                                     const std::vector<long long>& labels)
{
  std::vector<Optimization_result::Subdomain_volume> volumes;
  std::map<long long, double> sum;
  for(std::size_t t = 0; t < tets.size(); ++t)
  {
    const Vec3 p[4] = {points[tets[t][0]], points[tets[t][1]], points[tets[t][2]], points[tets[t][3]]};
    sum[labels.empty() ? 0 : labels[t]] += Tetrahedron_element::signed_measure(p) / 6;
  }
  for(const auto& [label, v] : sum) volumes.push_back({label, v, v});
  return volumes;
}

} // namespace internal

/// Improves the tetrahedral mesh (`points`, `tets`) in place, keeping its
/// connectivity. `points[i][0..2]` are coordinates; `tets[t][0..3]` index
/// `points` and must be positively oriented
/// (`CGAL::orientation(p0, p1, p2, p3) == CGAL::POSITIVE`).
///
/// Vertices on the boundary (faces of one tetrahedron) and on internal
/// surfaces (faces between tetrahedra of different `tetrahedron_subdomains`
/// labels, or given `boundary_triangles`) stay in place by default. With
/// `fixed_boundary(false)` they move with the geometry: surface vertices in
/// their tangent plane, vertices on feature curves along the curve, corners
/// stay (classes in internal/boundary_geometry.h: patches from
/// `boundary_triangles` labels and the `feature_angle`, default 60 degrees,
/// curves from `feature_edges` and patch borders). After each move they are
/// projected back onto the input surface of their patch or the input polyline
/// of their curve, unless `CGAL::parameters::do_project(false)`. Vertices `v`
/// with `get(vertex_is_constrained_map, v)` true (a property map from the
/// vertex index `std::size_t` to `bool`) always stay. With
/// `remove_boundary_caps(A)` and a sliding boundary, the caps flatter than A
/// degrees at the edge of their two boundary faces leave the energy (see
/// internal/boundary_caps.h); `result.removed_caps` lists them, and the mesh
/// without them is the one the run improved (with them it is still valid).
///
/// Named parameters: `VMO::parameters::mu`, `fixed_boundary`, `feature_angle`,
/// `boundary_triangles`, `feature_edges`, `tetrahedron_subdomains`,
/// `sizing_field`, `remove_boundary_caps`, `convergence_tolerance`, `worst_element_guard`,
/// `iteration_callback`, `energy_exponent`, `polish_worst_elements`,
/// `direction_rule`, and CGAL's `number_of_iterations` (10),
/// `maximum_running_time` (none), `vertex_is_constrained_map`, `do_project`
/// (true), `verbose`.
///
/// Throws std::invalid_argument for an index out of range, a non-finite
/// coordinate, a tetrahedron that is not positively oriented, a tetrahedron
/// given twice, a face shared by more than two tetrahedra or by two on the
/// same side of it (overlapping tetrahedra), or an invalid parameter; the
/// points are then unchanged.
template <class PointRange, class TetRange, class NamedParameters = CGAL::parameters::Default_named_parameters>
Optimization_result optimize_tetrahedral_mesh(PointRange& points, const TetRange& tets,
                                              const NamedParameters& np = CGAL::parameters::default_values())
{
  using internal::Vec3;
  using Kernel = internal::Optimizer_kernel<internal::Tetrahedron_element>;
  internal::Kernel_options options = internal::kernel_options_from(np);

  const std::size_t n = points.size();
  std::vector<Vec3> x(n);
  for(std::size_t i = 0; i < n; ++i)
  {
    x[i] = Vec3{double(points[i][0]), double(points[i][1]), double(points[i][2])};
    if(!std::isfinite(x[i][0]) || !std::isfinite(x[i][1]) || !std::isfinite(x[i][2]))
      throw std::invalid_argument("point " + std::to_string(i) + " has a non-finite coordinate");
  }
  std::vector<Kernel::Element_vertices> elements(tets.size());
  for(std::size_t t = 0; t < tets.size(); ++t)
  {
    for(int k = 0; k < 4; ++k)
    {
      const long long v = static_cast<long long>(tets[t][k]);
      if(v < 0 || static_cast<unsigned long long>(v) >= n)
        throw std::invalid_argument("tetrahedron " + std::to_string(t) + " refers to vertex " + std::to_string(v) +
                                    " but there are " + std::to_string(n) + " points");
      elements[t][k] = std::uint32_t(v);
    }
    const Vec3 p[4] = {x[elements[t][0]], x[elements[t][1]], x[elements[t][2]], x[elements[t][3]]};
    if(!internal::Tetrahedron_element::is_positive_exact(p))
      throw std::invalid_argument("tetrahedron " + std::to_string(t) + " is not positively oriented");
  }
  internal::Misplaced_face bad;
  if(internal::find_misplaced_face(elements, bad))
  {
    const std::string pair = "tetrahedra " + std::to_string(bad.first_tet) + " and " + std::to_string(bad.second_tet);
    const std::string face = "face (" + std::to_string(bad.vertices[0]) + ", " + std::to_string(bad.vertices[1]) + ", " +
                             std::to_string(bad.vertices[2]) + ")";
    switch(bad.kind)
    {
    case internal::Misplaced_face::REPEATED_TETRAHEDRON: throw std::invalid_argument(pair + " have the same vertices");
    case internal::Misplaced_face::SHARED_BY_MORE_THAN_TWO:
      throw std::invalid_argument(face + " is shared by " + std::to_string(bad.tetrahedra) + " tetrahedra, among them " +
                                  std::to_string(bad.first_tet) + " and " + std::to_string(bad.second_tet));
    default: throw std::invalid_argument(pair + " overlap: both lie on the same side of their " + face);
    }
  }

  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  const bool fixed = choose_parameter(get_parameter(np, internal_np::fixed_boundary), true);
  const bool project = choose_parameter(get_parameter(np, CGAL::internal_np::do_project), true);
  const double feature_angle = choose_parameter(get_parameter(np, internal_np::feature_angle), 60.0);
  if(!(feature_angle > 0 && feature_angle <= 180)) throw std::invalid_argument("feature_angle must lie in (0, 180]");
  auto constrained = choose_parameter(get_parameter(np, CGAL::internal_np::vertex_is_constrained),
                                      CGAL::Constant_property_map<std::size_t, bool>(false));
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<std::array<std::uint32_t, 2>> edges;
  std::vector<long long> triangle_labels, edge_labels, tet_labels;
  bool has_tet_labels = false;
  internal::read_boundary_ranges(np, n, tets.size(), triangles, triangle_labels, edges, edge_labels, tet_labels,
                                 has_tet_labels);
  internal::Boundary_description boundary = internal::tetrahedral_boundary_description(
    elements, has_tet_labels ? &tet_labels : nullptr, triangles, triangle_labels, edges, edge_labels);
  boundary.feature_angle = feature_angle;
  boundary.project = project;
  boundary.surface_tolerance = choose_parameter(get_parameter(np, internal_np::surface_tolerance), 0.0);
  boundary.volume_tolerance = choose_parameter(get_parameter(np, internal_np::volume_tolerance), 1e-3);
  if(!(boundary.surface_tolerance >= 0)) throw std::invalid_argument("surface_tolerance must not be negative");
  if(!(boundary.volume_tolerance >= 0)) throw std::invalid_argument("volume_tolerance must not be negative");
  // Vertices where the boundary is sharp but no feature edge passes (a
  // smooth-domain mesh of a sharp object) slide, kept from cutting it.
  boundary.cone_tip_tolerance = choose_parameter(get_parameter(np, internal_np::deviation_tolerance), 0.05);
  boundary.slide_detected_corners = true;
  if(!(boundary.cone_tip_tolerance >= 0)) throw std::invalid_argument("deviation_tolerance must not be negative");
  auto volumes = internal::subdomain_volumes(x, elements, tet_labels);
  std::vector<Vec3> user_points, initial;
  const internal::Working_frame frame = internal::enter_working_frame(x, options, user_points, initial);
  boundary.surface_tolerance = frame.length_to_working(boundary.surface_tolerance);
  if(!fixed && boundary.volume_tolerance < std::numeric_limits<double>::infinity())
    internal::subdomain_boundary_faces(elements, elements.size(), has_tet_labels ? &tet_labels : nullptr,
                                       boundary.volume_faces, boundary.volume_face_subdomain);

  std::vector<std::uint8_t> motion(n, 3);
  for(const auto& f : boundary.faces)
    for(std::uint32_t v : f) motion[v] = fixed ? 0 : 3;
  for(const auto& e : boundary.marked_edges)
    for(std::uint32_t v : e) motion[v] = fixed ? 0 : 3;
  for(std::size_t v = 0; v < n; ++v)
    if(get(constrained, v)) motion[v] = 0;

  internal::Compact_mesh<4> mesh = internal::make_compact_mesh<4>(x, elements, elements.size(), motion);
  std::vector<Vec3>().swap(x);
  std::unique_ptr<internal::Boundary_geometry> geometry;
  internal::Boundary_motion sliding;
  const bool out_of_time = options.time_is_up(); // the boundary geometry is the longest phase
  if(!fixed && !out_of_time)
  {
    for(auto& f : boundary.faces)
      for(std::uint32_t& v : f) v = mesh.position_of[v];
    for(auto& e : boundary.marked_edges)
      for(std::uint32_t& v : e) v = mesh.position_of[v];
    for(auto& f : boundary.volume_faces)
      for(std::uint32_t& v : f) v = mesh.position_of[v];
    // Spend the volume budget where it buys quality.
    boundary.budget_weight =
      internal::volume_budget_weights(mesh.points, mesh.elements, mesh.number_of_energy_elements);
    geometry = std::make_unique<internal::Boundary_geometry>(mesh.points, boundary, mesh.motion);
    sliding.frames = geometry->frames();
    sliding.on_geometry = geometry->on_geometry();
    sliding.caps = internal::cap_elements(mesh.elements, mesh.number_of_energy_elements, boundary.faces);
    sliding.flat_caps = geometry->caps_kept_flat(mesh.elements, sliding.caps);
    internal::Boundary_geometry* g = geometry.get();
    sliding.project = [g](std::uint32_t v, const Vec3& p, Vec3& frame) { return g->project(v, p, frame); };
    sliding.accept = [g](std::uint32_t v, const Vec3& y) { g->accept(v, y); };
    // Each iteration, the budget left goes to the vertices of the elements
    // that are still bad, most to those of the worst.
    sliding.before_iteration = [g, &mesh] {
      g->share_budget(internal::volume_budget_weights(mesh.points, mesh.elements, mesh.number_of_energy_elements));
    };
    sliding.concurrent_step_fits = [g](const std::vector<Vec3>& moves) { return g->concurrent_step_fits(moves); };
  }
  const double cap_angle = choose_parameter(get_parameter(np, internal_np::remove_boundary_caps), 0.0);
  if(!(cap_angle >= 0 && cap_angle < 180)) throw std::invalid_argument("remove_boundary_caps must lie in (0, 180) degrees");
  const bool remove_caps = cap_angle > 0 && !fixed;
  std::vector<std::array<std::uint32_t, 3>> cap_faces;
  if(remove_caps) cap_faces = boundary.faces;
  std::vector<std::array<std::uint32_t, 3>>().swap(boundary.faces); // Boundary_geometry has what it needs
  Optimization_result result;
  if(out_of_time) result = internal::time_limit_in_set_up();
  else if(remove_caps)
    result = internal::optimize_removing_caps(mesh, tet_labels, has_tet_labels, cap_faces, boundary, *geometry,
                                              sliding, (std::max)(cap_angle, 180 - feature_angle), options);
  else
  {
    Kernel kernel(mesh.points, mesh.elements, mesh.number_of_energy_elements, mesh.motion, fixed ? nullptr : &sliding);
    result = kernel.run(options);
  }
  if(geometry) result.max_distance_to_input_boundary = frame.length_to_user(geometry->max_distance_to_input(mesh.points));
  result.caps_kept_flat = sliding.flat_caps.size();
  internal::count_vertex_classes(mesh.motion, geometry.get(), result);
  // Volumes after, in the input numbering (the compact mesh reorders tetrahedra).
  std::vector<Vec3> moved(n);
  for(std::size_t i = 0; i < n; ++i)
  {
    const Vec3& q = mesh.points[mesh.position_of[i]];
    moved[i] = frame.identity ? q : internal::user_position(frame, q, initial[i], user_points[i]);
    for(int c = 0; c < 3; ++c) points[i][c] = moved[i][c];
  }
  std::vector<char> removed(elements.size(), 0);
  for(std::size_t t : result.removed_caps) removed[t] = 1;
  std::vector<Kernel::Element_vertices> kept;
  std::vector<long long> kept_labels;
  for(std::size_t t = 0; t < elements.size(); ++t)
    if(!removed[t])
    {
      kept.push_back(elements[t]);
      if(has_tet_labels) kept_labels.push_back(tet_labels[t]);
    }
  const auto after = internal::subdomain_volumes(moved, kept, kept_labels);
  for(std::size_t s = 0; s < volumes.size(); ++s) volumes[s].after = after[s].before;
  result.subdomain_volumes = volumes;
  return result;
}

} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
