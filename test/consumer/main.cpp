// SPDX-License-Identifier: GPL-3.0-or-later
// Smooths one interior vertex of a small cube mesh through the installed headers.
#include <CGAL/Variational_mesh_optimization/optimize_tetrahedral_mesh.h>
#include <CGAL/Variational_mesh_optimization/tetrahedral_mesh_quality.h>

#include <array>
#include <cstdio>
#include <vector>

int main()
{
  namespace VMO = CGAL::Variational_mesh_optimization;
  // The eight corners of a cube and a displaced centre, split into 12 tetrahedra.
  std::vector<std::array<double, 3>> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0, 0, 1},
                                          {1, 0, 1}, {0, 1, 1}, {1, 1, 1}, {0.8, 0.3, 0.6}};
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  std::vector<std::array<int, 4>> tets;
  for(const auto& f : faces)
  {
    std::array<int, 4> a = {f[0], f[1], f[2], 8}, b = {f[0], f[2], f[3], 8};
    for(auto t : {a, b})
    {
      const auto q = VMO::dihedral_angles(p[t[0]], p[t[1]], p[t[2]], p[t[3]]);
      (void)q;
      tets.push_back(t);
    }
  }
  // Orient every tetrahedron positively.
  for(auto& t : tets)
  {
    const std::array<VMO::internal::Vec3, 4> x = {p[t[0]], p[t[1]], p[t[2]], p[t[3]]};
    if(VMO::internal::Tetrahedron_element::signed_measure(x.data()) < 0) std::swap(t[0], t[1]);
  }
  const auto before = VMO::tetrahedral_mesh_quality(p, tets);
  VMO::optimize_tetrahedral_mesh(p, tets, VMO::parameters::mu(1.0).number_of_iterations(20));
  const auto after = VMO::tetrahedral_mesh_quality(p, tets);
  std::printf("centre (%.3f %.3f %.3f), min dihedral %.2f -> %.2f\n", p[8][0], p[8][1], p[8][2],
              before.min_dihedral_angle, after.min_dihedral_angle);
  return after.min_dihedral_angle > before.min_dihedral_angle && after.inverted_or_flat == 0 ? 0 : 1;
}
