// SPDX-License-Identifier: GPL-3.0-or-later
// Quality measures of tetrahedral meshes, computed in double precision on
// plain arrays. Tests check them against CGAL's approximate_dihedral_angle,
// Mesh_3::minimum_dihedral_angle and Mesh_3::radius_ratio.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_TETRAHEDRAL_MESH_QUALITY_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_TETRAHEDRAL_MESH_QUALITY_H

#include <CGAL/Variational_mesh_optimization/internal/parallel.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedron_element.h>
#include <CGAL/Variational_mesh_optimization/internal/working_frame.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {

using Point_array = std::array<double, 3>;

/// The six dihedral angles of tetrahedron (p0, p1, p2, p3), in degrees, at
/// edges 01, 02, 03, 12, 13, 23.
inline std::array<double, 6> dihedral_angles(const Point_array& p0, const Point_array& p1,
                                             const Point_array& p2, const Point_array& p3)
{
  using internal::Vec3;
  const Vec3 x[4] = {p0, p1, p2, p3};
  Vec3 N[4];
  internal::Tetrahedron_element::face_normals(x, N);
  // The edge (a, b) is shared by the faces opposite the two other vertices.
  static const int edges[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
  std::array<double, 6> angles;
  for(int i = 0; i < 6; ++i)
  {
    int f[2], m = 0;
    for(int v = 0; v < 4; ++v)
      if(v != edges[i][0] && v != edges[i][1]) f[m++] = v;
    const double c = -internal::dot(N[f[0]], N[f[1]]) /
                     std::sqrt(internal::squared_length(N[f[0]]) * internal::squared_length(N[f[1]]));
    angles[i] = std::acos((std::max)(-1.0, (std::min)(1.0, c))) * 180.0 / 3.14159265358979323846;
  }
  return angles;
}

/// 3 * inradius / circumradius: 1 for the regular tetrahedron, 0 for a flat one.
inline double radius_ratio(const Point_array& p0, const Point_array& p1, const Point_array& p2,
                           const Point_array& p3)
{
  using namespace internal;
  const Vec3 a = p1 - p0, b = p2 - p0, c = p3 - p0;
  const double six_volume = std::abs(dot(a, cross(b, c)));
  if(six_volume == 0) return 0;
  const Vec3 center_num = squared_length(a) * cross(b, c) + squared_length(b) * cross(c, a) +
                          squared_length(c) * cross(a, b);
  // The circumcenter is p0 + center_num / (2 det[a, b, c]).
  const double R = 0.5 * std::sqrt(squared_length(center_num)) / six_volume;
  const double area2 = std::sqrt(squared_length(cross(a, b))) + std::sqrt(squared_length(cross(b, c))) +
                       std::sqrt(squared_length(cross(c, a))) +
                       std::sqrt(squared_length(cross(p2 - p1, p3 - p1))); // twice the total area
  const double inradius = six_volume / area2; // 3 V / A with V = six_volume / 6, A = area2 / 2
  return 3 * inradius / R;
}

/// Normalized inverse mean ratio: Ẽθ / Ẽθ(regular) = S / (6 * 2^(1/3) V^(2/3)),
/// 1 for the regular tetrahedron, growing without bound as it flattens;
/// +infinity for a flat or inverted one.
inline double inverse_mean_ratio(const Point_array& p0, const Point_array& p1, const Point_array& p2,
                                 const Point_array& p3)
{
  const internal::Vec3 x[4] = {p0, p1, p2, p3};
  return internal::Tetrahedron_element::energy(x, 1.0, 1.0) / internal::Tetrahedron_element::ideal_shape_energy();
}

/// Summary of a tetrahedral mesh's quality.
struct Tetrahedral_mesh_quality
{
  std::size_t number_of_tetrahedra = 0;
  double min_dihedral_angle = 180;   ///< degrees
  double max_dihedral_angle = 0;     ///< degrees
  /// Dihedral angles (six per tetrahedron) counted in 10-degree bins: [0,10), ..., [170,180].
  std::array<std::size_t, 18> dihedral_histogram{};
  std::size_t tetrahedra_with_min_angle_below_10 = 0;
  std::size_t tetrahedra_with_max_angle_above_170 = 0;
  double min_radius_ratio = 1;
  double mean_radius_ratio = 0;
  double max_inverse_mean_ratio = 1; ///< normalized, >= 1
  double mean_inverse_mean_ratio = 0;
  /// Largest volume over smallest volume.
  double volume_ratio = 1;
  std::size_t inverted_or_flat = 0;  ///< tetrahedra with non-positive orientation (exact predicate)
};

/// Quality of the tetrahedra `tets` (indices into `points`) for which
/// `include(t)` holds (all by default). Computed in parallel with a fixed
/// partition, so the means do not depend on the number of threads.
template <class PointRange, class TetRange, class Filter>
Tetrahedral_mesh_quality tetrahedral_mesh_quality(const PointRange& points, const TetRange& tets, const Filter& include)
{
  struct Partial
  {
    Tetrahedral_mesh_quality q;
    double min_volume = std::numeric_limits<double>::infinity(), max_volume = 0;
    double sum_rr = 0, sum_imr = 0;
    std::size_t finite_imr = 0;
  };
  // Every measure here is free of units (volumes only as a ratio).
  const internal::Working_frame frame = internal::working_frame_of(points);
  const auto measure = [&](std::size_t t) {
    Partial r;
    if(!include(t)) return r;
    Tetrahedral_mesh_quality& q = r.q;
    const auto& c = tets[t];
    Point_array p[4] = {Point_array{double(points[c[0]][0]), double(points[c[0]][1]), double(points[c[0]][2])},
                        Point_array{double(points[c[1]][0]), double(points[c[1]][1]), double(points[c[1]][2])},
                        Point_array{double(points[c[2]][0]), double(points[c[2]][1]), double(points[c[2]][2])},
                        Point_array{double(points[c[3]][0]), double(points[c[3]][1]), double(points[c[3]][2])}};
    q.number_of_tetrahedra = 1;
    if(!internal::Tetrahedron_element::is_positive_exact(p)) q.inverted_or_flat = 1;
    // Far from unit size the measures below would over- or underflow.
    for(Point_array& x : p) x = frame.to_working(x);
    const std::array<double, 6> a = dihedral_angles(p[0], p[1], p[2], p[3]);
    q.min_dihedral_angle = *std::min_element(a.begin(), a.end());
    q.max_dihedral_angle = *std::max_element(a.begin(), a.end());
    for(double angle : a) ++q.dihedral_histogram[(std::min)(17, int(angle / 10))];
    q.tetrahedra_with_min_angle_below_10 = q.min_dihedral_angle < 10;
    q.tetrahedra_with_max_angle_above_170 = q.max_dihedral_angle > 170;
    q.min_radius_ratio = r.sum_rr = radius_ratio(p[0], p[1], p[2], p[3]);
    const double imr = inverse_mean_ratio(p[0], p[1], p[2], p[3]);
    q.max_inverse_mean_ratio = (std::max)(1.0, imr);
    if(std::isfinite(imr)) { r.sum_imr = imr; r.finite_imr = 1; }
    r.min_volume = r.max_volume = std::abs(internal::Tetrahedron_element::signed_measure(p)) / 6;
    return r;
  };
  const auto join = [](Partial a, const Partial& b) {
    Tetrahedral_mesh_quality& q = a.q;
    q.number_of_tetrahedra += b.q.number_of_tetrahedra;
    q.inverted_or_flat += b.q.inverted_or_flat;
    q.min_dihedral_angle = (std::min)(q.min_dihedral_angle, b.q.min_dihedral_angle);
    q.max_dihedral_angle = (std::max)(q.max_dihedral_angle, b.q.max_dihedral_angle);
    for(std::size_t i = 0; i < q.dihedral_histogram.size(); ++i) q.dihedral_histogram[i] += b.q.dihedral_histogram[i];
    q.tetrahedra_with_min_angle_below_10 += b.q.tetrahedra_with_min_angle_below_10;
    q.tetrahedra_with_max_angle_above_170 += b.q.tetrahedra_with_max_angle_above_170;
    q.min_radius_ratio = (std::min)(q.min_radius_ratio, b.q.min_radius_ratio);
    q.max_inverse_mean_ratio = (std::max)(q.max_inverse_mean_ratio, b.q.max_inverse_mean_ratio);
    a.sum_rr += b.sum_rr;
    a.sum_imr += b.sum_imr;
    a.finite_imr += b.finite_imr;
    a.min_volume = (std::min)(a.min_volume, b.min_volume);
    a.max_volume = (std::max)(a.max_volume, b.max_volume);
    return a;
  };
  const Partial all = internal::parallel_reduce_index(std::size_t(tets.size()), Partial(), measure, join);
  Tetrahedral_mesh_quality q = all.q;
  if(q.number_of_tetrahedra == 0) return q;
  q.mean_radius_ratio = all.sum_rr / q.number_of_tetrahedra;
  q.mean_inverse_mean_ratio = all.finite_imr ? all.sum_imr / all.finite_imr : std::numeric_limits<double>::infinity();
  q.volume_ratio = all.min_volume > 0 ? all.max_volume / all.min_volume : std::numeric_limits<double>::infinity();
  return q;
}

template <class PointRange, class TetRange>
Tetrahedral_mesh_quality tetrahedral_mesh_quality(const PointRange& points, const TetRange& tets)
{
  return tetrahedral_mesh_quality(points, tets, [](std::size_t) { return true; });
}

} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
