// SPDX-License-Identifier: GPL-3.0-or-later
// The surfaces of a tetrahedral mesh held in arrays: its boundary faces
// (faces of one tetrahedron) and, when tetrahedra carry subdomain labels, the
// interfaces between subdomains (faces of two tetrahedra with different
// labels). Boundary_geometry turns them into patches, curves and corners.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_TETRAHEDRAL_BOUNDARY_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_TETRAHEDRAL_BOUNDARY_H

#include <CGAL/Variational_mesh_optimization/internal/boundary_geometry.h>
#include <CGAL/Variational_mesh_optimization/internal/parallel.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedron_element.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

/// The faces of `count` tetrahedra, `make(t, f)` filling the four of
/// tetrahedron t (each with its vertices in increasing order in `sorted`),
/// ordered by `less`, which must order first by sorted[0]: a counting sort by
/// the smallest vertex, then each vertex's few faces sorted, in parallel. (A
/// full sort of all the faces was a fifth of `vmo optimize`'s time on 4M
/// tetrahedra.)
template <class Face, class Make, class Less>
std::vector<Face> faces_in_order(std::size_t count, const Make& make, const Less& less)
{
  std::uint32_t n = 0;
  Face f[4];
  for(std::size_t t = 0; t < count; ++t)
  {
    make(t, f);
    for(int k = 0; k < 4; ++k) n = (std::max)(n, f[k].sorted[0] + 1);
  }
  std::vector<std::size_t> offset(std::size_t(n) + 1, 0);
  for(std::size_t t = 0; t < count; ++t)
  {
    make(t, f);
    for(int k = 0; k < 4; ++k) ++offset[f[k].sorted[0] + 1];
  }
  for(std::size_t a = 0; a < n; ++a) offset[a + 1] += offset[a];
  std::vector<Face> faces(offset[n]);
  std::vector<std::size_t> next(offset.begin(), offset.end() - 1);
  for(std::size_t t = 0; t < count; ++t)
  {
    make(t, f);
    for(int k = 0; k < 4; ++k) faces[next[f[k].sorted[0]]++] = f[k];
  }
  parallel_for_each_index(
    n, [&](std::size_t a) {
      std::sort(faces.begin() + std::ptrdiff_t(offset[a]), faces.begin() + std::ptrdiff_t(offset[a + 1]), less);
    },
    256);
  return faces;
}

/// Faces of positively oriented tetrahedra that lie on one tetrahedron
/// (oriented outwards) or, with `labels` (one per tetrahedron), between two
/// tetrahedra of different labels (oriented out of the smaller label).
template <class TetRange>
std::vector<std::array<std::uint32_t, 3>> surface_faces(const TetRange& tets, const std::vector<long long>* labels = nullptr)
{
  struct Face
  {
    std::array<std::uint32_t, 3> sorted, oriented;
    std::uint32_t tet;
  };
  const auto begin = std::begin(tets);
  const std::vector<Face> faces = faces_in_order<Face>(
    std::size_t(std::distance(std::begin(tets), std::end(tets))),
    [&](std::size_t t, Face* f) {
      const auto& c = *(begin + std::ptrdiff_t(t));
      for(int k = 0; k < 4; ++k)
      {
        const int* p = Tetrahedron_element::relabel(k);
        // (x_p1, x_p2, x_p3) seen from x_p0 is clockwise: outward for the cell.
        f[k].oriented = {std::uint32_t(c[p[1]]), std::uint32_t(c[p[2]]), std::uint32_t(c[p[3]])};
        f[k].sorted = f[k].oriented;
        std::sort(f[k].sorted.begin(), f[k].sorted.end());
        f[k].tet = std::uint32_t(t);
      }
    },
    [](const Face& a, const Face& b) { return a.sorted < b.sorted; });
  std::vector<std::array<std::uint32_t, 3>> result;
  for(std::size_t i = 0; i < faces.size();)
  {
    std::size_t j = i + 1;
    while(j < faces.size() && faces[j].sorted == faces[i].sorted) ++j;
    const bool interface = labels && j - i == 2 && (*labels)[faces[i].tet] != (*labels)[faces[i + 1].tet];
    if(j - i == 1) result.push_back(faces[i].oriented);
    // Interfaces face out of the subdomain with the smaller label, so each is
    // oriented consistently.
    if(interface)
      result.push_back((*labels)[faces[i].tet] < (*labels)[faces[i + 1].tet] ? faces[i].oriented : faces[i + 1].oriented);
    i = j;
  }
  return result;
}

