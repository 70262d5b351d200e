// SPDX-License-Identifier: GPL-3.0-or-later
// Which boundary caps to take out of a tetrahedral mesh. A cap has two faces
// abc and abd on the boundary; with its four vertices held on the input
// surface, its angle at ab is 180 degrees minus the surface's bend across ab,
// which no vertex move can open where the surface is nearly flat (the worst
// elements of sliding runs on raw Mesh_3 meshes: doc/design.md). Taking the
// cap out replaces abc, abd by acd, bcd on the boundary: every vertex stays
// where it is, on the input surface, and the domain loses the cap's (small)
// volume. optimize_removing_caps runs the optimizer around the removals.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_BOUNDARY_CAPS_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_BOUNDARY_CAPS_H

#include <CGAL/Variational_mesh_optimization/internal/boundary_geometry.h>
#include <CGAL/Variational_mesh_optimization/internal/compact_mesh.h>
#include <CGAL/Variational_mesh_optimization/internal/optimizer_kernel.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedral_boundary.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedron_element.h>
#include <CGAL/Variational_mesh_optimization/internal/vec3.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <utility>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

/// Interior dihedral angle (degrees) of tetrahedron (a, b, c, d) at edge ab.
inline double dihedral_angle_at(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d)
{
  const Vec3 e = b - a;
  const Vec3 n1 = cross(e, c - a), n2 = cross(e, d - a);
  const double l = std::sqrt(squared_length(n1) * squared_length(n2));
  if(!(l > 0)) return 180;
  const double cosine = (std::max)(-1.0, (std::min)(1.0, dot(n1, n2) / l));
  return std::acos(cosine) * 180 / 3.14159265358979323846;
}

struct Cap_removal
{
  std::uint32_t element;             // index into the elements
  std::array<std::uint32_t, 2> edge; // ab, the edge of its two boundary faces
  std::array<std::uint32_t, 2> far;  // c, d
  double angle;                      // degrees, at ab
};

/// Updates the boundary `faces` (and their `labels`; empty: none) for the
/// removal of the positively oriented tetrahedra `elements[removed[i]]`, in
/// that order: the faces of each that are on the boundary leave it, and its
/// other faces join it, with the label of the first face that left and
/// oriented like it (out of the domain if it was). A tetrahedron with no face
/// among `faces` changes nothing (a mesh given without its boundary faces).
template <class Elements>
void boundary_without_caps(const Elements& elements, const std::vector<std::size_t>& removed,
                           std::vector<std::array<std::uint32_t, 3>>& faces, std::vector<long long>& labels)
{
  using Key = std::array<std::uint32_t, 3>;
  auto key = [](const std::array<std::uint32_t, 3>& f) {
    Key k = f;
    std::sort(k.begin(), k.end());
    return k;
  };
  auto same_cycle = [](const std::array<std::uint32_t, 3>& x, const std::array<std::uint32_t, 3>& y) {
    return (x[0] == y[0] && x[1] == y[1]) || (x[1] == y[0] && x[2] == y[1]) || (x[2] == y[0] && x[0] == y[1]);
  };
  std::map<Key, std::size_t> index;
  for(std::size_t f = 0; f < faces.size(); ++f) index[key(faces[f])] = f;
  std::vector<char> dropped(faces.size(), 0);
  for(std::size_t t : removed)
  {
    std::array<std::uint32_t, 4> c;
    for(int i = 0; i < 4; ++i) c[i] = std::uint32_t(elements[t][i]);
    // The face opposite c[k], ordered so that its normal points to c[k]
    // (the tetrahedron is positively oriented).
    static const int order[4][3] = {{1, 3, 2}, {0, 2, 3}, {0, 3, 1}, {0, 1, 2}};
    std::array<std::uint32_t, 3> face[4];
    for(int k = 0; k < 4; ++k) face[k] = {c[order[k][0]], c[order[k][1]], c[order[k][2]]};
    int first = -1;
    bool present[4];
    for(int k = 0; k < 4; ++k)
    {
      const auto it = index.find(key(face[k]));
      present[k] = it != index.end() && !dropped[it->second];
      if(present[k] && first < 0) first = k;
    }
    if(first < 0) continue;
    const std::size_t old = index[key(face[first])];
    // Inward: the old face's normal pointed into the tetrahedron taken.
    const bool inward = same_cycle(faces[old], face[first]);
    const long long label = labels.empty() ? 0 : labels[old];
    for(int k = 0; k < 4; ++k)
      if(present[k]) dropped[index[key(face[k])]] = 1;
      else
      {
        std::array<std::uint32_t, 3> f = face[k]; // into the tetrahedron taken: out of what is left
        if(inward) std::swap(f[1], f[2]);
        index[key(f)] = faces.size();
        faces.push_back(f);
        dropped.push_back(0);
        if(!labels.empty()) labels.push_back(label);
      }
  }
  std::size_t m = 0;
  for(std::size_t f = 0; f < faces.size(); ++f)
    if(!dropped[f])
    {
      faces[m] = faces[f];
      if(!labels.empty()) labels[m] = labels[f];
      ++m;
    }
  faces.resize(m);
  if(!labels.empty()) labels.resize(m);
}

