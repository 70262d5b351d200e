// SPDX-License-Identifier: GPL-3.0-or-later
// Variational optimization of a triangle surface mesh: any model of
// FaceListGraph and MutableFaceGraph with a vertex point map
// (CGAL::Surface_mesh, CGAL::Polyhedron_3, CGAL::Linear_cell_complex...).
#ifndef CGAL_VARIATIONAL_OPTIMIZE_SURFACE_MESH_H
#define CGAL_VARIATIONAL_OPTIMIZE_SURFACE_MESH_H

#include <CGAL/Variational_mesh_optimization/optimize_triangle_mesh.h>
#include <CGAL/boost/graph/helpers.h>
#include <CGAL/boost/graph/iterator.h>
#include <CGAL/boost/graph/named_params_helper.h>
#include <CGAL/Named_function_parameters.h>
#include <CGAL/number_utils.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace CGAL {

/// Improves the shape (and, with `mu < 1`, the size) of the triangles of
/// `tm` by the variational method of Jiao, Wang & Zha, moving vertices only
/// (the connectivity stays): vertices slide on the input surface and are
/// projected back onto it, vertices on sharp features slide along them,
/// corners stay, and no face's normal flips against its input normal.
///
/// Features: edges with `get(edge_is_constrained_map, e)` true, border edges,
/// and edges whose two faces' normals turn by more than `feature_angle`
/// (default 60 degrees, like `Polygon_mesh_processing::detect_sharp_edges`).
/// A vertex where features meet, or where a feature turns sharply, is a
/// corner. Vertices with `get(vertex_is_constrained_map, v)` true stay.
///
/// Named parameters: CGAL's `vertex_point_map`, `vertex_index_map`,
/// `geom_traits`, `number_of_iterations` (10), `maximum_running_time`,
/// `vertex_is_constrained_map`, `edge_is_constrained_map`, `do_project`
/// (true), `verbose`; the package's `mu`, `feature_angle`, `fixed_boundary`
/// (default false: border vertices slide along the border), `sizing_field`,
/// `surface_tolerance`, `convergence_tolerance`, `iteration_callback`, and the
/// other parameters of `Variational_mesh_optimization::optimize_triangle_mesh`.
///
/// Throws std::invalid_argument, leaving `tm` unchanged, for a face that is
/// not a triangle, a mesh that is not manifold, or an invalid parameter.
template <class TriangleMesh, class NamedParameters = parameters::Default_named_parameters>
Variational_mesh_optimization::Optimization_result
variational_optimize_surface_mesh(TriangleMesh& tm, const NamedParameters& np = parameters::default_values())
{
  const auto start = std::chrono::steady_clock::now();
  using parameters::choose_parameter;
  using parameters::get_parameter;
  using vertex_descriptor = typename boost::graph_traits<TriangleMesh>::vertex_descriptor;
  using edge_descriptor = typename boost::graph_traits<TriangleMesh>::edge_descriptor;
  using GT = typename GetGeomTraits<TriangleMesh, NamedParameters>::type;
  using Point = typename GT::Point_3;

  auto vpm = choose_parameter(get_parameter(np, internal_np::vertex_point), get_property_map(vertex_point, tm));
  auto vim = get_initialized_vertex_index_map(tm, np);
  auto vertex_constrained = choose_parameter(get_parameter(np, internal_np::vertex_is_constrained),
                                             Constant_property_map<vertex_descriptor, bool>(false));
  auto edge_constrained = choose_parameter(get_parameter(np, internal_np::edge_is_constrained),
                                           Constant_property_map<edge_descriptor, bool>(false));
  const GT gt = choose_parameter<GT>(get_parameter(np, internal_np::geom_traits));

  const std::size_t n = num_vertices(tm);
  std::vector<vertex_descriptor> vertex_of(n);
  std::vector<std::array<double, 3>> points(n);
  std::vector<char> fixed(n, 0);
  for(vertex_descriptor v : vertices(tm))
  {
    const std::size_t i = get(vim, v);
    vertex_of[i] = v;
    const Point& p = get(vpm, v);
    points[i] = {CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z())};
    fixed[i] = get(vertex_constrained, v) ? 1 : 0;
  }
  std::vector<std::array<std::size_t, 3>> triangles;
  triangles.reserve(num_faces(tm));
  std::size_t face_number = 0;
  for(auto f : faces(tm))
  {
    std::array<std::size_t, 3> t{};
    std::size_t k = 0;
    for(auto v : vertices_around_face(halfedge(f, tm), tm))
    {
      if(k < 3) t[k] = get(vim, v);
      ++k;
    }
    if(k != 3)
      throw std::invalid_argument("face " + std::to_string(face_number) + " has " + std::to_string(k) +
                                  " vertices: only triangle meshes can be optimized");
    triangles.push_back(t);
    ++face_number;
  }
  std::vector<std::array<std::size_t, 3>> feature_edges;
  for(edge_descriptor e : edges(tm))
    if(get(edge_constrained, e))
      feature_edges.push_back({std::size_t(get(vim, source(e, tm))), std::size_t(get(vim, target(e, tm))), 0});

  // The arrays front reads the first value of a parameter: put the index-based
  // constraint map and feature edges in front of the user's parameters.
  // A time limit counts from this call: the arrays front gets what is left.
  auto fixed_map = make_property_map(fixed);
  const Named_function_parameters<decltype(fixed_map), internal_np::vertex_is_constrained_t, NamedParameters> with_fixed(
    fixed_map, np);
  const double time_limit = choose_parameter(get_parameter(np, internal_np::maximum_running_time), 0.0);
  const double time_left =
    time_limit > 0 ? (std::max)(1e-12, time_limit - std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count())
                   : 0.0;
  const Named_function_parameters<double, internal_np::maximum_running_time_t, decltype(with_fixed)> with_time(time_left,
                                                                                                             with_fixed);
  Variational_mesh_optimization::Optimization_result result = Variational_mesh_optimization::optimize_triangle_mesh(
    points, triangles, Variational_mesh_optimization::parameters::feature_edges(std::cref(feature_edges), with_time));
  for(std::size_t i = 0; i < n; ++i)
    put(vpm, vertex_of[i], gt.construct_point_3_object()(points[i][0], points[i][1], points[i][2]));
  return result;
}

} // namespace CGAL

#endif