/// Each subdomain's boundary, for the volume bound: the faces of the first
/// `count` positively oriented tetrahedra that no other of them shares, or
/// that one of another label (`labels`, per tetrahedron; null: one label)
/// shares, oriented out of their tetrahedron, with its subdomain (labels
/// numbered from 0 in increasing order). An interface appears once per side.
template <class TetRange>
void subdomain_boundary_faces(const TetRange& tets, std::size_t count, const std::vector<long long>* labels,
                              std::vector<std::array<std::uint32_t, 3>>& faces, std::vector<std::uint32_t>& subdomain)
{
  std::vector<long long> names;
  if(labels)
  {
    names.assign(labels->begin(), labels->begin() + std::ptrdiff_t(count));
    std::sort(names.begin(), names.end());
    names.erase(std::unique(names.begin(), names.end()), names.end());
  }
  auto number = [&](std::size_t t) -> std::uint32_t {
    return labels ? std::uint32_t(std::lower_bound(names.begin(), names.end(), (*labels)[t]) - names.begin()) : 0;
  };
  struct Face
  {
    std::array<std::uint32_t, 3> sorted, oriented;
    std::uint32_t subdomain;
  };
  const std::vector<Face> all = faces_in_order<Face>(
    count,
    [&](std::size_t t, Face* f) {
      const std::uint32_t s = number(t);
      for(int k = 0; k < 4; ++k)
      {
        const int* p = Tetrahedron_element::relabel(k);
        f[k].oriented = {std::uint32_t(tets[t][p[1]]), std::uint32_t(tets[t][p[2]]), std::uint32_t(tets[t][p[3]])};
        f[k].sorted = f[k].oriented;
        std::sort(f[k].sorted.begin(), f[k].sorted.end());
        f[k].subdomain = s;
      }
    },
    [](const Face& a, const Face& b) {
      return a.sorted < b.sorted || (a.sorted == b.sorted && a.subdomain < b.subdomain);
    });
  faces.clear();
  subdomain.clear();
  for(std::size_t i = 0; i < all.size();)
  {
    std::size_t j = i + 1;
    while(j < all.size() && all[j].sorted == all[i].sorted) ++j;
    if(j - i == 1 || (j - i == 2 && all[i].subdomain != all[i + 1].subdomain))
      for(std::size_t k = i; k < j; ++k)
      {
        faces.push_back(all[k].oriented);
        subdomain.push_back(all[k].subdomain);
      }
    i = j;
  }
}

/// A face that no valid tetrahedral mesh has: one of two tetrahedra with the
/// same vertices, one shared by more than two tetrahedra, or one shared by
/// two that lie on the same side of it (they overlap).
struct Misplaced_face
{
  enum Kind { REPEATED_TETRAHEDRON, SHARED_BY_MORE_THAN_TWO, OVERLAP };
  Kind kind;
  std::array<std::uint32_t, 3> vertices; // sorted
  std::uint32_t first_tet, second_tet;   // first_tet < second_tet share it (the repeated ones, or on the same side)
  std::size_t tetrahedra;                // how many share it
};