/// Picks, greedily from the flattest, the caps among the first
/// `energy_count` `elements` whose angle at the edge of their two boundary
/// faces is at least `min_angle` degrees, and takes each out if that keeps
/// the boundary a manifold surface with its patches and curves: both faces
/// are outer boundary (of no other energy element) in one patch, ab is not a
/// marked feature edge, cd is no boundary edge yet, acd and bcd are not
/// boundary faces, each of a, b, c, d keeps another element, and the angle
/// at cd is at least `min_far_angle` (the new boundary bends there by 180
/// degrees less it; a flat cap with a over the middle of bcd has ~0 there,
/// and taking it would fold the boundary onto itself). A cap of
/// subdomain `element_subdomain[t]` (empty: all 0) is taken only while the
/// volume taken from it stays within `room[s]`. Caps that the removals
/// create are considered too. `faces` and `labels` (the boundary faces and
/// interfaces, and their patch labels; empty labels: one patch) are updated.
template <class Elements>
std::vector<Cap_removal> removable_caps(const std::vector<Vec3>& points, const Elements& elements,
                                        std::size_t energy_count, std::vector<std::array<std::uint32_t, 3>>& faces,
                                        std::vector<long long>& labels,
                                        const std::vector<std::array<std::uint32_t, 2>>& marked_edges,
                                        const std::vector<std::uint32_t>& element_subdomain, std::vector<double> room,
                                        double min_angle, double min_far_angle)
{
  using Key = std::array<std::uint32_t, 3>;
  using Edge = std::pair<std::uint32_t, std::uint32_t>;
  auto key = [](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    Key k{a, b, c};
    std::sort(k.begin(), k.end());
    return k;
  };
  auto edge = [](std::uint32_t a, std::uint32_t b) { return a < b ? Edge(a, b) : Edge(b, a); };
  std::map<Key, long long> boundary; // face -> label
  std::map<Edge, int> boundary_edges; // edge -> number of boundary faces on it
  for(std::size_t f = 0; f < faces.size(); ++f)
  {
    boundary[key(faces[f][0], faces[f][1], faces[f][2])] = labels.empty() ? 0 : labels[f];
    for(int i = 0; i < 3; ++i) ++boundary_edges[edge(faces[f][i], faces[f][(i + 1) % 3])];
  }
  std::vector<Edge> marked;
  for(const auto& e : marked_edges) marked.push_back(edge(e[0], e[1]));
  std::sort(marked.begin(), marked.end());

  // Energy elements per vertex, and by face for the faces with three
  // boundary vertices (the only ones that are or become boundary faces), of
  // those not taken out.
  std::vector<char> on_boundary(points.size(), 0);
  for(const auto& f : faces)
    for(std::uint32_t v : f) on_boundary[v] = 1;
  std::vector<std::pair<Key, std::uint32_t>> by_face;
  std::vector<std::uint32_t> uses(points.size(), 0);
  std::vector<std::uint32_t> on_surface; // energy elements with four boundary vertices
  for(std::size_t t = 0; t < energy_count; ++t)
  {
    const auto& c = elements[t];
    int n = 0;
    for(int k = 0; k < 4; ++k)
    {
      ++uses[c[k]];
      n += on_boundary[c[k]];
    }
    if(n == 4) on_surface.push_back(std::uint32_t(t));
    if(n >= 3)
      for(int k = 0; k < 4; ++k)
        if(on_boundary[c[(k + 1) % 4]] && on_boundary[c[(k + 2) % 4]] && on_boundary[c[(k + 3) % 4]])
          by_face.push_back({key(c[(k + 1) % 4], c[(k + 2) % 4], c[(k + 3) % 4]), std::uint32_t(t)});
  }
  std::sort(by_face.begin(), by_face.end());
  std::vector<char> taken(energy_count, 0);
  auto energy_elements_on = [&](const Key& k) {
    auto range = std::equal_range(by_face.begin(), by_face.end(), std::make_pair(k, std::uint32_t(0)),
                                  [](const auto& x, const auto& y) { return x.first < y.first; });
    int n = 0;
    for(auto it = range.first; it != range.second; ++it) n += !taken[it->second];
    return n;
  };
  auto is_outer = [&](const Key& k) { return boundary.count(k) && energy_elements_on(k) == 1; };

  std::vector<Cap_removal> removals;
  for(bool more = true; more;)
  {
    more = false;
    std::vector<Cap_removal> candidates;
    for(std::uint32_t t : on_surface)
    {
      if(taken[t]) continue;
      const auto& c = elements[t];
      int outer[4], n = 0;
      for(int k = 0; k < 4 && n <= 2; ++k)
        if(is_outer(key(c[(k + 1) % 4], c[(k + 2) % 4], c[(k + 3) % 4]))) outer[n++] = k;
      if(n != 2) continue;
      // The faces opposite c and d are on the boundary: ab is their edge.
      const std::uint32_t cv = c[outer[0]], dv = c[outer[1]];
      std::uint32_t ab[2], m = 0;
      for(int k = 0; k < 4; ++k)
        if(k != outer[0] && k != outer[1]) ab[m++] = c[k];
      const double angle = dihedral_angle_at(points[ab[0]], points[ab[1]], points[cv], points[dv]);
      if(angle >= min_angle) candidates.push_back({std::uint32_t(t), {ab[0], ab[1]}, {cv, dv}, angle});
    }
    std::sort(candidates.begin(), candidates.end(),
              [](const Cap_removal& x, const Cap_removal& y) { return x.angle > y.angle; });
    for(Cap_removal r : candidates)
    {
      const std::uint32_t a = r.edge[0], b = r.edge[1], c = r.far[0], d = r.far[1];
      const Key abc = key(a, b, c), abd = key(a, b, d), acd = key(a, c, d), bcd = key(b, c, d);
      if(!is_outer(abc) || !is_outer(abd)) continue; // changed by an earlier removal
      if(boundary[abc] != boundary[abd]) continue;
      if(std::binary_search(marked.begin(), marked.end(), edge(a, b))) continue;
      const auto cd = boundary_edges.find(edge(c, d));
      if(cd != boundary_edges.end() && cd->second > 0) continue;
      if(boundary.count(acd) || boundary.count(bcd)) continue;
      if(uses[a] < 2 || uses[b] < 2 || uses[c] < 2 || uses[d] < 2) continue;
      if(dihedral_angle_at(points[c], points[d], points[a], points[b]) < min_far_angle) continue;
      const Vec3 p[4] = {points[elements[r.element][0]], points[elements[r.element][1]], points[elements[r.element][2]],
                         points[elements[r.element][3]]};
      const double volume = std::abs(dot(p[1] - p[0], cross(p[2] - p[0], p[3] - p[0]))) / 6;
      const std::uint32_t s = element_subdomain.empty() ? 0 : element_subdomain[r.element];
      if(s >= room.size() || volume > room[s]) continue;
      room[s] -= volume;
      const long long label = boundary[abc];
      boundary.erase(abc);
      boundary.erase(abd);
      boundary[acd] = label;
      boundary[bcd] = label;
      boundary_edges[edge(a, b)] -= 2;
      boundary_edges[edge(c, d)] += 2;
      taken[r.element] = 1;
      for(std::uint32_t v : elements[r.element]) --uses[v];
      removals.push_back(r);
      more = true;
    }
  }
  std::vector<std::size_t> order;
  for(const Cap_removal& r : removals) order.push_back(r.element);
  boundary_without_caps(elements, order, faces, labels);
  return removals;
}

