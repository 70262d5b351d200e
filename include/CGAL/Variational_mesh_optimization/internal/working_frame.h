// SPDX-License-Identifier: GPL-3.0-or-later
// The coordinates the kernel works in.
//
// The kernel's measures multiply lengths up to the sixth power (a
// tetrahedron's squared volume, the Hessians of its energy), so a mesh far
// from unit size leaves the range of doubles (lengths of 1e60 overflow,
// 1e-60 underflow), and a mesh far from the origin keeps few digits for its
// own size. The front ends therefore scale such a mesh by a power of two
// that brings its bounding box's largest side into [1, 2) (exact), moving
// it to the box's centre first when it lies far from the origin; they give
// lengths (tolerances, the sizing field) in that frame and take positions
// and distances back. A mesh whose largest side lies in [2^-16, 2^16] and
// whose centre is within 2^16 sides of the origin is used as it is, so that
// ordinary meshes give the results they gave without a frame.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_WORKING_FRAME_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_WORKING_FRAME_H

#include <CGAL/Variational_mesh_optimization/internal/vec3.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

struct Working_frame
{
  bool identity = true;
  Vec3 centre{0, 0, 0};
  double scale = 1; // a power of two: scaling is exact

  // (p - centre) * scale, as p * scale - centre * scale so that no
  // intermediate overflows.
  Vec3 to_working(const Vec3& p) const
  {
    if(identity) return p;
    return Vec3{p[0] * scale - centre[0] * scale, p[1] * scale - centre[1] * scale, p[2] * scale - centre[2] * scale};
  }
  Vec3 to_user(const Vec3& q) const
  {
    if(identity) return q;
    return Vec3{q[0] / scale + centre[0], q[1] / scale + centre[1], q[2] / scale + centre[2]};
  }
  double length_to_working(double length) const { return length * scale; }
  double length_to_user(double length) const { return length / scale; }
};

/// The frame for the finite points of `points` (a range of points with
/// operator[] for coordinates; see the file's comment).
template <class PointRange>
Working_frame working_frame_of(const PointRange& points)
{
  Working_frame frame;
  bool first = true;
  Vec3 lo{0, 0, 0}, hi{0, 0, 0};
  for(const auto& q : points)
    for(int c = 0; c < 3; ++c)
    {
      const double v = double(q[c]);
      lo[c] = first ? v : (std::min)(lo[c], v);
      hi[c] = first ? v : (std::max)(hi[c], v);
      if(c == 2) first = false;
    }
  if(first) return frame;
  // Halves, so that neither the side nor the centre overflows.
  double half_side = 0, half_centre = 0;
  Vec3 centre{0, 0, 0};
  for(int c = 0; c < 3; ++c)
  {
    half_side = (std::max)(half_side, hi[c] / 2 - lo[c] / 2);
    centre[c] = hi[c] / 2 + lo[c] / 2;
    half_centre = (std::max)(half_centre, std::abs(centre[c]) / 2);
  }
  if(!(half_side > 0)) return frame; // every point the same: nothing to scale
  const double near = 65536.0;       // 2^16
  const double side = 2 * half_side; // may be infinite only where half_side is huge
  if(side >= 1 / near && side <= near && half_centre <= near * half_side) return frame;
  int exponent = 0;
  std::frexp(half_side, &exponent); // half_side in [2^(exponent-1), 2^exponent)
  if(-exponent > 1023) throw std::invalid_argument("the mesh is under 1e-307 across: its coordinates are subnormal numbers");
  frame.identity = false;
  // Moved only when far from the origin for its size: moving a mesh whose
  // box holds the origin would cost the digits of its small coordinates
  // (a single far outlier sets the box), and scaling alone is exact.
  if(half_centre > near * half_side) frame.centre = centre;
  frame.scale = std::ldexp(1.0, -exponent); // the largest side in [1, 2)
  return frame;
}

/// Moves the points `x` into their working frame and returns it; a sizing
/// field in `options` (a function of user positions giving user lengths) is
/// wrapped to take and give working ones. Only when the frame moves
/// anything, `user` keeps the user positions and `initial` the working
/// ones, so that the vertices that did not move are given back exactly as
/// they came.
template <class Kernel_options>
Working_frame enter_working_frame(std::vector<Vec3>& x, Kernel_options& options, std::vector<Vec3>& user,
                                  std::vector<Vec3>& initial)
{
  const Working_frame frame = working_frame_of(x);
  if(frame.identity) return frame;
  user = x;
  for(Vec3& p : x) p = frame.to_working(p);
  initial = x;
  if(options.edge_length_at)
  {
    auto user_field = options.edge_length_at;
    options.edge_length_at = [user_field, frame](const Vec3& q) {
      return frame.length_to_working(user_field(frame.to_user(q)));
    };
  }
  return frame;
}

/// The user position of a vertex now at working position `q` that started
/// at `initial` (from enter_working_frame) and at `user` in user
/// coordinates: `user` itself when it did not move.
inline Vec3 user_position(const Working_frame& frame, const Vec3& q, const Vec3& initial, const Vec3& user)
{
  if(frame.identity) return q;
  return q == initial ? user : frame.to_user(q);
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
