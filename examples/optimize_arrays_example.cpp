// SPDX-License-Identifier: GPL-3.0-or-later
// Optimizing a tetrahedral mesh held in plain arrays, as a simulation code
// would: a unit cube split into tetrahedra, its interior vertices displaced,
// then smoothed back without inverting anything.
#include <CGAL/Variational_mesh_optimization/optimize_tetrahedral_mesh.h>
#include <CGAL/Variational_mesh_optimization/tetrahedral_mesh_quality.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

namespace VMO = CGAL::Variational_mesh_optimization;

int main()
{
  const int n = 6;
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<int, 4>> tets;
  auto id = [&](int i, int j, int k) { return (i * (n + 1) + j) * (n + 1) + k; };
  for(int i = 0; i <= n; ++i)
    for(int j = 0; j <= n; ++j)
      for(int k = 0; k <= n; ++k)
      {
        const bool interior = i > 0 && j > 0 && k > 0 && i < n && j < n && k < n;
        // A smooth displacement of the interior, like a deforming domain.
        const double s = interior ? 0.3 * std::sin(i + 2.0 * j) : 0.0;
        points.push_back({double(i) + s, double(j) + 0.5 * s, double(k)});
      }
  const int paths[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for(int i = 0; i < n; ++i)
    for(int j = 0; j < n; ++j)
      for(int k = 0; k < n; ++k)
        for(const auto& path : paths)
        {
          int c[3] = {i, j, k};
          std::array<int, 4> t;
          t[0] = id(i, j, k);
          for(int s = 0; s < 3; ++s) { ++c[path[s]]; t[s + 1] = id(c[0], c[1], c[2]); }
          // Keep CGAL's orientation: the signed volume must be positive.
          const auto& a = points[t[0]]; const auto& b = points[t[1]];
          const auto& cc = points[t[2]]; const auto& d = points[t[3]];
          const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
          const double v[3] = {cc[0] - a[0], cc[1] - a[1], cc[2] - a[2]};
          const double w[3] = {d[0] - a[0], d[1] - a[1], d[2] - a[2]};
          const double det = u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) +
                             u[2] * (v[0] * w[1] - v[1] * w[0]);
          if(det < 0) std::swap(t[2], t[3]);
          tets.push_back(t);
        }

  const auto before = VMO::tetrahedral_mesh_quality(points, tets);
  const VMO::Optimization_result result =
    VMO::optimize_tetrahedral_mesh(points, tets, VMO::parameters::mu(0.5).number_of_iterations(10));
  const auto after = VMO::tetrahedral_mesh_quality(points, tets);
  std::printf("%zu tetrahedra, %zu iterations\n", tets.size(), result.history.size() - 1);
  std::printf("min dihedral %.2f -> %.2f, max dihedral %.2f -> %.2f, inverted %zu\n", before.min_dihedral_angle,
              after.min_dihedral_angle, before.max_dihedral_angle, after.max_dihedral_angle, after.inverted_or_flat);
  const bool improved = after.min_dihedral_angle > before.min_dihedral_angle && after.inverted_or_flat == 0;
  return improved ? 0 : 1;
}
