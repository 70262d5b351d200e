// SPDX-License-Identifier: GPL-3.0-or-later
// Peels the cells outside the complex off a Mesh_complex_3_in_triangulation_3
// and joins what is left to the infinite vertex, the shape CGAL's own
// IO::read_MEDIT gives a C3T3 read from a file.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_REMOVE_CELLS_OUTSIDE_COMPLEX_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_REMOVE_CELLS_OUTSIDE_COMPLEX_H

#include <CGAL/Handle_hash_function.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {

namespace internal {

// The facets on the boundary of a region of a triangulation's finite cells,
// each as its cell in the region and the vertices the infinite cell across it
// gets in positions 1, 2, 3 (the order that orients it consistently with its
// neighbour, by CGAL's convention), and across each of its edges (named by
// the opposite slot) the neighbouring boundary facet.
template <class Cell_handle>
struct Region_boundary
{
  struct Facet
  {
    Cell_handle cell;
    int index;
    std::array<std::uint32_t, 3> v;
  };
  std::vector<Facet> facets;
  std::vector<std::array<std::uint32_t, 3>> across;
  bool is_sphere = false; // the region is a ball: a cone over its boundary is a valid triangulation
};

template <class Tr, class Number, class In_region>
Region_boundary<typename Tr::Cell_handle> region_boundary(const Tr& tr, const Number& number,
                                                           const In_region& in_region)
{
  Region_boundary<typename Tr::Cell_handle> r;
  std::vector<char> touched(number.size(), 0);
  for(auto c = tr.finite_cells_begin(); c != tr.finite_cells_end(); ++c)
    if(in_region(c))
      for(int i = 0; i < 4; ++i)
      {
        touched[number.at(c->vertex(i))] = 1;
        if(in_region(c->neighbor(i))) continue;
        const int a = (i + 1) % 4, b = (i + 2) % 4, d = (i + 3) % 4;
        const bool even = i % 2 == 0;
        r.facets.push_back({c, i, {number.at(c->vertex(even ? b : d)), number.at(c->vertex(a)),
                                   number.at(c->vertex(even ? d : b))}});
      }
  if(r.facets.empty() || std::find(touched.begin(), touched.end(), 0) != touched.end()) return r;

  // Each edge on exactly two facets; the corners (facet, slot) of a vertex
  // joined across its edges make one fan; the facets joined make one surface,
  // of Euler characteristic 2.
  struct Edge_use
  {
    std::uint64_t key;
    std::uint32_t facet;
    std::uint32_t slot;
  };
  const auto& facets = r.facets;
  std::vector<Edge_use> uses;
  uses.reserve(3 * facets.size());
  for(std::uint32_t f = 0; f < facets.size(); ++f)
    for(std::uint32_t s = 0; s < 3; ++s)
    {
      std::uint64_t p = facets[f].v[(s + 1) % 3], q = facets[f].v[(s + 2) % 3];
      if(p > q) std::swap(p, q);
      uses.push_back({(p << 32) | q, f, s});
    }
  std::sort(uses.begin(), uses.end(), [](const Edge_use& x, const Edge_use& y) { return x.key < y.key; });
  std::vector<std::uint32_t> corner_root(3 * facets.size()), facet_root(facets.size());
  for(std::uint32_t k = 0; k < corner_root.size(); ++k) corner_root[k] = k;
  for(std::uint32_t k = 0; k < facet_root.size(); ++k) facet_root[k] = k;
  auto find = [](std::vector<std::uint32_t>& root, std::uint32_t x) {
    while(root[x] != x) x = root[x] = root[root[x]];
    return x;
  };
  auto join = [&](std::vector<std::uint32_t>& root, std::uint32_t x, std::uint32_t y) {
    root[find(root, x)] = find(root, y);
  };
  auto corner = [&](std::uint32_t f, std::uint32_t vertex) {
    return 3 * f + std::uint32_t(std::find(facets[f].v.begin(), facets[f].v.end(), vertex) - facets[f].v.begin());
  };
  r.across.resize(facets.size());
  for(std::size_t k = 0; k < uses.size(); k += 2)
  {
    if(k + 1 >= uses.size() || uses[k + 1].key != uses[k].key) return r;
    if(k + 2 < uses.size() && uses[k + 2].key == uses[k].key) return r;
    const Edge_use& x = uses[k];
    const Edge_use& y = uses[k + 1];
    r.across[x.facet][x.slot] = y.facet;
    r.across[y.facet][y.slot] = x.facet;
    join(facet_root, x.facet, y.facet);
    for(const std::uint32_t vertex : {std::uint32_t(x.key >> 32), std::uint32_t(x.key & 0xffffffffu)})
      join(corner_root, corner(x.facet, vertex), corner(y.facet, vertex));
  }
  std::vector<std::uint32_t> fan(number.size(), std::uint32_t(-1));
  long vertices = 0;
  for(std::uint32_t f = 0; f < facets.size(); ++f)
  {
    if(find(facet_root, f) != find(facet_root, 0)) return r; // a second component
    for(std::uint32_t s = 0; s < 3; ++s)
    {
      const std::uint32_t root = find(corner_root, 3 * f + s);
      std::uint32_t& seen = fan[facets[f].v[s]];
      if(seen == std::uint32_t(-1))
      {
        seen = root;
        ++vertices;
      }
      else if(seen != root)
        return r; // the region touches itself at this vertex
    }
  }
  r.is_sphere = vertices - long(uses.size() / 2) + long(facets.size()) == 2;
  return r;
}

} // namespace internal

