// The boundary surface of a tetrahedral mesh held in arrays, for sliding its
// vertices: boundary faces (faces of one tetrahedron, oriented outwards),
// feature edges (dihedral angle between adjacent boundary faces above a
// threshold, or non-manifold), patches (faces connected across non-feature
// edges), the class of each boundary vertex, its normal, and the projection
// back onto the input boundary of its patch (one CGAL AABB tree per patch,
// built on the input positions).
//
// In this version vertices on a feature curve or a corner, and vertices on
// several patches, stay in place; every other boundary vertex slides on its
// patch.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_TETRAHEDRAL_BOUNDARY_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_TETRAHEDRAL_BOUNDARY_H

#include <CGAL/Variational_mesh_optimization/internal/optimizer_kernel.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedron_element.h>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

/// Outward boundary faces of positively oriented tetrahedra.
template <class TetRange>
std::vector<std::array<std::uint32_t, 3>> boundary_faces(const TetRange& tets)
{
  struct Face
  {
    std::array<std::uint32_t, 3> sorted, oriented;
  };
  std::vector<Face> faces;
  faces.reserve(4 * tets.size());
  for(const auto& t : tets)
    for(int k = 0; k < 4; ++k)
    {
      const int* p = Tetrahedron_element::relabel(k);
      // (x_p1, x_p2, x_p3) seen from x_p0 is clockwise: outward for the cell.
      Face f;
      f.oriented = {std::uint32_t(t[p[1]]), std::uint32_t(t[p[2]]), std::uint32_t(t[p[3]])};
      f.sorted = f.oriented;
      std::sort(f.sorted.begin(), f.sorted.end());
      faces.push_back(f);
    }
  std::sort(faces.begin(), faces.end(), [](const Face& a, const Face& b) { return a.sorted < b.sorted; });
  std::vector<std::array<std::uint32_t, 3>> result;
  for(std::size_t i = 0; i < faces.size();)
  {
    std::size_t j = i + 1;
    while(j < faces.size() && faces[j].sorted == faces[i].sorted) ++j;
    if(j - i == 1) result.push_back(faces[i].oriented);
    i = j;
  }
  return result;
}

// Boundary faces split into patches, with the class of each boundary vertex:
// feature (on an edge between patches, a feature edge or a non-manifold edge)
// or smooth.
struct Boundary_patches
{
  std::vector<std::array<std::uint32_t, 3>> faces;
  std::vector<int> face_patch;
  std::vector<char> on_feature; // per vertex
};

// Patches of the boundary of a tetrahedral mesh: faces connected across
// edges that are not features (the normals of the two faces turn by less
// than the feature angle).
template <class TetRange>
Boundary_patches tetrahedral_boundary_patches(const std::vector<Vec3>& points, const TetRange& tets,
                                              double feature_angle_degrees)
{
  Boundary_patches b;
  b.faces = boundary_faces(tets);
  const std::size_t nf = b.faces.size();
  std::vector<Vec3> normal(nf);
  for(std::size_t f = 0; f < nf; ++f)
    normal[f] = cross(points[b.faces[f][1]] - points[b.faces[f][0]], points[b.faces[f][2]] - points[b.faces[f][0]]);
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::uint32_t>> edge_faces;
  for(std::size_t f = 0; f < nf; ++f)
    for(int i = 0; i < 3; ++i)
    {
      std::uint32_t a = b.faces[f][i], c = b.faces[f][(i + 1) % 3];
      if(a > c) std::swap(a, c);
      edge_faces[{a, c}].push_back(std::uint32_t(f));
    }
  const double cos_threshold = std::cos(feature_angle_degrees * 3.14159265358979323846 / 180.0);
  b.on_feature.assign(points.size(), 0);
  std::vector<std::uint32_t> parent(nf);
  for(std::size_t f = 0; f < nf; ++f) parent[f] = std::uint32_t(f);
  auto find = [&](std::uint32_t f) {
    while(parent[f] != f) f = parent[f] = parent[parent[f]];
    return f;
  };
  for(const auto& [edge, fs] : edge_faces)
  {
    bool feature = fs.size() != 2;
    if(!feature)
    {
      const Vec3 &n0 = normal[fs[0]], &n1 = normal[fs[1]];
      feature = dot(n0, n1) / std::sqrt(squared_length(n0) * squared_length(n1)) < cos_threshold;
    }
    if(feature) b.on_feature[edge.first] = b.on_feature[edge.second] = 1;
    else parent[find(fs[0])] = find(fs[1]);
  }
  std::map<std::uint32_t, int> patch_id;
  b.face_patch.resize(nf);
  for(std::size_t f = 0; f < nf; ++f)
    b.face_patch[f] = patch_id.emplace(find(std::uint32_t(f)), int(patch_id.size())).first->second;
  return b;
}