/// Looks for a misplaced face among the faces of the positively oriented
/// tetrahedra `tets` (a random-access range); true, and `bad` set to the
/// first one in the order of the faces' vertices, if there is one. Linear
/// time: faces are bucketed by their smallest vertex.
template <class TetRange>
bool find_misplaced_face(const TetRange& tets, Misplaced_face& bad)
{
  struct Entry
  {
    std::uint32_t b, c, tet; // the face's two larger vertices
    bool even;               // its outward orientation is an even permutation of (a, b, c)
  };
  auto for_each_face = [&](auto&& visit) {
    for(std::size_t t = 0; t < std::size_t(tets.size()); ++t)
      for(int k = 0; k < 4; ++k)
      {
        const int* p = Tetrahedron_element::relabel(k);
        const std::uint32_t o[3] = {std::uint32_t(tets[t][p[1]]), std::uint32_t(tets[t][p[2]]), std::uint32_t(tets[t][p[3]])};
        // Rotated to start at its smallest vertex, an even permutation goes up.
        const int m = o[0] < o[1] ? (o[0] < o[2] ? 0 : 2) : (o[1] < o[2] ? 1 : 2);
        const std::uint32_t b = o[(m + 1) % 3], c = o[(m + 2) % 3];
        visit(o[m], Entry{(std::min)(b, c), (std::max)(b, c), std::uint32_t(t), b < c});
      }
  };
  std::uint32_t n = 0;
  for_each_face([&](std::uint32_t a, const Entry& e) { n = (std::max)(n, (std::max)(a, e.c) + 1); });
  std::vector<std::size_t> offset(std::size_t(n) + 1, 0);
  for_each_face([&](std::uint32_t a, const Entry&) { ++offset[a + 1]; });
  for(std::size_t a = 0; a < n; ++a) offset[a + 1] += offset[a];
  std::vector<Entry> entries(offset[n]);
  std::vector<std::size_t> next(offset.begin(), offset.end() - 1);
  for_each_face([&](std::uint32_t a, const Entry& e) { entries[next[a]++] = e; });
  auto same_vertices = [&](std::uint32_t s, std::uint32_t t) {
    std::array<std::uint32_t, 4> u, v;
    for(int k = 0; k < 4; ++k) { u[k] = std::uint32_t(tets[s][k]); v[k] = std::uint32_t(tets[t][k]); }
    std::sort(u.begin(), u.end());
    std::sort(v.begin(), v.end());
    return u == v;
  };
  parallel_for_each_index(
    n, [&](std::size_t a) {
      std::sort(entries.begin() + std::ptrdiff_t(offset[a]), entries.begin() + std::ptrdiff_t(offset[a + 1]),
                [](const Entry& x, const Entry& y) {
                  return x.b < y.b || (x.b == y.b && (x.c < y.c || (x.c == y.c && x.tet < y.tet)));
                });
    },
    256);
  for(std::uint32_t a = 0; a < n; ++a)
  {
    const auto first = entries.begin() + std::ptrdiff_t(offset[a]), last = entries.begin() + std::ptrdiff_t(offset[a + 1]);
    for(auto i = first; i != last;)
    {
      auto j = i + 1;
      while(j != last && j->b == i->b && j->c == i->c) ++j;
      const std::size_t count = std::size_t(j - i);
      if(count > 1)
      {
        Misplaced_face f{Misplaced_face::OVERLAP, {a, i->b, i->c}, 0, 0, count};
        bool same_side = false;
        // The first pair on the same side, or the first repeated one.
        for(auto x = i; x != j; ++x)
          for(auto y = x + 1; y != j; ++y)
            if(x->even == y->even && f.kind != Misplaced_face::REPEATED_TETRAHEDRON)
            {
              const bool repeated = same_vertices(x->tet, y->tet);
              if(!same_side || repeated) { f.first_tet = x->tet; f.second_tet = y->tet; }
              if(repeated) f.kind = Misplaced_face::REPEATED_TETRAHEDRON;
              same_side = true;
            }
        if(f.kind != Misplaced_face::REPEATED_TETRAHEDRON && count > 2)
        {
          f.kind = Misplaced_face::SHARED_BY_MORE_THAN_TWO;
          if(!same_side) { f.first_tet = i->tet; f.second_tet = (i + 1)->tet; }
        }
        if(same_side || count > 2)
        {
          bad = f;
          return true;
        }
      }
      i = j;
    }
  }
  return false;
}

/// Outward boundary faces of positively oriented tetrahedra.
template <class TetRange>
std::vector<std::array<std::uint32_t, 3>> boundary_faces(const TetRange& tets)
{
  return surface_faces(tets);
}

/// The boundary description of a tetrahedral mesh in arrays: its surface
/// faces, each labelled by the given triangle with the same vertices (label
/// LLONG_MIN for faces no given triangle matches), given triangles inside the
/// mesh (faces of two tetrahedra) added as internal surfaces, and the marked
/// edges.
template <class TetRange>
Boundary_description tetrahedral_boundary_description(
  const TetRange& tets, const std::vector<long long>* tet_labels,
  const std::vector<std::array<std::uint32_t, 3>>& triangles, const std::vector<long long>& triangle_labels,
  const std::vector<std::array<std::uint32_t, 2>>& edges, const std::vector<long long>& edge_labels)
{
  Boundary_description d;
  d.faces = surface_faces(tets, tet_labels);
  d.marked_edges = edges;
  d.edge_label = edge_labels;
  if(triangles.empty()) return d;
  const long long unlabelled = LLONG_MIN;
  std::vector<std::pair<std::array<std::uint32_t, 3>, long long>> given(triangles.size());
  for(std::size_t i = 0; i < triangles.size(); ++i)
  {
    given[i] = {triangles[i], triangle_labels[i]};
    std::sort(given[i].first.begin(), given[i].first.end());
  }
  std::sort(given.begin(), given.end());
  std::vector<char> matched(given.size(), 0);
  d.face_label.assign(d.faces.size(), unlabelled);
  for(std::size_t f = 0; f < d.faces.size(); ++f)
  {
    std::array<std::uint32_t, 3> key = d.faces[f];
    std::sort(key.begin(), key.end());
    auto it = std::lower_bound(given.begin(), given.end(), std::make_pair(key, LLONG_MIN));
    if(it != given.end() && it->first == key)
    {
      d.face_label[f] = it->second;
      matched[std::size_t(it - given.begin())] = 1;
    }
  }
  // A given triangle inside the mesh is an internal surface if it is a face
  // of a tetrahedron; one that is not is ignored.
  struct Face
  {
    std::array<std::uint32_t, 3> sorted;
  };
  const auto by_vertices = [](const Face& a, const Face& b) { return a.sorted < b.sorted; };
  std::vector<Face> tet_faces;
  for(std::size_t i = 0; i < given.size(); ++i)
  {
    if(matched[i] || (i > 0 && given[i].first == given[i - 1].first)) continue;
    if(tet_faces.empty())
    {
      const auto begin = std::begin(tets);
      tet_faces = faces_in_order<Face>(
        std::size_t(std::distance(std::begin(tets), std::end(tets))),
        [&](std::size_t t, Face* f) {
          const auto& c = *(begin + std::ptrdiff_t(t));
          for(int k = 0; k < 4; ++k)
          {
            int m = 0;
            for(int j = 0; j < 4; ++j)
              if(j != k) f[k].sorted[m++] = std::uint32_t(c[j]);
            std::sort(f[k].sorted.begin(), f[k].sorted.end());
          }
        },
        by_vertices);
    }
    if(!std::binary_search(tet_faces.begin(), tet_faces.end(), Face{given[i].first}, by_vertices)) continue;
    d.faces.push_back(given[i].first);
    d.face_label.push_back(given[i].second);
  }
  return d;
}

