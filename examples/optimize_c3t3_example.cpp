// SPDX-License-Identifier: GPL-3.0-or-later
// Post-processing the output of CGAL::make_mesh_3 with the variational
// optimizer, in place of CGAL's own optimizers. The raw mesh comes from
// tools/mesh_generation.h: make_mesh_3 with no_perturb, no_exude, no_odt,
// no_lloyd (see that file for the criteria).
#include "mesh_generation.h"

#include <CGAL/Mesh_3/min_dihedral_angle.h>
#include <CGAL/variational_optimize_mesh_3.h>

#include <algorithm>
#include <cstdio>
#include <string>

namespace VMO = CGAL::Variational_mesh_optimization;

int main(int argc, char** argv)
{
  std::string file = std::string(VMO_DEFAULT_DATA_DIR) + "/meshes/elephant.off";
  if(argc > 1) file = argv[1];
  vmo_tools::C3T3 c3t3;
  try
  {
    const vmo_tools::Surface surface = vmo_tools::read_closed_surface(file);
    vmo_tools::make_raw_mesh_3(surface, vmo_tools::default_size(surface), c3t3);
  }
  catch(const std::exception& e)
  {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }

  // Worst dihedral angle over the cells that have a vertex inside the domain:
  // with the boundary fixed, the others cannot change.
  auto min_angle = [&] {
    double m = 180;
    for(auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c)
    {
      bool movable = false;
      for(int k = 0; k < 4; ++k) movable = movable || c3t3.in_dimension(c->vertex(k)) == 3;
      if(movable) m = (std::min)(m, double(CGAL::Mesh_3::minimum_dihedral_angle(c3t3.triangulation().tetrahedron(c))));
    }
    return m;
  };
  const double before = min_angle();
  const CGAL::Mesh_optimization_return_code code =
    CGAL::variational_optimize_mesh_3(c3t3, VMO::parameters::mu(1.0).number_of_iterations(10).verbose(true));
  const double after = min_angle();
  std::printf("%zu cells: min dihedral over cells with an interior vertex %.2f -> %.2f (return code %d)\n",
              std::size_t(c3t3.number_of_cells_in_complex()), before, after, int(code));
  return after >= before ? 0 : 1;
}
