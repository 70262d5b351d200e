// SPDX-License-Identifier: GPL-3.0-or-later
// Converts the cells in a Mesh_complex_3_in_triangulation_3 to a MEDIT mesh
// held in arrays: the vertices used by cells in the complex (in triangulation
// order), the cells with their subdomain index, and the facets in the complex
// with their surface patch index, the edges in the complex with their curve
// index, and the corners (vertices in the complex). Unlike CGAL 5.5's IO::write_MEDIT it writes
// no unused vertex and every facet once.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_IO_C3T3_TO_MEDIT_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_IO_C3T3_TO_MEDIT_H

#include <CGAL/Variational_mesh_optimization/IO/medit.h>
#include <CGAL/Handle_hash_function.h>
#include <CGAL/number_utils.h>

#include <map>
#include <unordered_map>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace IO {

template <class C3T3>
Medit_mesh c3t3_to_medit(const C3T3& c3t3)
{
  using Tr = typename C3T3::Triangulation;
  using Vertex_handle = typename Tr::Vertex_handle;
  const Tr& tr = c3t3.triangulation();
  Medit_mesh m;
  std::unordered_map<Vertex_handle, int, Handle_hash_function> index;
  auto id = [&](Vertex_handle v) {
    auto it = index.find(v);
    if(it != index.end()) return it->second;
    const auto p = tr.geom_traits().construct_point_3_object()(tr.point(v));
    m.vertices.push_back({CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z())});
    m.vertex_references.push_back(0);
    const int i = int(m.vertices.size() - 1);
    index.emplace(v, i);
    return i;
  };
  // Number the vertices in triangulation order, as a reader of the
  // triangulation would.
  std::unordered_map<Vertex_handle, bool, Handle_hash_function> used;
  for(auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c)
    for(int k = 0; k < 4; ++k) used[c->vertex(k)] = true;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
    if(used.count(v)) id(v);
  for(auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c)
  {
    m.tetrahedra.push_back({id(c->vertex(0)), id(c->vertex(1)), id(c->vertex(2)), id(c->vertex(3))});
    m.tetrahedron_references.push_back(int(c3t3.subdomain_index(c)));
  }
  std::map<typename C3T3::Surface_patch_index, int> patch_number;
  for(auto f = c3t3.facets_in_complex_begin(); f != c3t3.facets_in_complex_end(); ++f)
  {
    const auto c = f->first;
    const int i = f->second;
    std::array<int, 3> t;
    int k = 0;
    bool ok = true;
    for(int j = 0; j < 4; ++j)
      if(j != i)
      {
        if(!index.count(c->vertex(j))) ok = false; // a facet away from the cells in the complex
        else t[k++] = index.at(c->vertex(j));
      }
    if(!ok) continue;
    m.triangles.push_back(t);
    // Patch indices may be pairs of subdomains: number them 1, 2, ... in
    // order of appearance.
    const auto patch = c3t3.surface_patch_index(*f);
    auto it = patch_number.find(patch);
    if(it == patch_number.end()) it = patch_number.emplace(patch, int(patch_number.size()) + 1).first;
    m.triangle_references.push_back(it->second);
  }
  // Feature curves and corners, when the domain had features.
  std::map<typename C3T3::Curve_index, int> curve_number;
  for(auto e = c3t3.edges_in_complex_begin(); e != c3t3.edges_in_complex_end(); ++e)
  {
    const auto a = e->first->vertex(e->second), b = e->first->vertex(e->third);
    if(!index.count(a) || !index.count(b)) continue;
    m.edges.push_back({index.at(a), index.at(b)});
    auto it = curve_number.find(c3t3.curve_index(*e));
    if(it == curve_number.end()) it = curve_number.emplace(c3t3.curve_index(*e), int(curve_number.size()) + 1).first;
    m.edge_references.push_back(it->second);
  }
  for(auto v = c3t3.vertices_in_complex_begin(); v != c3t3.vertices_in_complex_end(); ++v)
    if(index.count(v)) m.corners.push_back(index.at(v));
  m.sections = {{"Vertices", ""}};
  if(!m.edges.empty()) m.sections.push_back({"Edges", ""});
  m.sections.push_back({"Triangles", ""});
  m.sections.push_back({"Tetrahedra", ""});
  if(!m.corners.empty()) m.sections.push_back({"Corners", ""});
  return m;
}

} // namespace IO
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