/// The sorted indices of the first `count` tetrahedra with two or more faces
/// among `faces`: caps, whose shape the surface sets.
template <class Elements>
std::vector<std::uint32_t> cap_elements(const Elements& tets, std::size_t count,
                                        const std::vector<std::array<std::uint32_t, 3>>& faces)
{
  std::vector<std::array<std::uint32_t, 3>> keys(faces);
  for(auto& f : keys) std::sort(f.begin(), f.end());
  std::sort(keys.begin(), keys.end());
  std::vector<char> is_cap(count, 0);
  parallel_for_each_index(count, [&](std::size_t t) {
    int on_surface = 0;
    for(int k = 0; k < 4; ++k)
    {
      std::array<std::uint32_t, 3> f;
      int m = 0;
      for(int j = 0; j < 4; ++j)
        if(j != k) f[m++] = std::uint32_t(tets[t][j]);
      std::sort(f.begin(), f.end());
      on_surface += std::binary_search(keys.begin(), keys.end(), f);
    }
    is_cap[t] = on_surface >= 2;
  });
  std::vector<std::uint32_t> caps;
  for(std::size_t t = 0; t < count; ++t)
    if(is_cap[t]) caps.push_back(std::uint32_t(t));
  return caps;
}

/// Where the volume budget of a sliding boundary is best spent: weight 1 for
/// the vertices of the tetrahedra within 5 degrees of the mesh's smallest or
/// largest dihedral angle, 0.2 for those of other tetrahedra with an angle
/// below 20 or above 160 degrees, 0.01 for the rest. (With 1 for every bad
/// tetrahedron and 0.05 for the rest, the many bad ones of the first
/// iterations spent the budget and the worst few, which set the mesh's
/// extremes, had little left; doc/design.md, benchmark/RESULTS.md.)
template <class Elements>
std::vector<float> volume_budget_weights(const std::vector<Vec3>& points, const Elements& tets, std::size_t count)
{
  const double pi = 3.14159265358979323846, near_worst = 5, low = 20, high = 160;
  const float worst_weight = 1.0f, bad_weight = 0.2f, other_weight = 0.01f;
  std::vector<double> cos_min(count), cos_max(count);
  parallel_for_each_index(count, [&](std::size_t t) {
    const Vec3 p[4] = {points[tets[t][0]], points[tets[t][1]], points[tets[t][2]], points[tets[t][3]]};
    Tetrahedron_element::angle_cosine_extremes(p, cos_min[t], cos_max[t]);
  });
  double worst_cos_min = -1, worst_cos_max = 1;
  for(std::size_t t = 0; t < count; ++t)
  {
    worst_cos_min = (std::max)(worst_cos_min, cos_min[t]);
    worst_cos_max = (std::min)(worst_cos_max, cos_max[t]);
  }
  const auto degrees = [pi](double c) { return std::acos((std::max)(-1.0, (std::min)(1.0, c))) * 180 / pi; };
  const auto cosine = [pi](double a) { return std::cos(a * pi / 180); };
  const double near_min = cosine(degrees(worst_cos_min) + near_worst);
  const double near_max = cosine(degrees(worst_cos_max) - near_worst);
  const double bad_min = cosine(low), bad_max = cosine(high);
  std::vector<float> weight(points.size(), other_weight);
  for(std::size_t t = 0; t < count; ++t)
  {
    float w = other_weight;
    if(cos_min[t] >= near_min || cos_max[t] <= near_max) w = worst_weight;
    else if(cos_min[t] > bad_min || cos_max[t] < bad_max) w = bad_weight;
    for(int k = 0; k < 4; ++k) weight[tets[t][k]] = (std::max)(weight[tets[t][k]], w);
  }
  return weight;
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