/// Removes from `c3t3`'s triangulation finite cells outside the complex and
/// gives each facet on the boundary of the cells left an infinite cell: the
/// triangulation then covers the domain (as after `CGAL::IO::read_MEDIT`),
/// not the convex hull of its points, and stays a valid triangulation data
/// structure (the cells left fill a ball).
///
/// All of them go when the cells in the complex fill a ball (their boundary is
/// one closed surface of genus 0, touching itself nowhere, and every vertex is
/// on a cell in the complex). Otherwise they are peeled off from the hull
/// inwards, breadth first, each only if it meets the boundary of the cells
/// left in one facet whose opposite vertex is not on that boundary, or in two
/// facets whose opposite edge is not on it, so that what is left stays a
/// ball: outside cells in a handle's tunnel or a cavity, and some near them,
/// stay.
///
/// The cells in the complex, their handles and data, all vertices, and the
/// complex's facets, edges and corners stay; facets and edges in the complex
/// that no cell left has (a raw Mesh_3 mesh has a few facets between two
/// outside cells) leave the complex.
///
/// Why: with fixed connectivity, the outside cells (often flat slivers on the
/// boundary) and the convexity of the hull hold boundary vertices back.
/// Afterwards `Triangulation_3::is_valid()` still holds (every finite cell is
/// positively oriented), but the hull need not be convex: point location
/// outside the domain and CGAL's refinement no longer work (neither do they
/// once vertices have moved).
///
/// Returns the number of finite cells outside the complex that stay. Does
/// nothing unless the triangulation has dimension 3.
template <class C3T3>
std::size_t remove_cells_outside_complex(C3T3& c3t3)
{
  using Tr = typename C3T3::Triangulation;
  using Vertex_handle = typename Tr::Vertex_handle;
  using Cell_handle = typename Tr::Cell_handle;
  Tr& tr = c3t3.triangulation();
  const std::size_t outside_at_start = tr.number_of_finite_cells() - c3t3.number_of_cells_in_complex();
  if(tr.dimension() != 3 || outside_at_start == 0) return outside_at_start;

  std::unordered_map<Vertex_handle, std::uint32_t, Handle_hash_function> number;
  std::vector<Vertex_handle> handle;
  for(auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
  {
    number.emplace(v, std::uint32_t(handle.size()));
    handle.push_back(v);
  }
  // The region kept: the cells in the complex and the outside cells not peeled.
  std::unordered_map<Cell_handle, bool, Handle_hash_function> peeled;
  for(auto c = tr.finite_cells_begin(); c != tr.finite_cells_end(); ++c)
    if(!c3t3.is_in_complex(c)) peeled.emplace(c, true);
  auto in_region = [&](Cell_handle c) {
    if(tr.is_infinite(c)) return false;
    const auto it = peeled.find(c);
    return it == peeled.end() || !it->second;
  };
  auto boundary = internal::region_boundary(tr, number, in_region);
  std::size_t outside_left = 0;
  if(!boundary.is_sphere)
  {
    for(auto& entry : peeled) entry.second = false;
    outside_left = peeled.size();
    auto edge_key = [&](Vertex_handle a, Vertex_handle b) {
      std::uint64_t p = number.at(a), q = number.at(b);
      if(p > q) std::swap(p, q);
      return (p << 32) | q;
    };
    std::vector<int> vertex_on_boundary(handle.size(), 0);
    std::unordered_map<std::uint64_t, int> edge_on_boundary;
    auto count_facet = [&](Cell_handle c, int i, int change) {
      for(int k = 1; k < 4; ++k)
      {
        const Vertex_handle a = c->vertex((i + k) % 4);
        vertex_on_boundary[number.at(a)] += change;
        edge_on_boundary[edge_key(a, c->vertex((i + k % 3 + 1) % 4))] += change;
      }
    };
    std::vector<Cell_handle> queue;
    for(auto c = tr.finite_cells_begin(); c != tr.finite_cells_end(); ++c)
      for(int i = 0; i < 4; ++i)
        if(tr.is_infinite(c->neighbor(i)))
        {
          count_facet(c, i, +1);
          if(!c3t3.is_in_complex(c)) queue.push_back(c);
        }
    auto try_to_peel = [&](Cell_handle c) {
      int on_boundary[4], k = 0;
      for(int i = 0; i < 4; ++i)
        if(!in_region(c->neighbor(i))) on_boundary[k++] = i;
      if(k == 0 || k > 2) return false; // with three, the cell is its far vertex's last one
      if(k == 1 && vertex_on_boundary[number.at(c->vertex(on_boundary[0]))] != 0) return false;
      if(k == 2 && edge_on_boundary[edge_key(c->vertex(on_boundary[0]), c->vertex(on_boundary[1]))] != 0)
        return false;
      for(int i = 0; i < 4; ++i) count_facet(c, i, in_region(c->neighbor(i)) ? +1 : -1);
      peeled[c] = true;
      --outside_left;
      return true;
    };
    // A cell refused may be taken once its neighbourhood has changed: sweep
    // again until nothing more goes.
    for(bool progress = true; progress;)
    {
      progress = false;
      for(std::size_t head = 0; head < queue.size(); ++head)
      {
        const Cell_handle c = queue[head];
        if(!in_region(c) || c3t3.is_in_complex(c) || !try_to_peel(c)) continue;
        progress = true;
        for(int i = 0; i < 4; ++i)
          if(in_region(c->neighbor(i)) && !c3t3.is_in_complex(c->neighbor(i))) queue.push_back(c->neighbor(i));
      }
      queue.clear();
      if(progress)
        for(const auto& [c, gone] : peeled)
          if(!gone) queue.push_back(c);
    }
    boundary = internal::region_boundary(tr, number, in_region);
    if(!boundary.is_sphere) return outside_at_start; // cannot happen: peeling keeps a ball
  }

  // Facets and edges in the complex that no cell left has.
  std::vector<typename Tr::Facet> orphan_facets;
  for(auto f = c3t3.facets_in_complex_begin(); f != c3t3.facets_in_complex_end(); ++f)
    if(!in_region(f->first) && !in_region(f->first->neighbor(f->second))) orphan_facets.push_back(*f);
  std::vector<std::pair<Vertex_handle, Vertex_handle>> orphan_edges;
  for(auto e = c3t3.edges_in_complex_begin(); e != c3t3.edges_in_complex_end(); ++e)
  {
    bool kept = false;
    auto c = tr.incident_cells(*e), done = c;
    do kept = in_region(c); while(!kept && ++c != done);
    if(!kept) orphan_edges.emplace_back(e->first->vertex(e->second), e->first->vertex(e->third));
  }
  for(const auto& f : orphan_facets) c3t3.remove_from_complex(f);
  for(const auto& [a, b] : orphan_edges) c3t3.remove_from_complex(a, b);

  std::vector<Cell_handle> removed;
  for(auto c = tr.all_cells_begin(); c != tr.all_cells_end(); ++c)
    if(!in_region(c)) removed.push_back(c);
  const auto& facets = boundary.facets;
  std::vector<Cell_handle> cone(facets.size());
  const Vertex_handle infinite = tr.infinite_vertex();
  for(std::size_t f = 0; f < facets.size(); ++f)
  {
    cone[f] = tr.tds().create_cell(infinite, handle[facets[f].v[0]], handle[facets[f].v[1]], handle[facets[f].v[2]]);
    cone[f]->set_neighbor(0, facets[f].cell);
    facets[f].cell->set_neighbor(facets[f].index, cone[f]);
    cone[f]->set_surface_patch_index(0, facets[f].cell->surface_patch_index(facets[f].index));
  }
  for(std::size_t f = 0; f < facets.size(); ++f)
    for(int s = 0; s < 3; ++s) cone[f]->set_neighbor(s + 1, cone[boundary.across[f][s]]);
  tr.tds().delete_cells(removed.begin(), removed.end());
  for(auto c = tr.finite_cells_begin(); c != tr.finite_cells_end(); ++c)
    for(int k = 0; k < 4; ++k) c->vertex(k)->set_cell(c);
  infinite->set_cell(cone.front());
  return outside_left;
}

} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
