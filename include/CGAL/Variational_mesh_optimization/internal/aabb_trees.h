// SPDX-License-Identifier: GPL-3.0-or-later
// The AABB trees of input triangles and segments the boundary projects
// onto, under the names of the CGAL version at hand: CGAL 6 renamed the
// traits and primitives `..._3` and deprecated the old names.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_AABB_TREES_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_AABB_TREES_H

#include <CGAL/AABB_tree.h>
#include <CGAL/version.h>

#if CGAL_VERSION_MAJOR >= 6
#include <CGAL/AABB_segment_primitive_3.h>
#include <CGAL/AABB_traits_3.h>
#include <CGAL/AABB_triangle_primitive_3.h>
#else
#include <CGAL/AABB_segment_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_triangle_primitive.h>
#endif

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

/// CGAL's AABB traits for `Primitive` (`AABB_traits_3` from CGAL 6 on).
#if CGAL_VERSION_MAJOR >= 6
template <class GeomTraits, class Primitive>
using Aabb_traits_of = CGAL::AABB_traits_3<GeomTraits, Primitive>;
template <class GeomTraits, class Iterator>
using Triangle_primitive_of = CGAL::AABB_triangle_primitive_3<GeomTraits, Iterator>;
template <class GeomTraits, class Iterator>
using Segment_primitive_of = CGAL::AABB_segment_primitive_3<GeomTraits, Iterator>;
#else
template <class GeomTraits, class Primitive>
using Aabb_traits_of = CGAL::AABB_traits<GeomTraits, Primitive>;
template <class GeomTraits, class Iterator>
using Triangle_primitive_of = CGAL::AABB_triangle_primitive<GeomTraits, Iterator>;
template <class GeomTraits, class Iterator>
using Segment_primitive_of = CGAL::AABB_segment_primitive<GeomTraits, Iterator>;
#endif

/// An AABB tree of the triangles in a range given by iterators.
template <class GeomTraits, class Iterator>
using Triangle_tree_of = CGAL::AABB_tree<Aabb_traits_of<GeomTraits, Triangle_primitive_of<GeomTraits, Iterator>>>;
/// An AABB tree of the segments in a range given by iterators.
template <class GeomTraits, class Iterator>
using Segment_tree_of = CGAL::AABB_tree<Aabb_traits_of<GeomTraits, Segment_primitive_of<GeomTraits, Iterator>>>;

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
