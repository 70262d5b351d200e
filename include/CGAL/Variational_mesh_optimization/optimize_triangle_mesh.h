// SPDX-License-Identifier: GPL-3.0-or-later
// Front end for triangle surface meshes held as plain arrays; the FaceGraph
// front (CGAL/variational_optimize_surface_mesh.h) extracts arrays and calls it.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_OPTIMIZE_TRIANGLE_MESH_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_OPTIMIZE_TRIANGLE_MESH_H

#include <CGAL/Variational_mesh_optimization/internal/boundary_geometry.h>
#include <CGAL/Variational_mesh_optimization/internal/compact_mesh.h>
#include <CGAL/Variational_mesh_optimization/internal/optimizer_kernel.h>
#include <CGAL/Variational_mesh_optimization/internal/triangle_element.h>
#include <CGAL/Variational_mesh_optimization/internal/working_frame.h>
#include <CGAL/Variational_mesh_optimization/parameters.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

// What the optimizer cannot smooth sensibly: a face with a repeated vertex,
// an edge of more than two faces, two faces that traverse their shared edge
// the same way (inconsistent orientation), and a vertex whose faces form
// more than one fan (a pinch). The first culprit, by its indices, so a
// reader of a file can name its line.
struct Surface_defect
{
  enum Kind { REPEATED_VERTEX, EDGE_OF_MANY_FACES, INCONSISTENT_ORIENTATION, PINCHED_VERTEX } kind = REPEATED_VERTEX;
  std::size_t face = 0, other_face = 0; // the faces named (the first one located)
  std::size_t a = 0, b = 0;             // the edge, or (a) the vertex
  std::size_t faces_on_edge = 0;

  // The message, numbering faces and vertices from `first` (0, or 1 as MEDIT and OBJ do).
  std::string message(std::size_t first = 0) const
  {
    auto n = [first](std::size_t i) { return std::to_string(i + first); };
    switch(kind)
    {
    case REPEATED_VERTEX: return "triangle " + n(face) + " repeats a vertex";
    case EDGE_OF_MANY_FACES:
      return "edge (" + n(a) + ", " + n(b) + ") is shared by " + std::to_string(faces_on_edge) +
             " triangles: the surface is not manifold";
    case INCONSISTENT_ORIENTATION:
      return "triangles " + n(face) + " and " + n(other_face) + " traverse edge (" + n(a) + ", " + n(b) +
             ") in the same direction: the surface is not consistently oriented";
    default: return "vertex " + n(a) + " joins several fans of triangles: the surface is not manifold there";
    }
  }
};

