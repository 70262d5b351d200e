// SPDX-License-Identifier: GPL-3.0-or-later
// Named parameters of the package, in CGAL's style.
//
// CGAL's own parameters are reused where they exist (number_of_iterations,
// maximum_running_time, vertex_is_constrained_map, verbose). The package adds
// the ones CGAL lacks. Package parameters chain with each other, and CGAL's
// member functions chain after them:
//   VMO::parameters::mu(0.5).convergence_tolerance(0).number_of_iterations(20)
// CGAL's parameter objects have no member for package parameters (writing
// `CGAL::parameters::number_of_iterations(20).mu(0.5)` fails to compile with
// "has no member named 'mu'"), so to put package parameters after CGAL ones,
// pass CGAL's pack as the second argument:
//   VMO::parameters::mu(0.5, CGAL::parameters::number_of_iterations(20))
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_PARAMETERS_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_PARAMETERS_H

#include <CGAL/Named_function_parameters.h>
#include <CGAL/boost/graph/named_params_helper.h>
#include <CGAL/Variational_mesh_optimization/internal/optimizer_kernel.h>

#include <cmath>
#include <cstdio>
#include <type_traits>
#include <functional>
#include <stdexcept>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal_np {
enum mu_t { mu };
enum convergence_tolerance_t { convergence_tolerance };
enum worst_element_guard_t { worst_element_guard };
enum iteration_callback_t { iteration_callback };
enum direction_rule_t { direction_rule };
enum energy_exponent_t { energy_exponent };
enum fixed_boundary_t { fixed_boundary };
enum feature_angle_t { feature_angle };
enum polish_worst_elements_t { polish_worst_elements };
enum boundary_triangles_t { boundary_triangles };
enum feature_edges_t { feature_edges };
enum tetrahedron_subdomains_t { tetrahedron_subdomains };
enum sizing_field_t { sizing_field };
enum surface_tolerance_t { surface_tolerance };
enum volume_tolerance_t { volume_tolerance };
enum triangle_patches_t { triangle_patches };
enum deviation_tolerance_t { deviation_tolerance };
enum remove_outside_cells_t { remove_outside_cells };
enum remove_boundary_caps_t { remove_boundary_caps };
} // namespace internal_np

namespace parameters {

#define CGAL_VMO_PACKAGE_PARAMETERS(X) X(mu) X(convergence_tolerance) X(worst_element_guard) \
  X(iteration_callback) X(direction_rule) X(energy_exponent) X(fixed_boundary) X(feature_angle) X(polish_worst_elements) \
  X(boundary_triangles) X(feature_edges) X(tetrahedron_subdomains) X(sizing_field) \
  X(surface_tolerance) X(volume_tolerance) X(triangle_patches) \
  X(deviation_tolerance) X(remove_outside_cells) X(remove_boundary_caps)

/// A CGAL named-parameter pack that also chains the package's parameters.
/// It is a `CGAL::Named_function_parameters`, so CGAL's lookup functions and
/// CGAL's own chaining members work on it.
template <typename T, typename Tag, typename Base = CGAL::internal_np::No_property>
struct Package_parameters : CGAL::Named_function_parameters<T, Tag, Base>
{
  using CGAL_parameters = CGAL::Named_function_parameters<T, Tag, Base>;
  using CGAL_parameters::CGAL_parameters;

#define CGAL_VMO_MEMBER(NAME)                                                                   \
  template <typename V>                                                                        \
  Package_parameters<V, internal_np::NAME##_t, CGAL_parameters> NAME(const V& value) const     \
  {                                                                                            \
    return Package_parameters<V, internal_np::NAME##_t, CGAL_parameters>(value, *this);        \
  }
  CGAL_VMO_PACKAGE_PARAMETERS(CGAL_VMO_MEMBER)
#undef CGAL_VMO_MEMBER
};

// Free functions: `NAME(value)` starts a chain; `NAME(value, others)` puts the
// parameter in front of an existing pack (for example CGAL's).
#define CGAL_VMO_FREE_FUNCTION(NAME)                                                             \
  template <typename T>                                                                         \
  Package_parameters<T, internal_np::NAME##_t> NAME(const T& value)                             \
  {                                                                                             \
    return Package_parameters<T, internal_np::NAME##_t>(value);                                 \
  }                                                                                             \
  template <typename T, typename NP_T, typename NP_Tag, typename NP_Base>                       \
  Package_parameters<T, internal_np::NAME##_t, CGAL::Named_function_parameters<NP_T, NP_Tag, NP_Base>> \
  NAME(const T& value, const CGAL::Named_function_parameters<NP_T, NP_Tag, NP_Base>& others)     \
  {                                                                                             \
    return Package_parameters<T, internal_np::NAME##_t,                                         \
                              CGAL::Named_function_parameters<NP_T, NP_Tag, NP_Base>>(value, others); \
  }

// mu: weight of the angle energy: 1 conformal (default), 0.5 isometric, any value in [0, 1].
// convergence_tolerance: relative energy decrease below which the run stops (default 1e-4; 0 disables).
// worst_element_guard: never lower the worst angle of the movable elements (default true).
// iteration_callback: a callable `bool(const Iteration_report&)`; returning false stops the run.
// direction_rule: `Direction_rule::NEWTON` (default) or `Direction_rule::LAPLACIAN` (a baseline).
// energy_exponent: p >= 1; each element contributes (e / e_ideal)^p (default 2; 1 is the paper's sum).
// fixed_boundary: keep every boundary vertex in place (default true); false lets
//   boundary vertices away from sharp features slide on the input boundary.
// polish_worst_elements: after each concurrent move, movable vertices of the
//   elements under 15 or over 165 degrees (or within 3 of the worst one) take
//   local steps that must improve that worst angle of their star (default true);
//   with a sliding boundary, the worst element of each kind is polished once
//   more when the run ends (doc/design.md, step 8).
// feature_angle: degrees; adjacent boundary faces whose normals turn by more
//   than this meet at a feature edge (default 60, like CGAL's detect_features).
// boundary_triangles (arrays): a range of {v0, v1, v2, patch}: triangles of the
//   boundary or of internal surfaces with their patch label; edges between
//   patches are features.
// feature_edges (arrays): a range of {v0, v1, curve}: marked feature edges.
// triangle_patches (triangle arrays): a range with one patch label per
//   triangle; edges between patches are features.
// tetrahedron_subdomains (arrays): a range with one label per tetrahedron;
//   faces between different labels are interfaces that slide like the boundary,
//   and the result reports each subdomain's volume.
// sizing_field: the ideal size of the isometric energy (mu < 1): a number (one
//   edge length for the whole mesh), a callable `double(const std::array<double, 3>&)`
//   giving the edge length at a point, or VMO::Uniform_size() (the mean
//   element size of the input). Default: from the neighbours of each element.
// surface_tolerance: a distance a surface vertex may leave the input surface
//   (default 0: it stays on it), in the spirit of Mmg's -hausd; such vertices
//   then move in 3D, which lets the optimizer repair caps.
// volume_tolerance: relative change of each subdomain's volume the boundary
//   moves may cause, either way (default 1e-3). Before each iteration 3/4 of
//   the room left on each side (measured on the real volume: after a loss,
//   more room to gain) is shared among the subdomain's boundary vertices by
//   area, mostly to those of tetrahedra under 20 or over 160 degrees; each
//   vertex's moves stop when its share is spent. A large value (1) lifts the
//   bound in practice.
// remove_outside_cells (C3T3 only): remove the triangulation's cells outside
//   the complex first (remove_cells_outside_complex.h), so that they and the
//   convexity of the hull no longer hold boundary vertices back (default false).
// Large ranges may be passed as std::cref(range) to avoid a copy.
CGAL_VMO_PACKAGE_PARAMETERS(CGAL_VMO_FREE_FUNCTION)
#undef CGAL_VMO_FREE_FUNCTION

} // namespace parameters

