// SPDX-License-Identifier: GPL-3.0-or-later
// Quality measures of triangle surface meshes, computed in double precision
// on plain arrays. Tests check the aspect ratio against CGAL's
// Polygon_mesh_processing::face_aspect_ratio.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_TRIANGLE_MESH_QUALITY_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_TRIANGLE_MESH_QUALITY_H

#include <CGAL/Variational_mesh_optimization/internal/triangle_element.h>
#include <CGAL/Variational_mesh_optimization/internal/working_frame.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

namespace CGAL {
namespace Variational_mesh_optimization {

using Point_array = std::array<double, 3>;

/// The angles of triangle (p0, p1, p2) at p0, p1, p2, in degrees.
inline std::array<double, 3> triangle_angles(const Point_array& p0, const Point_array& p1, const Point_array& p2)
{
  using namespace internal;
  const Vec3 x[3] = {p0, p1, p2};
  std::array<double, 3> a;
  for(int k = 0; k < 3; ++k)
  {
    const Vec3 u = x[(k + 1) % 3] - x[k], w = x[(k + 2) % 3] - x[k];
    const double m = std::sqrt(squared_length(u) * squared_length(w));
    const double c = m > 0 ? dot(u, w) / m : 1.0;
    a[k] = std::acos((std::max)(-1.0, (std::min)(1.0, c))) * 180.0 / 3.14159265358979323846;
  }
  return a;
}

/// Longest edge over smallest altitude (CGAL's face_aspect_ratio): 2/sqrt(3)
/// for the equilateral triangle, +infinity for a flat one.
inline double triangle_aspect_ratio(const Point_array& p0, const Point_array& p1, const Point_array& p2)
{
  using namespace internal;
  const double longest = (std::max)({squared_length(p1 - p0), squared_length(p2 - p1), squared_length(p0 - p2)});
  const double twice_area = std::sqrt(squared_length(cross(p1 - p0, p2 - p0)));
  return twice_area > 0 ? longest / twice_area : std::numeric_limits<double>::infinity();
}

/// Summary of a triangle mesh's quality.
struct Triangle_mesh_quality
{
  std::size_t number_of_triangles = 0;
  double min_angle = 180; ///< degrees
  double max_angle = 0;   ///< degrees
  /// Angles (three per triangle) counted in 10-degree bins: [0,10), ..., [170,180].
  std::array<std::size_t, 18> angle_histogram{};
  std::size_t triangles_with_min_angle_below_10 = 0;
  std::size_t triangles_with_max_angle_above_160 = 0;
  double max_aspect_ratio = 0;
  double mean_aspect_ratio = 0;
  double area_ratio = 1;         ///< largest area over smallest area
  std::size_t degenerate = 0;    ///< triangles with collinear corners (CGAL's exact predicate)
};

template <class PointRange, class TriangleRange>
Triangle_mesh_quality triangle_mesh_quality(const PointRange& points, const TriangleRange& triangles)
{
  using namespace internal; // Vec3 arithmetic
  using EPICK = CGAL::Exact_predicates_inexact_constructions_kernel;
  Triangle_mesh_quality q;
  double min_area = std::numeric_limits<double>::infinity(), max_area = 0, sum_ar = 0;
  std::size_t finite_ar = 0;
  // Every measure here is free of units (areas only as a ratio).
  const internal::Working_frame frame = internal::working_frame_of(points);
  for(const auto& t : triangles)
  {
    Point_array p[3] = {Point_array{double(points[t[0]][0]), double(points[t[0]][1]), double(points[t[0]][2])},
                        Point_array{double(points[t[1]][0]), double(points[t[1]][1]), double(points[t[1]][2])},
                        Point_array{double(points[t[2]][0]), double(points[t[2]][1]), double(points[t[2]][2])}};
    ++q.number_of_triangles;
    if(CGAL::collinear(EPICK::Point_3(p[0][0], p[0][1], p[0][2]), EPICK::Point_3(p[1][0], p[1][1], p[1][2]),
                       EPICK::Point_3(p[2][0], p[2][1], p[2][2])))
      ++q.degenerate;
    // Far from unit size the measures below would over- or underflow.
    for(Point_array& x : p) x = frame.to_working(x);
    const std::array<double, 3> a = triangle_angles(p[0], p[1], p[2]);
    const double lo = *std::min_element(a.begin(), a.end()), hi = *std::max_element(a.begin(), a.end());
    q.min_angle = (std::min)(q.min_angle, lo);
    q.max_angle = (std::max)(q.max_angle, hi);
    for(double angle : a) ++q.angle_histogram[(std::min)(17, int(angle / 10))];
    if(lo < 10) ++q.triangles_with_min_angle_below_10;
    if(hi > 160) ++q.triangles_with_max_angle_above_160;
    const double ar = triangle_aspect_ratio(p[0], p[1], p[2]);
    q.max_aspect_ratio = (std::max)(q.max_aspect_ratio, ar);
    if(std::isfinite(ar)) { sum_ar += ar; ++finite_ar; }
    const double area = 0.5 * std::sqrt(internal::squared_length(internal::cross(p[1] - p[0], p[2] - p[0])));
    min_area = (std::min)(min_area, area);
    max_area = (std::max)(max_area, area);
  }
  if(q.number_of_triangles == 0) return q;
  q.mean_aspect_ratio = finite_ar ? sum_ar / finite_ar : std::numeric_limits<double>::infinity();
  q.area_ratio = min_area > 0 ? max_area / min_area : std::numeric_limits<double>::infinity();
  return q;
}

/// Triangles of `after` whose normal flipped against, or became orthogonal
/// to, the normal of the same triangle in `before` (same connectivity), by
/// CGAL's exact orientation predicate; triangles flat in `before` are skipped.
template <class PointRange, class TriangleRange>
std::size_t flipped_triangles(const PointRange& before, const PointRange& after, const TriangleRange& triangles)
{
  using namespace internal;
  std::size_t flipped = 0;
  // In the frame of `before`, so that the cross products neither over- nor
  // underflow and a unit normal is not lost beside the coordinates.
  const Working_frame frame = working_frame_of(before);
  for(const auto& t : triangles)
  {
    auto at = [&](const PointRange& p, int k) {
      return frame.to_working(Vec3{double(p[t[k]][0]), double(p[t[k]][1]), double(p[t[k]][2])});
    };
    const Vec3 c = cross(at(before, 1) - at(before, 0), at(before, 2) - at(before, 0));
    const double len = std::sqrt(squared_length(c));
    if(!(len > 0)) continue;
    const Vec3 x[4] = {at(after, 0), at(after, 1), at(after, 2), (1.0 / len) * c};
    if(!Triangle_element::is_positive_exact(x)) ++flipped;
  }
  return flipped;
}

} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