// False if the surface has none of those defects; else the first in `defect`.
inline bool find_surface_defect(std::size_t number_of_points, const std::vector<std::array<std::uint32_t, 3>>& faces,
                                Surface_defect& defect)
{
  for(std::size_t f = 0; f < faces.size(); ++f)
  {
    const auto& t = faces[f];
    if(t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
    {
      defect.kind = Surface_defect::REPEATED_VERTEX;
      defect.face = f;
      return true;
    }
  }
  const std::vector<Edge_use> uses = sorted_edge_uses(number_of_points, faces);
  auto forward = [&](const Edge_use& u) { // whether u's face runs from a to b
    const auto& t = faces[u.face];
    for(int i = 0; i < 3; ++i)
      if(t[i] == u.a) return t[(i + 1) % 3] == u.b;
    return false;
  };
  // Union of the faces around each vertex across their shared edges.
  std::vector<std::uint32_t> parent(3 * faces.size()); // corner = 3 * face + i
  for(std::size_t c = 0; c < parent.size(); ++c) parent[c] = std::uint32_t(c);
  auto find = [&](std::uint32_t x) {
    while(parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto corner_of = [&](std::uint32_t f, std::uint32_t v) {
    for(int i = 0; i < 3; ++i)
      if(faces[f][i] == v) return 3 * f + i;
    return 3 * f;
  };
  for(std::size_t i = 0; i < uses.size();)
  {
    std::size_t j = i + 1;
    while(j < uses.size() && uses[j].a == uses[i].a && uses[j].b == uses[i].b) ++j;
    const std::uint32_t a = uses[i].a, b = uses[i].b;
    defect.a = a;
    defect.b = b;
    defect.face = uses[i].face;
    if(j - i > 2)
    {
      defect.kind = Surface_defect::EDGE_OF_MANY_FACES;
      defect.faces_on_edge = j - i;
      return true;
    }
    if(j - i == 2)
    {
      const std::uint32_t f = uses[i].face, g = uses[i + 1].face;
      if(forward(uses[i]) == forward(uses[i + 1]))
      {
        defect.kind = Surface_defect::INCONSISTENT_ORIENTATION;
        defect.other_face = g;
        return true;
      }
      for(std::uint32_t v : {a, b}) parent[find(corner_of(f, v))] = find(corner_of(g, v));
    }
    i = j;
  }
  std::vector<std::uint32_t> fan(number_of_points, UINT32_MAX);
  for(std::size_t f = 0; f < faces.size(); ++f)
    for(int i = 0; i < 3; ++i)
    {
      const std::uint32_t v = faces[f][i], r = find(std::uint32_t(3 * f + i));
      if(fan[v] == UINT32_MAX) fan[v] = r;
      else if(fan[v] != r)
      {
        defect.kind = Surface_defect::PINCHED_VERTEX;
        defect.a = v;
        defect.face = f;
        return true;
      }
    }
  return false;
}

// Refuses a surface with one of those defects; the message names the first.
inline void check_triangle_surface(std::size_t number_of_points, const std::vector<std::array<std::uint32_t, 3>>& faces)
{
  Surface_defect defect;
  if(find_surface_defect(number_of_points, faces, defect)) throw std::invalid_argument(defect.message());
}

} // namespace internal

/// Improves the triangle surface mesh (`points`, `triangles`) in place,
/// keeping its connectivity: `points[i][0..2]` are coordinates,
/// `triangles[t][0..2]` index `points`, consistently oriented.
///
/// Vertices slide on the input surface: in their tangent plane, then
/// projected back onto the input triangles of their patch (unless
/// `CGAL::parameters::do_project(false)`); vertices on feature curves slide
/// along them and are projected onto the input polyline; corners stay
/// (classes in internal/boundary_geometry.h). Features are the `feature_edges`
/// ({v0, v1, curve}), edges between triangles of different `triangle_patches`
/// labels, border edges of an open surface, and edges whose faces turn by
/// more than `feature_angle` (default 60 degrees). With `fixed_boundary(true)`
/// the border vertices of an open surface stay. No triangle's normal ever
/// flips against the normal of its input triangle, and no triangle becomes
/// flat; the vertices of input triangles with three collinear corners stay.
///
/// Named parameters: `VMO::parameters::mu` (1 conformal, 0.5 isometric),
/// `feature_angle`, `feature_edges`, `triangle_patches`, `fixed_boundary`
/// (default false), `sizing_field`, `surface_tolerance`,
/// `convergence_tolerance`, `worst_element_guard`, `iteration_callback`,
/// `energy_exponent`, `polish_worst_elements`, `direction_rule`, and CGAL's
/// `number_of_iterations` (10), `maximum_running_time`,
/// `vertex_is_constrained_map` (vertex index `std::size_t` to `bool`),
/// `do_project` (true), `verbose`.
///
/// Throws std::invalid_argument for an index out of range, a non-finite
/// coordinate, a surface that is not manifold or not consistently oriented,
/// or an invalid parameter; the points are then unchanged.
template <class PointRange, class TriangleRange, class NamedParameters = CGAL::parameters::Default_named_parameters>
Optimization_result optimize_triangle_mesh(PointRange& points, const TriangleRange& triangles,
                                           const NamedParameters& np = CGAL::parameters::default_values())
{
  using internal::Vec3;
  using Element = internal::Triangle_element;
  using Kernel = internal::Optimizer_kernel<Element>;
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  using CGAL::parameters::get_parameter_reference;
  internal::Kernel_options options = internal::kernel_options_from(np);
  options.polish_search = false; // see Kernel_options: it costs surfaces Hausdorff distance

  const std::size_t n = points.size();
  std::vector<Vec3> x(n);
  for(std::size_t i = 0; i < n; ++i)
  {
    x[i] = Vec3{double(points[i][0]), double(points[i][1]), double(points[i][2])};
    if(!std::isfinite(x[i][0]) || !std::isfinite(x[i][1]) || !std::isfinite(x[i][2]))
      throw std::invalid_argument("point " + std::to_string(i) + " has a coordinate that is not finite");
  }
  std::vector<Kernel::Element_vertices> elements;
  elements.reserve(triangles.size());
  for(const auto& t : triangles)
  {
    Kernel::Element_vertices f;
    for(int k = 0; k < 3; ++k)
    {
      const long long v = static_cast<long long>(t[k]);
      if(v < 0 || static_cast<unsigned long long>(v) >= n)
        throw std::invalid_argument("triangle " + std::to_string(elements.size()) + " refers to vertex " +
                                    std::to_string(v) + " but there are " + std::to_string(n) + " points");
      f[k] = std::uint32_t(v);
    }
    elements.push_back(f);
  }
  internal::check_triangle_surface(n, elements);

  const bool fixed_border = choose_parameter(get_parameter(np, internal_np::fixed_boundary), false);
  internal::Boundary_description boundary;
  boundary.faces = elements;
  boundary.feature_angle = choose_parameter(get_parameter(np, internal_np::feature_angle), 60.0);
  if(!(boundary.feature_angle > 0 && boundary.feature_angle <= 180))
    throw std::invalid_argument("feature_angle must lie in (0, 180]");
  boundary.project = choose_parameter(get_parameter(np, CGAL::internal_np::do_project), true);
  boundary.surface_tolerance = choose_parameter(get_parameter(np, internal_np::surface_tolerance), 0.0);
  if(!(boundary.surface_tolerance >= 0)) throw std::invalid_argument("surface_tolerance must not be negative");
  boundary.deviation_tolerance = choose_parameter(get_parameter(np, internal_np::deviation_tolerance), 0.05);
  if(!(boundary.deviation_tolerance >= 0)) throw std::invalid_argument("deviation_tolerance must not be negative");
  // With a deviation bound, cone tips slide like the rest: the bound keeps
  // them from cutting the tip.
  boundary.cone_tip_tolerance = boundary.deviation_tolerance;
  auto dispatch = [](const auto& value, const auto& reader) {
    if constexpr(!std::is_same<std::decay_t<decltype(value)>, CGAL::internal_np::Param_not_found>::value) reader(value);
  };
  dispatch(get_parameter_reference(np, internal_np::feature_edges), [&](const auto& range) {
    std::size_t i = 0;
    for(const auto& e : range)
    {
      std::array<std::uint32_t, 2> edge;
      for(int k = 0; k < 2; ++k)
      {
        const long long v = static_cast<long long>(e[k]);
        if(v < 0 || static_cast<unsigned long long>(v) >= n)
          throw std::invalid_argument("feature edge " + std::to_string(i) + " refers to vertex " + std::to_string(v) +
                                      " but there are " + std::to_string(n) + " points");
        edge[k] = std::uint32_t(v);
      }
      boundary.marked_edges.push_back(edge);
      boundary.edge_label.push_back((long long)e[2]);
      ++i;
    }
  });
  dispatch(get_parameter_reference(np, internal_np::triangle_patches), [&](const auto& range) {
    for(const auto& l : range) boundary.face_label.push_back((long long)l);
    if(boundary.face_label.size() != elements.size())
      throw std::invalid_argument("triangle_patches has " + std::to_string(boundary.face_label.size()) +
                                  " labels for " + std::to_string(elements.size()) + " triangles");
  });

  // Motion: every vertex of a triangle moves (the geometry decides how),
  // except constrained ones, the border when it is fixed, and the corners of
  // input triangles that are already flat (they have no normal to keep).
  auto constrained = choose_parameter(get_parameter(np, CGAL::internal_np::vertex_is_constrained),
                                      CGAL::Constant_property_map<std::size_t, bool>(false));
  std::vector<std::uint8_t> motion(n, 0);
  for(const auto& f : elements)
    for(std::uint32_t v : f) motion[v] = 3;
  using EPICK = CGAL::Exact_predicates_inexact_constructions_kernel;
  auto P = [&](std::uint32_t v) { return EPICK::Point_3(x[v][0], x[v][1], x[v][2]); };
  for(const auto& f : elements)
    if(CGAL::collinear(P(f[0]), P(f[1]), P(f[2])))
      for(std::uint32_t v : f) motion[v] = 0;
  if(fixed_border)
  {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
    for(const auto& f : elements)
      for(int i = 0; i < 3; ++i)
        edges.emplace_back((std::min)(f[i], f[(i + 1) % 3]), (std::max)(f[i], f[(i + 1) % 3]));
    std::sort(edges.begin(), edges.end());
    for(std::size_t i = 0; i < edges.size();)
    {
      std::size_t j = i + 1;
      while(j < edges.size() && edges[j] == edges[i]) ++j;
      if(j - i == 1) motion[edges[i].first] = motion[edges[i].second] = 0;
      i = j;
    }
  }
  for(std::size_t v = 0; v < n; ++v)
    if(get(constrained, v)) motion[v] = 0;

  std::vector<Vec3> user_points, initial;
  const internal::Working_frame frame = internal::enter_working_frame(x, options, user_points, initial);
  boundary.surface_tolerance = frame.length_to_working(boundary.surface_tolerance);
  internal::Compact_mesh<3> mesh = internal::make_compact_mesh<3>(x, elements, elements.size(), motion);
  std::vector<Vec3>().swap(x);
  for(auto& f : boundary.faces)
    for(std::uint32_t& v : f) v = mesh.position_of[v];
  for(auto& e : boundary.marked_edges)
    for(std::uint32_t& v : e) v = mesh.position_of[v];
  if(options.time_is_up()) return internal::time_limit_in_set_up(); // before the longest phase; no vertex moved
  internal::Boundary_geometry geometry(mesh.points, boundary, mesh.motion);
  std::vector<std::array<std::uint32_t, 3>>().swap(boundary.faces);
  internal::Boundary_motion sliding;
  sliding.frames = geometry.frames();
  sliding.on_geometry = geometry.on_geometry();
  internal::Boundary_geometry* g = &geometry;
  sliding.project = [g](std::uint32_t v, const Vec3& p, Vec3& frame) { return g->project(v, p, frame); };
  sliding.accept = [g](std::uint32_t v, const Vec3& y) { g->accept(v, y); };

  // Each triangle keeps the side of its input normal (flat ones never move).
  std::vector<Vec3> references(mesh.elements.size(), Vec3{0, 0, 1});
  for(std::size_t e = 0; e < mesh.elements.size(); ++e)
  {
    const Vec3 p[4] = {mesh.points[mesh.elements[e][0]], mesh.points[mesh.elements[e][1]],
                       mesh.points[mesh.elements[e][2]], Vec3{0, 0, 0}};
    const Vec3 c = Element::area_vector(p);
    const double len = std::sqrt(internal::squared_length(c));
    if(len > 0) references[e] = internal::operator*(1.0 / len, c);
  }

  Kernel kernel(mesh.points, mesh.elements, mesh.number_of_energy_elements, mesh.motion, &sliding, &references);
  Optimization_result result = kernel.run(options);
  result.max_distance_to_input_boundary = frame.length_to_user(geometry.max_distance_to_input(mesh.points));
  internal::count_vertex_classes(mesh.motion, &geometry, result);
  for(std::size_t i = 0; i < n; ++i)
  {
    const Vec3& q = mesh.points[mesh.position_of[i]];
    const Vec3 p = frame.identity ? q : internal::user_position(frame, q, initial[i], user_points[i]);
    for(int c = 0; c < 3; ++c) points[i][c] = p[c];
  }
  return result;
}

} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
