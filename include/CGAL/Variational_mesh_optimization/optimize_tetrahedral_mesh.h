// Front end for codes that hold a tetrahedral mesh as plain arrays.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_OPTIMIZE_TETRAHEDRAL_MESH_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_OPTIMIZE_TETRAHEDRAL_MESH_H

#include <CGAL/Variational_mesh_optimization/internal/compact_mesh.h>
#include <CGAL/Variational_mesh_optimization/internal/optimizer_kernel.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedral_boundary.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedron_element.h>
#include <CGAL/Variational_mesh_optimization/parameters.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <array>
#include <cstdint>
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
  std::vector<std::array<std::uint32_t, 3>> faces;
  faces.reserve(4 * tets.size());
  for(const auto& t : tets)
    for(int k = 0; k < 4; ++k)
    {
      std::array<std::uint32_t, 3> f;
      int m = 0;
      for(int j = 0; j < 4; ++j)
        if(j != k) f[m++] = std::uint32_t(t[j]);
      std::sort(f.begin(), f.end());
      faces.push_back(f);
    }
  std::sort(faces.begin(), faces.end());
  std::vector<bool> on_boundary(number_of_points, false);
  for(std::size_t i = 0; i < faces.size();)
  {
    std::size_t j = i + 1;
    while(j < faces.size() && faces[j] == faces[i]) ++j;
    if(j - i == 1)
      for(std::uint32_t v : faces[i]) on_boundary[v] = true;
    i = j;
  }
  return on_boundary;
}

/// Improves the tetrahedral mesh (`points`, `tets`) in place, keeping its
/// connectivity. `points[i][0..2]` are coordinates; `tets[t][0..3]` index
/// `points` and must be positively oriented
/// (`CGAL::orientation(p0, p1, p2, p3) == CGAL::POSITIVE`).
///
/// Vertices on the boundary of the mesh (on a face of one tetrahedron) stay
/// in place by default. With `fixed_boundary(false)`, boundary vertices away
/// from sharp features slide on the input boundary (each projected back onto
/// the input faces of its patch after every move), while vertices on feature
/// edges (`feature_angle`, default 60 degrees) and corners stay. Vertices `v`
/// with `get(vertex_is_constrained_map, v)` true (a property map from the
/// vertex index `std::size_t` to `bool`) always stay.
///
/// Named parameters: `VMO::parameters::mu`, `convergence_tolerance`,
/// `worst_element_guard`, `iteration_callback`, `direction_rule`, and CGAL's
/// `number_of_iterations` (10), `maximum_running_time` (none),
/// `vertex_is_constrained_map`, `verbose`.
///
/// Throws std::invalid_argument for an index out of range or a tetrahedron
/// that is not positively oriented; the points are then unchanged.
template <class PointRange, class TetRange, class NamedParameters = CGAL::parameters::Default_named_parameters>
Optimization_result optimize_tetrahedral_mesh(PointRange& points, const TetRange& tets,
                                              const NamedParameters& np = CGAL::parameters::default_values())
{
  using internal::Vec3;
  using Kernel = internal::Optimizer_kernel<internal::Tetrahedron_element>;
  const internal::Kernel_options options = internal::kernel_options_from(np);

  const std::size_t n = points.size();
  std::vector<Vec3> x(n);
  for(std::size_t i = 0; i < n; ++i) x[i] = Vec3{double(points[i][0]), double(points[i][1]), double(points[i][2])};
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

  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  const bool fixed = choose_parameter(get_parameter(np, internal_np::fixed_boundary), true);
  const double feature_angle = choose_parameter(get_parameter(np, internal_np::feature_angle), 60.0);
  if(!(feature_angle > 0 && feature_angle < 180)) throw std::invalid_argument("feature_angle must lie in (0, 180)");
  auto constrained = choose_parameter(get_parameter(np, CGAL::internal_np::vertex_is_constrained),
                                      CGAL::Constant_property_map<std::size_t, bool>(false));
  std::vector<std::uint8_t> motion(n, 3);
  if(fixed)
  {
    const std::vector<bool> on_boundary = boundary_vertices(n, elements);
    for(std::size_t v = 0; v < n; ++v)
      if(on_boundary[v]) motion[v] = 0;
  }
  for(std::size_t v = 0; v < n; ++v)
    if(get(constrained, v)) motion[v] = 0;

  internal::Compact_mesh<4> mesh = internal::make_compact_mesh<4>(x, elements, elements.size(), motion);
  std::vector<Vec3>().swap(x);
  std::vector<Kernel::Element_vertices>().swap(elements);
  std::unique_ptr<internal::Boundary_surface> surface;
  internal::Boundary_motion sliding;
  if(!fixed)
  {
    surface = std::make_unique<internal::Boundary_surface>(
      mesh.points, internal::tetrahedral_boundary_patches(mesh.points, mesh.elements, feature_angle), mesh.motion);
    sliding.frames = surface->frames();
    const internal::Boundary_surface* s = surface.get();
    sliding.project = [s](std::uint32_t v, const Vec3& p, Vec3& frame) { return s->project(v, p, frame); };
  }
  Kernel kernel(mesh.points, mesh.elements, mesh.number_of_energy_elements, mesh.motion, fixed ? nullptr : &sliding);
  Optimization_result result = kernel.run(options);
  if(surface) result.max_distance_to_input_boundary = surface->max_distance_to_input(mesh.points);
  for(std::size_t i = 0; i < n; ++i)
    for(int c = 0; c < 3; ++c) points[i][c] = mesh.points[mesh.position_of[i]][c];
  return result;
}

} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
