// Small fixed-size vector helpers used by the optimization kernel.
// The kernel works on plain double arrays, not on CGAL handles, so these
// helpers keep the hot loops free of kernel-object construction.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_VEC3_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_VEC3_H

#include <array>
#include <cmath>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

using Vec3 = std::array<double, 3>;

inline Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 operator-(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 operator*(double s, const Vec3& a) { return {s * a[0], s * a[1], s * a[2]}; }
inline Vec3& operator+=(Vec3& a, const Vec3& b) { a[0] += b[0]; a[1] += b[1]; a[2] += b[2]; return a; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b)
{
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double squared_length(const Vec3& a) { return dot(a, a); }

// Symmetric 3x3 matrix stored as (xx, yy, zz, xy, xz, yz).
using Sym3 = std::array<double, 6>;

inline void add_scaled_identity(Sym3& h, double s) { h[0] += s; h[1] += s; h[2] += s; }
// h += s * (a b^T + b a^T)
inline void add_symmetric_outer(Sym3& h, double s, const Vec3& a, const Vec3& b)
{
  h[0] += 2 * s * a[0] * b[0];
  h[1] += 2 * s * a[1] * b[1];
  h[2] += 2 * s * a[2] * b[2];
  h[3] += s * (a[0] * b[1] + b[0] * a[1]);
  h[4] += s * (a[0] * b[2] + b[0] * a[2]);
  h[5] += s * (a[1] * b[2] + b[1] * a[2]);
}
// h += s * a a^T
inline void add_outer(Sym3& h, double s, const Vec3& a)
{
  h[0] += s * a[0] * a[0];
  h[1] += s * a[1] * a[1];
  h[2] += s * a[2] * a[2];
  h[3] += s * a[0] * a[1];
  h[4] += s * a[0] * a[2];
  h[5] += s * a[1] * a[2];
}
inline Vec3 multiply(const Sym3& h, const Vec3& v)
{
  return {h[0] * v[0] + h[3] * v[1] + h[4] * v[2],
          h[3] * v[0] + h[1] * v[1] + h[5] * v[2],
          h[4] * v[0] + h[5] * v[1] + h[2] * v[2]};
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