// The run with remove_boundary_caps: takes the flat boundary caps out of the
// energy (they stay as elements without energy, which the kernel keeps
// positively oriented, so the mesh is valid with or without them), then runs.
// Runs flatten other caps: after each run it takes caps again and, if it took
// any, runs again, three runs at most; the caps the third run leaves flat are
// taken without another. The boundary geometry, its classes and its input surfaces stay. The indices
// of the caps taken, as the caller numbered the elements, go to
// result.removed_caps.
inline Optimization_result optimize_removing_caps(Compact_mesh<4>& mesh, const std::vector<long long>& labels,
                                                  bool has_labels, std::vector<std::array<std::uint32_t, 3>>& faces,
                                                  const Boundary_description& boundary, Boundary_geometry& geometry,
                                                  Boundary_motion& sliding, double min_angle,
                                                  const Kernel_options& options)
{
  Optimization_result result;
  // The caller's index of each energy element (the compact mesh reordered them).
  std::size_t count = mesh.number_of_energy_elements;
  std::vector<std::uint32_t> caller_index(mesh.element_origin.begin(),
                                          mesh.element_origin.begin() + std::ptrdiff_t(count));
  // Subdomains numbered as subdomain_boundary_faces numbers them.
  std::vector<long long> names(labels);
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  std::vector<long long> face_labels = boundary.face_label;

  constexpr int runs = 3;
  for(int round = 0; round <= runs; ++round)
  {
    std::vector<std::uint32_t> subdomain;
    std::vector<long long> element_label;
    if(has_labels)
      for(std::size_t e = 0; e < count; ++e)
      {
        element_label.push_back(labels[caller_index[e]]);
        subdomain.push_back(std::uint32_t(std::lower_bound(names.begin(), names.end(), element_label.back()) - names.begin()));
      }
    // Half the volume each subdomain may still lose can go to the caps; the
    // rest stays for the moves that follow.
    std::vector<double> room = geometry.volume_room();
    if(room.empty()) room.assign(names.empty() ? 1 : names.size(), std::numeric_limits<double>::infinity());
    for(double& r : room) r *= 0.5;
    const std::vector<Cap_removal> removals = removable_caps(mesh.points, mesh.elements, count, faces, face_labels,
                                                             boundary.marked_edges, subdomain, room, min_angle,
                                                             180 - boundary.feature_angle);
    if(removals.empty() && round > 0) return result;

    if(!removals.empty())
    {
      // Energy elements first, then the caps taken, then the other elements
      // without energy.
      std::vector<char> taken(count, 0);
      for(const Cap_removal& r : removals)
      {
        taken[r.element] = 1;
        result.removed_caps.push_back(caller_index[r.element]);
      }
      std::vector<std::array<std::uint32_t, 4>> reordered;
      reordered.reserve(mesh.elements.size());
      std::vector<long long> reordered_labels;
      std::vector<std::uint32_t> reordered_index;
      for(std::size_t e = 0; e < count; ++e)
        if(!taken[e])
        {
          reordered.push_back(mesh.elements[e]);
          reordered_index.push_back(caller_index[e]);
          if(has_labels) reordered_labels.push_back(element_label[e]);
        }
      const std::size_t energy = reordered.size();
      for(const Cap_removal& r : removals) reordered.push_back(mesh.elements[r.element]);
      reordered.insert(reordered.end(), mesh.elements.begin() + std::ptrdiff_t(count), mesh.elements.end());
      mesh.elements.swap(reordered);
      mesh.number_of_energy_elements = count = energy;
      caller_index.swap(reordered_index);

      std::vector<std::array<std::uint32_t, 3>> volume_faces;
      std::vector<std::uint32_t> volume_subdomain;
      subdomain_boundary_faces(mesh.elements, energy, has_labels ? &reordered_labels : nullptr, volume_faces,
                               volume_subdomain);
      geometry.replace_volume_faces(volume_faces, volume_subdomain,
                                    volume_budget_weights(mesh.points, mesh.elements, energy));
    }
    // After the time limit, caps are taken but no run starts.
    if(round == runs || (round > 0 && result.code == TIME_LIMIT_REACHED)) return result;
    if(!removals.empty())
    {
      sliding.caps = cap_elements(mesh.elements, count, faces);
      sliding.flat_caps = geometry.caps_kept_flat(mesh.elements, sliding.caps);
    }
    Optimizer_kernel<Tetrahedron_element> kernel(mesh.points, mesh.elements, count, mesh.motion, &sliding);
    Optimization_result next = kernel.run(options);
    if(round == 0)
    {
      next.removed_caps = result.removed_caps;
      result = next;
      if(result.code == BOUND_REACHED) return result;
      continue;
    }
    const int offset = result.history.empty() ? 0 : result.history.back().iteration;
    for(std::size_t i = 1; i < next.history.size(); ++i)
    {
      next.history[i].iteration += offset;
      result.history.push_back(next.history[i]);
    }
    result.code = next.code;
    result.working_memory_bytes = (std::max)(result.working_memory_bytes, next.working_memory_bytes);
    if(next.code == BOUND_REACHED) return result;
  }
  return result;
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