// The input boundary surface, one AABB tree per patch over the input
// faces, for projecting sliding vertices back and for measuring distances.
class Boundary_surface
{
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Triangles = std::vector<K::Triangle_3>;
  using Primitive = CGAL::AABB_triangle_primitive<K, Triangles::const_iterator>;
  using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

public:
  /// `motion` is updated: a boundary vertex that may move (motion != 0) gets
  /// 2 if it is not on a feature and all its faces are in one patch, else 0.
  Boundary_surface(const std::vector<Vec3>& points, const Boundary_patches& b, std::vector<std::uint8_t>& motion)
  {
    const std::size_t nf = b.faces.size();
    const int patches = nf ? 1 + *std::max_element(b.face_patch.begin(), b.face_patch.end()) : 0;
    triangles_.resize(patches);
    unit_normals_.resize(patches);
    frames_.assign(points.size(), Vec3{0, 0, 0});
    patch_of_vertex_.assign(points.size(), -1);
    std::vector<char> several_patches(points.size(), 0);
    for(std::size_t f = 0; f < nf; ++f)
    {
      const auto& t = b.faces[f];
      const Vec3 normal = cross(points[t[1]] - points[t[0]], points[t[2]] - points[t[0]]);
      auto P = [&](std::uint32_t v) { return K::Point_3(points[v][0], points[v][1], points[v][2]); };
      const int patch = b.face_patch[f];
      triangles_[patch].push_back(K::Triangle_3(P(t[0]), P(t[1]), P(t[2])));
      unit_normals_[patch].push_back((1.0 / std::sqrt(squared_length(normal))) * normal);
      for(std::uint32_t v : t)
      {
        // Faces of one patch may be oriented either way (an interface
        // between subdomains): align each with the first seen.
        frames_[v] += (dot(frames_[v], normal) < 0 ? -1.0 : 1.0) * normal; // area-weighted
        if(patch_of_vertex_[v] >= 0 && patch_of_vertex_[v] != patch) several_patches[v] = 1;
        patch_of_vertex_[v] = patch;
      }
    }
    for(std::size_t v = 0; v < points.size(); ++v)
    {
      if(patch_of_vertex_[v] < 0) continue;
      const double len = std::sqrt(squared_length(frames_[v]));
      if(len > 0) frames_[v] = (1.0 / len) * frames_[v];
      if(motion[v] != 0) motion[v] = (!b.on_feature[v] && !several_patches[v] && len > 0) ? 2 : 0;
    }
    for(std::size_t p = 0; p < triangles_.size(); ++p)
    {
      trees_.emplace_back(std::make_unique<Tree>(triangles_[p].begin(), triangles_[p].end()));
      trees_.back()->accelerate_distance_queries();
      // The first query builds the search structure: do it now, before
      // concurrent use.
      trees_.back()->closest_point(triangles_[p].front().vertex(0));
    }
  }

  std::vector<Vec3> frames() const { return frames_; }

  /// The closest point to `p` on the input boundary of vertex v's patch,
  /// and the unit normal of the input face it lies on.
  Vec3 project(std::uint32_t v, const Vec3& p, Vec3& normal) const
  {
    const int patch = patch_of_vertex_[v];
    const auto hit = trees_[patch]->closest_point_and_primitive(K::Point_3(p[0], p[1], p[2]));
    normal = unit_normals_[patch][std::size_t(hit.second - triangles_[patch].begin())];
    return Vec3{hit.first.x(), hit.first.y(), hit.first.z()};
  }

  /// Largest distance from a boundary vertex to the input boundary of its patch.
  double max_distance_to_input(const std::vector<Vec3>& points) const
  {
    double worst = 0;
    for(std::size_t v = 0; v < points.size(); ++v)
    {
      if(patch_of_vertex_[v] < 0) continue;
      const double d2 = trees_[patch_of_vertex_[v]]->squared_distance(K::Point_3(points[v][0], points[v][1], points[v][2]));
      worst = (std::max)(worst, std::sqrt(d2));
    }
    return worst;
  }

private:
  std::vector<std::array<std::uint32_t, 3>> faces_;
  std::vector<int> patch_of_vertex_;
  std::vector<Vec3> frames_;
  std::vector<Triangles> triangles_;
  std::vector<std::vector<Vec3>> unit_normals_;
  std::vector<std::unique_ptr<Tree>> trees_;
};

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