/// Value for `sizing_field`: one ideal size for every element, the mean
/// element size of the input.
struct Uniform_size
{
};

namespace internal {

inline void set_sizing(Kernel_options&, CGAL::internal_np::Param_not_found) {}
inline void set_sizing(Kernel_options& o, Uniform_size) { o.uniform_size = true; }
template <class Sizing>
void set_sizing(Kernel_options& o, const Sizing& sizing)
{
  if constexpr(std::is_arithmetic<Sizing>::value)
  {
    const double h = double(sizing);
    if(!(h > 0) || !std::isfinite(h)) throw std::invalid_argument("sizing_field must be a positive edge length");
    o.edge_length_at = [h](const Vec3&) { return h; };
  }
  else
    o.edge_length_at = [sizing](const Vec3& p) { return double(sizing(p)); };
}

// Reads the options shared by every front end from a named-parameter pack.
template <class NamedParameters>
Kernel_options kernel_options_from(const NamedParameters& np)
{
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  Kernel_options o;
  o.mu = choose_parameter(get_parameter(np, internal_np::mu), 1.0);
  o.max_iterations = choose_parameter(get_parameter(np, CGAL::internal_np::number_of_iterations), 10);
  o.time_limit = choose_parameter(get_parameter(np, CGAL::internal_np::maximum_running_time), 0.0);
  o.convergence = choose_parameter(get_parameter(np, internal_np::convergence_tolerance), 1e-4);
  o.worst_element_guard = choose_parameter(get_parameter(np, internal_np::worst_element_guard), true);
  o.exponent = choose_parameter(get_parameter(np, internal_np::energy_exponent), 2.0);
  o.polish_worst = choose_parameter(get_parameter(np, internal_np::polish_worst_elements), true);
  o.direction = choose_parameter(get_parameter(np, internal_np::direction_rule), Direction_rule::NEWTON);
  o.callback = choose_parameter(get_parameter(np, internal_np::iteration_callback),
                                std::function<bool(const Iteration_report&)>());
  set_sizing(o, get_parameter(np, internal_np::sizing_field));
  const bool verbose = choose_parameter(get_parameter(np, CGAL::internal_np::verbose), false);
  if(verbose)
  {
    auto user = o.callback;
    o.callback = [user](const Iteration_report& r) {
      std::fprintf(stderr, "iteration %3d  energy %.6g  min angle %.3f  max angle %.3f  moved %zu  %.2fs\n",
                   r.iteration, r.energy, r.min_angle, r.max_angle, r.moved_vertices, r.seconds);
      return user ? user(r) : true;
    };
  }
  if(!(o.mu >= 0 && o.mu <= 1)) throw std::invalid_argument("mu must lie in [0, 1]");
  if(!(o.exponent >= 1 && o.exponent <= 16)) throw std::invalid_argument("energy_exponent must lie in [1, 16]");
  if(o.max_iterations < 0) throw std::invalid_argument("number_of_iterations must not be negative");
  return o;
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
