// SPDX-License-Identifier: GPL-3.0-or-later
// The input geometry boundary vertices slide on: surface patches and feature
// curves, with the class of each vertex (surface, curve, corner) and its
// projection back onto the input. It sees only triangles (the boundary faces
// of a tetrahedral mesh, interfaces between subdomains, or the faces of a
// surface mesh) and optional marked feature edges, so every front end, for
// every element kind, shares it.
//
// Classification (DESIGN.md section 3):
// - Feature edges: marked edges, edges with other than two incident faces,
//   edges between faces of different labels, and (when detection is on) edges
//   whose two faces' normals turn by more than the feature angle.
// - Patches: faces connected across edges that are not features.
// - A vertex on no feature edge is a surface vertex, unless its faces lie in
//   several patches or their normal tensor (sum over the faces of
//   area * n n^T, paper ref. [18]) has lambda2 > tan^2(feature_angle / 2) *
//   lambda1: the normals spread as much as across a feature edge (a cone
//   tip); such a vertex is a corner. Its normal is the tensor's first
//   eigenvector.
// - A vertex on exactly two feature edges of the same label is a curve vertex,
//   unless the curve turns there by more than `curve_corner_angle` (30
//   degrees) or the tensor has lambda3 > tan^2(feature_angle / 2) * lambda1;
//   its tangent joins its two curve neighbours.
// - Every other vertex on a feature edge, and every marked corner, is a corner,
//   except one whose feature edges the angle alone found and whose faces lie
//   in one patch: with a cone-tip tolerance and `slide_detected_corners` it
//   slides like a cone tip.
// Curves are the feature edges joined at curve vertices; corners end them.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_BOUNDARY_GEOMETRY_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_BOUNDARY_GEOMETRY_H

#include <CGAL/Variational_mesh_optimization/internal/aabb_trees.h>
#include <CGAL/Variational_mesh_optimization/internal/parallel.h>
#include <CGAL/Variational_mesh_optimization/internal/vec3.h>
#include <CGAL/Variational_mesh_optimization/internal/volume_budget.h>

#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <tuple>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

/// Eigenvalues of a symmetric 3x3 matrix in decreasing order, with unit
/// eigenvectors (cyclic Jacobi rotations; exact enough for classification).
inline void symmetric_eigen(const Sym3& s, double value[3], Vec3 vector[3])
{
  double a[3][3] = {{s[0], s[3], s[4]}, {s[3], s[1], s[5]}, {s[4], s[5], s[2]}};
  double v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for(int sweep = 0; sweep < 32; ++sweep)
  {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    const double diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
    if(off <= 1e-30 * diag || off == 0) break;
    for(int p = 0; p < 2; ++p)
      for(int q = p + 1; q < 3; ++q)
      {
        if(a[p][q] == 0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), sn = t * c;
        for(int k = 0; k < 3; ++k) // columns p, q of a
        {
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - sn * akq;
          a[k][q] = sn * akp + c * akq;
        }
        for(int k = 0; k < 3; ++k) // rows p, q
        {
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - sn * aqk;
          a[q][k] = sn * apk + c * aqk;
        }
        for(int k = 0; k < 3; ++k)
        {
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - sn * vkq;
          v[k][q] = sn * vkp + c * vkq;
        }
      }
  }
  int order[3] = {0, 1, 2};
  std::sort(order, order + 3, [&](int i, int j) { return a[i][i] > a[j][j]; });
  for(int i = 0; i < 3; ++i)
  {
    value[i] = a[order[i]][order[i]];
    vector[i] = Vec3{v[0][order[i]], v[1][order[i]], v[2][order[i]]};
  }
}

/// The smallest dihedral angle of the tetrahedron p, in radians (from the
/// sine and cosine of each angle, exact enough near 0 where acos is not).
inline double smallest_dihedral_angle(const Vec3 p[4])
{
  double smallest = 4;
  for(int i = 0; i < 4; ++i)
    for(int j = i + 1; j < 4; ++j)
    {
      int k = 0;
      while(k == i || k == j) ++k;
      const int l = 6 - i - j - k;
      const Vec3 e = p[j] - p[i];
      const Vec3 n1 = cross(e, p[k] - p[i]), n2 = cross(e, p[l] - p[i]);
      smallest = (std::min)(smallest, std::atan2(std::sqrt(squared_length(cross(n1, n2))), dot(n1, n2)));
    }
  return smallest;
}

/// One use of an edge (a, b), a < b, by a face.
struct Edge_use
{
  std::uint32_t a, b, face;
};

/// Every edge use of the triangles `faces` (vertices below `n`), ordered by
/// (a, b, face): a counting sort on a, then each vertex's few uses by b (a
/// stable sort keeps the faces in order). Linear, where a sort of all uses
/// cost surfaces a quarter of their setup.
inline std::vector<Edge_use> sorted_edge_uses(std::size_t n, const std::vector<std::array<std::uint32_t, 3>>& faces)
{
  std::vector<std::uint32_t> start(n + 1, 0);
  for(const auto& t : faces)
    for(int i = 0; i < 3; ++i) ++start[(std::min)(t[i], t[(i + 1) % 3]) + 1];
  for(std::size_t v = 0; v < n; ++v) start[v + 1] += start[v];
  std::vector<Edge_use> uses(start[n]);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for(std::size_t f = 0; f < faces.size(); ++f)
    for(int i = 0; i < 3; ++i)
    {
      const std::uint32_t a = faces[f][i], b = faces[f][(i + 1) % 3];
      const std::uint32_t lo = (std::min)(a, b);
      uses[fill[lo]++] = Edge_use{lo, (std::max)(a, b), std::uint32_t(f)};
    }
  auto by_b = [](const Edge_use& x, const Edge_use& y) { return x.b < y.b; };
  for(std::size_t v = 0; v < n; ++v)
  {
    Edge_use* first = uses.data() + start[v];
    Edge_use* last = uses.data() + start[v + 1];
    if(last - first > 32)
    {
      std::stable_sort(first, last, by_b);
      continue;
    }
    for(Edge_use* i = first + 1; i < last; ++i) // insertion sort: stable, no buffer
      for(Edge_use* j = i; j > first && by_b(*j, *(j - 1)); --j) std::swap(*j, *(j - 1));
  }
  return uses;
}

/// What a front end knows about the boundary of its mesh.
struct Boundary_description
{
  std::vector<std::array<std::uint32_t, 3>> faces;  // boundary faces and interfaces
  std::vector<long long> face_label;                // patch label per face (empty: one label)
  std::vector<std::array<std::uint32_t, 2>> marked_edges; // feature edges known beforehand
  std::vector<long long> edge_label;                // curve label per marked edge (empty: one label)
  std::vector<char> corner;                         // per vertex, marked corners (empty: none)
  double feature_angle = 60;                        // degrees
  bool detect_feature_edges = true;                 // sharp edges are features too
  // A surface vertex may leave the input surface by this distance (0: it
  // stays on it); it then moves freely in 3D and is pulled back within it.
  double surface_tolerance = 0;
  bool project = true; // false: vertices move in their frames, never pulled back
  // Each subdomain's volume may change by volume_tolerance times itself
  // (infinity: no bound); see Volume_budget. Its boundary: volume_faces,
  // each oriented out of subdomain volume_face_subdomain[f] (numbered from
  // 0; an interface appears once per side). Empty: `faces`, oriented
  // outwards, bound one subdomain.
  double volume_tolerance = std::numeric_limits<double>::infinity();
  std::vector<std::array<std::uint32_t, 3>> volume_faces;
  std::vector<std::uint32_t> volume_face_subdomain;
  std::vector<float> budget_weight; // per vertex, scales its first share (empty: 1)
  // A surface or curve vertex may not move where its star (the faces around
  // it) would be farther from the input near it than this fraction of the
  // mean edge length of the input: what bounds the Hausdorff distance
  // between the result and the input where the surface bends (infinity: no
  // bound).
  double deviation_tolerance = std::numeric_limits<double>::infinity();
  // A vertex on no feature edge whose normals spread like a cone tip (or
  // like a sharp edge the mesh does not follow: a smooth-domain Mesh_3 mesh
  // of a sharp object) is a corner, unless this is finite: it then slides
  // like a surface vertex, its star kept within this fraction of the mean
  // edge length of the input (the deviation bound above, for it alone;
  // the smaller of the two when both are set), which keeps it from cutting
  // the tip.
  double cone_tip_tolerance = std::numeric_limits<double>::infinity();
  // With a finite cone_tip_tolerance, a vertex that only the feature angle
  // makes a corner (the end, turn or branch of detected sharp edges, its
  // faces in one patch) slides like a cone tip too. Tetrahedral front ends
  // set it; on surfaces, where the distance to the input is what counts,
  // such corners stay.
  bool slide_detected_corners = false;
  // Project surface vertices by a local walk from the face each was last
  // projected onto (fast), rather than by a search of the patch's tree (the
  // globally closest point). Both keep vertices on the input; the walk
  // follows a vertex's own sheet of the surface.
  bool local_projection = true;
};

class Boundary_geometry
{
  // The search trees only find closest points (constructions, inexact in
  // any kernel): plain doubles spare their box tests the filtered exact
  // predicates, which were a third of a sliding tetrahedral run.
  using K = CGAL::Simple_cartesian<double>;
  using Triangles = std::vector<K::Triangle_3>;
  using Segments = std::vector<K::Segment_3>;
  using Triangle_tree = Triangle_tree_of<K, Triangles::const_iterator>;
  using Segment_tree = Segment_tree_of<K, Segments::const_iterator>;

public:
  enum Vertex_class : std::uint8_t { INTERIOR = 0, SURFACE, CURVE, CORNER };
  static constexpr double curve_corner_angle = 30.0; // degrees
  // A cap is kept flat (caps_kept_flat) where the input around it is a plane
  // within this angle: the flat caps of CAD meshes' planar faces are, those of
  // curved patches (holes, fillets: several degrees per face) are not.
  static constexpr double flat_cap_angle = 0.5; // degrees
  // ... and where the cap is flat to within this smallest dihedral angle
  // (pinion_small with features: 57 caps at 1e-5 to 3e-4 degrees).
  static constexpr double flat_cap_smallest_angle = 1e-3; // degrees

  /// `motion` is updated: a movable vertex of the boundary (motion != 0) gets
  /// 2 on a surface (3 with a surface tolerance), 1 on a curve, 0 at a
  /// corner. `points` must be the array the kernel moves: the volume bound
  /// reads the current positions from it.
  Boundary_geometry(const std::vector<Vec3>& points, const Boundary_description& d, std::vector<std::uint8_t>& motion)
    : current_(&points), tolerance_(d.surface_tolerance), project_(d.project)
  {
    const bool bound_volume = d.volume_tolerance < std::numeric_limits<double>::infinity();
    const bool slide_cone_tips = d.cone_tip_tolerance < std::numeric_limits<double>::infinity();
    const bool bound_deviation = d.deviation_tolerance < std::numeric_limits<double>::infinity() || slide_cone_tips;
    const std::size_t n = points.size(), nf = d.faces.size();
    class_.assign(n, INTERIOR);
    home_.assign(n, -1);
    frames_.assign(n, Vec3{0, 0, 0});
    auto face_label = [&](std::size_t f) { return d.face_label.empty() ? 0LL : d.face_label[f]; };
    const double pi = 3.14159265358979323846;
    const double cos_feature = std::cos(d.feature_angle * pi / 180);
    const double half = d.feature_angle * pi / 360;
    const double spread_bound = d.feature_angle >= 180 ? 1e300 : std::tan(half) * std::tan(half);

    std::vector<Vec3> area(nf); // twice the area, along the normal
    for(std::size_t f = 0; f < nf; ++f)
    {
      const auto& t = d.faces[f];
      area[f] = cross(points[t[1]] - points[t[0]], points[t[2]] - points[t[0]]);
    }

    // Feature edges and patches.
    const std::vector<Edge_use> uses = sorted_edge_uses(n, d.faces);
    std::vector<std::uint32_t> parent(nf);
    for(std::size_t f = 0; f < nf; ++f) parent[f] = std::uint32_t(f);
    const long long detected = LLONG_MIN;
    // (a, b, label, found by the feature angle alone)
    std::vector<std::tuple<std::uint32_t, std::uint32_t, long long, bool>> features;
    for(std::size_t i = 0; i < uses.size();)
    {
      std::size_t j = i + 1;
      while(j < uses.size() && uses[j].a == uses[i].a && uses[j].b == uses[i].b) ++j;
      bool feature = j - i != 2, by_angle = false;
      if(!feature)
      {
        const std::uint32_t f0 = uses[i].face, f1 = uses[i + 1].face;
        feature = face_label(f0) != face_label(f1);
        // Consistently oriented neighbours traverse their edge in opposite
        // directions; faces of an interface may be oriented either way, so
        // flip one normal where they do not.
        if(!feature && d.detect_feature_edges)
        {
          double c = dot(area[f0], area[f1]) / std::sqrt(squared_length(area[f0]) * squared_length(area[f1]));
          if(same_direction(d.faces[f0], d.faces[f1], uses[i].a, uses[i].b)) c = -c;
          feature = by_angle = !(c >= cos_feature);
        }
        if(!feature) parent[find(parent, f0)] = find(parent, f1);
      }
      if(feature) features.emplace_back(uses[i].a, uses[i].b, detected, by_angle);
      i = j;
    }
    for(std::size_t e = 0; e < d.marked_edges.size(); ++e)
    {
      std::uint32_t a = d.marked_edges[e][0], b = d.marked_edges[e][1];
      if(a > b) std::swap(a, b);
      features.emplace_back(a, b, d.edge_label.empty() ? 0LL : d.edge_label[e], false);
    }
    // One entry per edge; a marked label wins over a detected one.
    std::sort(features.begin(), features.end(), [](const auto& x, const auto& y) {
      return std::tie(std::get<0>(x), std::get<1>(x)) < std::tie(std::get<0>(y), std::get<1>(y)) ||
             (std::tie(std::get<0>(x), std::get<1>(x)) == std::tie(std::get<0>(y), std::get<1>(y)) &&
              std::get<2>(x) > std::get<2>(y));
    });
    features.erase(std::unique(features.begin(), features.end(),
                               [](const auto& x, const auto& y) {
                                 return std::get<0>(x) == std::get<0>(y) && std::get<1>(x) == std::get<1>(y);
                               }),
                   features.end());

    std::vector<int> patch(nf);
    faces_ = d.faces;
    {
      std::vector<int> number(nf, -1);
      int patches = 0;
      for(std::size_t f = 0; f < nf; ++f)
      {
        const std::uint32_t r = find(parent, std::uint32_t(f));
        if(number[r] < 0) number[r] = patches++;
        patch[f] = number[r];
      }
      // Each patch's faces, in order; its triangles are made with its tree.
      patch_face_offsets_.assign(std::size_t(patches) + 1, 0);
      for(std::size_t f = 0; f < nf; ++f) ++patch_face_offsets_[std::size_t(patch[f]) + 1];
      for(int q = 0; q < patches; ++q) patch_face_offsets_[q + 1] += patch_face_offsets_[q];
      patch_faces_.resize(nf);
      face_in_patch_.resize(nf);
      std::vector<std::uint32_t> fill(patch_face_offsets_.begin(), patch_face_offsets_.end() - 1);
      for(std::size_t f = 0; f < nf; ++f)
      {
        face_in_patch_[f] = fill[patch[f]] - patch_face_offsets_[patch[f]];
        patch_faces_[fill[patch[f]]++] = std::uint32_t(f);
      }
      patch_triangles_.resize(patches);
    }

    // Per vertex: normal tensor, patch, feature edges.
    std::vector<Sym3> tensor(n, Sym3{0, 0, 0, 0, 0, 0});
    std::vector<int> vertex_patch(n, -1);
    std::vector<char> several_patches(n, 0), on_face(n, 0);
    face_normal_.resize(nf);
    auto P = [&](std::uint32_t v) { return K::Point_3(points[v][0], points[v][1], points[v][2]); };
    for(std::size_t f = 0; f < nf; ++f)
    {
      const double len = std::sqrt(squared_length(area[f]));
      const Vec3 unit = len > 0 ? (1.0 / len) * area[f] : Vec3{0, 0, 0};
      const auto& t = d.faces[f];
      face_normal_[f] = unit;
      for(std::uint32_t v : t)
      {
        add_outer(tensor[v], 0.5 * len, unit);
        on_face[v] = 1;
        if(vertex_patch[v] >= 0 && vertex_patch[v] != patch[f]) several_patches[v] = 1;
        vertex_patch[v] = patch[f];
      }
    }
    const std::uint32_t none = UINT32_MAX;
    std::vector<std::uint32_t> feature_count(n, 0);
    std::vector<std::array<std::uint32_t, 2>> vertex_features(n, {none, none});
    std::vector<char> on_given_feature(n, 0); // a feature edge not found by the angle alone
    for(std::size_t e = 0; e < features.size(); ++e)
      for(std::uint32_t v : {std::get<0>(features[e]), std::get<1>(features[e])})
      {
        if(feature_count[v] < 2) vertex_features[v][feature_count[v]] = std::uint32_t(e);
        ++feature_count[v];
        if(!std::get<3>(features[e])) on_given_feature[v] = 1;
      }
    auto other_end = [&](std::uint32_t e, std::uint32_t v) {
      return std::get<0>(features[e]) == v ? std::get<1>(features[e]) : std::get<0>(features[e]);
    };

    // Classes (each vertex on its own: in parallel).
    const double cos_turn = std::cos(curve_corner_angle * pi / 180);
    if(slide_cone_tips) cone_tip_.assign(n, 0);
    parallel_for_each_index(n, [&](std::size_t v) {
      if(!on_face[v] && feature_count[v] == 0) return;
      double lambda[3];
      Vec3 axis[3];
      symmetric_eigen(tensor[v], lambda, axis);
      Vertex_class c = CORNER;
      if(!d.corner.empty() && d.corner[v]) c = CORNER;
      else if(feature_count[v] == 0)
      {
        const bool spread = lambda[1] > spread_bound * lambda[0];
        if(!several_patches[v] && lambda[0] > 0 && (!spread || slide_cone_tips))
        {
          c = SURFACE;
          if(spread) cone_tip_[v] = 1;
          frames_[v] = axis[0];
          home_[v] = vertex_patch[v];
        }
      }
      else if(feature_count[v] == 2)
      {
        const std::uint32_t e0 = vertex_features[v][0], e1 = vertex_features[v][1];
        const Vec3& a = points[other_end(e0, std::uint32_t(v))];
        const Vec3& b = points[other_end(e1, std::uint32_t(v))];
        const Vec3 u = points[v] - a, w = b - points[v];
        const double uw = std::sqrt(squared_length(u) * squared_length(w));
        const bool straight = uw > 0 && dot(u, w) >= cos_turn * uw;
        const bool flat = !on_face[v] || lambda[2] <= spread_bound * lambda[0];
        if(std::get<2>(features[e0]) == std::get<2>(features[e1]) && straight && flat)
        {
          c = CURVE;
          const Vec3 t = b - a;
          frames_[v] = (1.0 / std::sqrt(squared_length(t))) * t;
        }
      }
      // Where only the feature angle makes a corner, on one patch (the end,
      // turn or branch of a sharp crease that a smooth-domain mesh follows
      // in zig-zags and pieces), the vertex slides like a cone tip.
      const bool detected_only = feature_count[v] > 0 && !on_given_feature[v] && (d.corner.empty() || !d.corner[v]);
      if(c == CORNER && detected_only && slide_cone_tips && d.slide_detected_corners && !several_patches[v] && lambda[0] > 0)
      {
        c = SURFACE;
        cone_tip_[v] = 1;
        frames_[v] = axis[0];
        home_[v] = vertex_patch[v];
      }
      class_[v] = c;
      if(motion[v] != 0) motion[v] = c == SURFACE ? (tolerance_ > 0 ? 3 : 2) : c == CURVE ? 1 : 0;
    });
    // Local projection: each input face's patch, each vertex's input faces,
    // and per surface vertex the face it was last projected onto.
    face_patch_ = patch;
    input_points_ = points;
    vertex_face_offsets_.assign(n + 1, 0);
    for(const auto& t : d.faces)
      for(std::uint32_t v : t) ++vertex_face_offsets_[v + 1];
    for(std::size_t v = 0; v < n; ++v) vertex_face_offsets_[v + 1] += vertex_face_offsets_[v];
    vertex_faces_.resize(vertex_face_offsets_[n]);
    {
      std::vector<std::uint32_t> fill(vertex_face_offsets_.begin(), vertex_face_offsets_.end() - 1);
      for(std::size_t f = 0; f < nf; ++f)
        for(std::uint32_t v : d.faces[f]) vertex_faces_[fill[v]++] = std::uint32_t(f);
    }
    hint_.assign(n, UINT32_MAX);
    if(d.local_projection) find_faces_across_edges();
    for(std::size_t v = 0; v < n && d.local_projection; ++v)
      if(class_[v] == SURFACE && vertex_face_offsets_[v + 1] > vertex_face_offsets_[v])
        hint_[v] = vertex_faces_[vertex_face_offsets_[v]];
    // The tree search starts from the face of the last projection (in its
    // patch's numbering): a tight first bound prunes most of the tree.
    tree_hint_.assign(n, UINT32_MAX);
    for(std::size_t v = 0; v < n; ++v)
      if(class_[v] == SURFACE)
        for(std::uint32_t i = vertex_face_offsets_[v]; i < vertex_face_offsets_[v + 1]; ++i)
          if(face_patch_[vertex_faces_[i]] == home_[v])
          {
            tree_hint_[v] = face_in_patch_[vertex_faces_[i]];
            break;
          }
    on_geometry_.resize(n);
    for(std::size_t v = 0; v < n; ++v) on_geometry_[v] = class_[v] == SURFACE || class_[v] == CURVE;

    // Each vertex's fan of faces (the two other vertices, in the face's
    // orientation), for the deviation bound.
    if(bound_deviation && nf > 0)
    {
      fan_offsets_.assign(n + 1, 0);
      for(const auto& t : d.faces)
        for(std::uint32_t v : t) ++fan_offsets_[v + 1];
      for(std::size_t v = 0; v < n; ++v) fan_offsets_[v + 1] += fan_offsets_[v];
      fan_.resize(fan_offsets_[n]);
      std::vector<std::uint32_t> fill(fan_offsets_.begin(), fan_offsets_.end() - 1);
      for(const auto& t : d.faces)
        for(int i = 0; i < 3; ++i) fan_[fill[t[i]]++] = {t[(i + 1) % 3], t[(i + 2) % 3]};
    }
    if(bound_deviation && nf > 0)
    {
      double sum = 0;
      for(const auto& f : fan_) sum += std::sqrt(squared_length(points[f[0]] - points[f[1]]));
      const double mean_edge = fan_.empty() ? 0.0 : sum / double(fan_.size());
      if(d.deviation_tolerance < std::numeric_limits<double>::infinity()) deviation_bound_ = d.deviation_tolerance * mean_edge;
      if(slide_cone_tips) cone_tip_bound_ = (std::min)(deviation_bound_, d.cone_tip_tolerance * mean_edge);
    }
    // The volume bound.
    if(bound_volume && nf > 0)
    {
      if(d.volume_faces.empty())
        volume_ = Volume_budget(points, d.faces, std::vector<std::uint32_t>(nf, 0), d.volume_tolerance);
      else
        volume_ = Volume_budget(points, d.volume_faces, d.volume_face_subdomain, d.volume_tolerance);
      volume_.share(d.budget_weight);
    }

    // Curves: feature edges joined at curve vertices.
    std::vector<std::uint32_t> curve_parent(features.size());
    for(std::size_t e = 0; e < features.size(); ++e) curve_parent[e] = std::uint32_t(e);
    for(std::size_t v = 0; v < n; ++v)
      if(class_[v] == CURVE)
        curve_parent[find(curve_parent, vertex_features[v][0])] = find(curve_parent, vertex_features[v][1]);
    std::vector<int> curve_number(features.size(), -1);
    for(std::size_t e = 0; e < features.size(); ++e)
    {
      const std::uint32_t r = find(curve_parent, std::uint32_t(e));
      if(curve_number[r] < 0)
      {
        curve_number[r] = int(curve_segments_.size());
        curve_segments_.emplace_back();
      }
      curve_segments_[curve_number[r]].push_back(K::Segment_3(P(std::get<0>(features[e])), P(std::get<1>(features[e]))));
    }
    for(std::size_t v = 0; v < n; ++v)
      if(class_[v] == CURVE) home_[v] = curve_number[find(curve_parent, vertex_features[v][0])];

    // Search trees, on the input positions, are built on first use: surface
    // vertices mostly find their closest point by a local walk.
    patch_trees_.resize(patch_triangles_.size());
    patch_tree_built_ = std::make_unique<std::once_flag[]>(patch_triangles_.size());
    curve_trees_.resize(curve_segments_.size());
    curve_tree_built_ = std::make_unique<std::once_flag[]>(curve_segments_.size());
  }

  const std::vector<Vec3>& frames() const { return frames_; }
  const std::vector<std::uint8_t>& on_geometry() const { return on_geometry_; }
  Vertex_class vertex_class(std::size_t v) const { return Vertex_class(class_[v]); }
  std::size_t number_of_curves() const { return curve_segments_.size(); }
  std::size_t number_of_patches() const { return patch_triangles_.size(); }

  /// Where vertex v, asked to move to `p`, goes: onto its input geometry (or
  /// within the surface tolerance of it), with the move shortened if it would
  /// spend more than what is left of v's volume budget; `frame` is the
  /// geometry's frame there. Thread-safe for distinct vertices.
  Vec3 project(std::uint32_t v, const Vec3& trial, Vec3& frame)
  {
    const Vec3& x = (*current_)[v];
    // A trial that is not finite (a step of a degenerate star) is no move:
    // it must not reach CGAL's closest-point query, whose preconditions
    // reject it (an exception where NDEBUG is off, garbage where it is on).
    const bool finite = std::isfinite(trial[0]) && std::isfinite(trial[1]) && std::isfinite(trial[2]);
    const Vec3& p = finite ? trial : x;
    Vec3 q = place(v, p, frame);
    if(on_geometry_[v] && deviation_bound(v) < std::numeric_limits<double>::infinity()) q = limit_deviation(v, x, q, frame);
    if(volume_.empty()) return q;
    double s = volume_.allowed_fraction(v, x, q);
    if(s < 1)
    {
      // Aimed a little short of the budget's end, which rounding, or the
      // projection, could take the move past; then half as far.
      const Vec3 target = q;
      s *= 0.999;
      for(int attempt = 0; attempt < 2 && s > 0; ++attempt, s *= 0.5)
      {
        q = place(v, x + s * (target - x), frame);
        if(volume_.record(v, x, q)) return q;
      }
      q = x;
    }
    if(!volume_.record(v, x, q))
    {
      q = x;
      volume_.record(v, x, x);
    }
    return q;
  }

  /// Shares out three quarters of the room left on each side of each
  /// subdomain's volume allowance, by boundary area times `weight`, so the
  /// budget follows the elements that are still bad.
  void share_budget(const std::vector<float>& weight) { volume_.share(weight); }

  /// Whether a concurrent step's cross terms fit the volume allowance (see
  /// Volume_budget).
  bool concurrent_step_fits(const std::vector<Vec3>& moves) const { return volume_.concurrent_step_fits(moves); }

  /// Each subdomain's volume now, as the volume bound measures it (empty
  /// without a bound).
  std::vector<double> bounded_volumes() const { return volume_.volumes(); }

  /// How much volume each subdomain may still lose: its allowance less its
  /// change so far (empty without a bound).
  std::vector<double> volume_room() const
  {
    std::vector<double> room;
    if(volume_.empty()) return room;
    const std::vector<double> now = volume_.volumes();
    for(std::size_t s = 0; s < now.size(); ++s)
      room.push_back((std::max)(0.0, volume_.allowance()[s] + (now[s] - volume_.reference()[s])));
    return room;
  }

  /// The subdomains are now bounded by `faces` (boundary caps were taken
  /// out): the volume bound reads them, its allowance still measured from
  /// the volumes the run started with. (The deviation bound keeps the input's
  /// faces: those are what it compares with.)
  void replace_volume_faces(const std::vector<std::array<std::uint32_t, 3>>& faces,
                            const std::vector<std::uint32_t>& subdomain, const std::vector<float>& weight)
  {
    if(volume_.empty()) return;
    const std::vector<double> reference = volume_.reference();
    volume_ = Volume_budget(*current_, faces, subdomain, volume_.tolerance(), &reference);
    volume_.share(weight);
  }

  /// Records that vertex v was moved to y, one of the positions `project`
  /// returned for it since it last moved (see Volume_budget::accept).
  void accept(std::uint32_t v, const Vec3& y)
  {
    if(!volume_.empty()) volume_.accept(v, y);
  }

  /// The closest point to `p` on the input geometry of vertex v (its patch or
  /// its curve) and the frame there: the unit normal of the input face, or
  /// the unit direction of the input segment. Updates v's search hints: one
  /// thread at a time per vertex.
  Vec3 closest_point(std::uint32_t v, const Vec3& p, Vec3& frame) const
  {
    const K::Point_3 q(p[0], p[1], p[2]);
    if(class_[v] == SURFACE)
    {
      Vec3 local;
      if(local_closest_point(v, p, local, frame)) return local;
      const Triangle_tree& tree = patch_tree(home_[v]);
      const Triangles& triangles = patch_triangles_[home_[v]];
      std::uint32_t& h = tree_hint_[v];
      const auto hit =
        h == UINT32_MAX ? tree.closest_point_and_primitive(q)
                        : tree.closest_point_and_primitive(q, std::make_pair(K().construct_projected_point_3_object()(triangles[h], q),
                                                                             triangles.begin() + h));
      h = std::uint32_t(hit.second - triangles.begin());
      frame = face_normal_[patch_faces_[patch_face_offsets_[home_[v]] + h]];
      return Vec3{hit.first.x(), hit.first.y(), hit.first.z()};
    }
    if(class_[v] == CURVE)
    {
      const auto hit = curve_tree(home_[v]).closest_point_and_primitive(q);
      const K::Vector_3 t = hit.second->to_vector();
      const double len = std::sqrt(t.squared_length());
      if(len > 0) frame = Vec3{t.x() / len, t.y() / len, t.z() / len};
      return Vec3{hit.first.x(), hit.first.y(), hit.first.z()};
    }
    return p;
  }

  /// Distance from vertex v at `p` to its input geometry (its patch or its
  /// curve; 0 off the boundary and at corners).
  double distance_to_input(std::uint32_t v, const Vec3& p) const
  {
    if(p == input_points_[v]) return 0; // its input position lies on its input
    const K::Point_3 q(p[0], p[1], p[2]);
    if(class_[v] == SURFACE) return std::sqrt(patch_tree(home_[v]).squared_distance(q));
    if(class_[v] == CURVE) return std::sqrt(curve_tree(home_[v]).squared_distance(q));
    return 0;
  }

  /// Largest distance from a surface or curve vertex to its input geometry.
  double max_distance_to_input(const std::vector<Vec3>& points) const
  {
    return parallel_reduce_index(
      points.size(), 0.0, [&](std::size_t v) { return distance_to_input(std::uint32_t(v), points[v]); },
      [](double a, double b) { return (std::max)(a, b); });
  }

  /// The caps among `caps` (indices into `tets`, sorted) that the boundary
  /// keeps flat: the input is a plane around each of its vertices, within
  /// `angle` degrees, so no motion it allows can open the cap. Each vertex is
  /// a corner, on a curve running in the plane, or on a surface whose input
  /// faces around it (in its patch) all lie in the plane; and the cap's four
  /// vertices lie in it now, its smallest dihedral angle under
  /// `smallest_angle` degrees. A flat cap in a curved patch is not one of
  /// them: sliding over the bend opens it. Nor is a thicker one: moving a
  /// vertex in the plane towards the opposite edge raises its smallest angle
  /// by a factor of 30 to 80 (cheese and fandisk with features: 0.02 degrees
  /// to 0.6-1.5), and that is often the mesh's worst angle. None when
  /// vertices may leave the surface.
  template <class Tets>
  std::vector<std::uint32_t> caps_kept_flat(const Tets& tets, const std::vector<std::uint32_t>& caps,
                                            double angle = flat_cap_angle,
                                            double smallest_angle = flat_cap_smallest_angle) const
  {
    std::vector<std::uint32_t> flat;
    if(tolerance_ > 0 || !(angle > 0)) return flat;
    const double pi = 3.14159265358979323846;
    const double cos_angle = std::cos(angle * pi / 180), sin_angle = std::sin(angle * pi / 180);
    std::vector<char> is_flat(caps.size(), 0);
    parallel_for_each_index(caps.size(), [&](std::size_t i) {
      const auto& t = tets[caps[i]];
      Vec3 normal{0, 0, 0};
      bool has_normal = false;
      for(int k = 0; k < 4; ++k)
      {
        const std::uint32_t v = std::uint32_t(t[k]);
        if(class_[v] != SURFACE) continue;
        for(std::uint32_t j = vertex_face_offsets_[v]; j < vertex_face_offsets_[v + 1]; ++j)
        {
          const std::uint32_t f = vertex_faces_[j];
          if(face_patch_[f] != home_[v]) continue;
          const Vec3& m = face_normal_[f];
          if(!has_normal)
          {
            normal = m;
            has_normal = squared_length(m) > 0;
            if(!has_normal) return;
          }
          else if(!(std::abs(dot(m, normal)) >= cos_angle)) return;
        }
      }
      if(!has_normal) return; // no surface vertex: no plane to hold the cap to
      double longest = 0, farthest = 0;
      for(int k = 0; k < 4; ++k)
      {
        const std::uint32_t v = std::uint32_t(t[k]);
        const Vec3& x = (*current_)[v];
        if(class_[v] == CURVE && !(std::abs(dot(frames_[v], normal)) <= sin_angle)) return;
        if(class_[v] == INTERIOR) return;
        farthest = (std::max)(farthest, std::abs(dot(x - (*current_)[std::uint32_t(t[0])], normal)));
        for(int j = k + 1; j < 4; ++j) longest = (std::max)(longest, squared_length(x - (*current_)[std::uint32_t(t[j])]));
      }
      Vec3 q[4];
      for(int k = 0; k < 4; ++k) q[k] = (*current_)[std::uint32_t(t[k])];
      is_flat[i] = farthest <= sin_angle * std::sqrt(longest) && smallest_dihedral_angle(q) < smallest_angle * pi / 180;
    });
    for(std::size_t i = 0; i < caps.size(); ++i)
      if(is_flat[i]) flat.push_back(caps[i]);
    return flat;
  }

private:
  // Built once, by whichever thread asks first; the first query builds the
  // tree's search structure, so it is made before the tree is shared.
  const Triangle_tree& patch_tree(std::size_t p) const
  {
    std::call_once(patch_tree_built_[p], [&] {
      Triangles& triangles = patch_triangles_[p];
      triangles.reserve(patch_face_offsets_[p + 1] - patch_face_offsets_[p]);
      auto P = [&](std::uint32_t v) { return K::Point_3(input_points_[v][0], input_points_[v][1], input_points_[v][2]); };
      for(std::uint32_t i = patch_face_offsets_[p]; i < patch_face_offsets_[p + 1]; ++i)
      {
        const auto& t = faces_[patch_faces_[i]];
        triangles.push_back(K::Triangle_3(P(t[0]), P(t[1]), P(t[2])));
      }
      auto tree = std::make_unique<Triangle_tree>(patch_triangles_[p].begin(), patch_triangles_[p].end());
      tree->accelerate_distance_queries();
      tree->closest_point(patch_triangles_[p].front().vertex(0));
      patch_trees_[p] = std::move(tree);
    });
    return *patch_trees_[p];
  }
  const Segment_tree& curve_tree(std::size_t c) const
  {
    std::call_once(curve_tree_built_[c], [&] {
      auto tree = std::make_unique<Segment_tree>(curve_segments_[c].begin(), curve_segments_[c].end());
      tree->accelerate_distance_queries();
      tree->closest_point(curve_segments_[c].front().source());
      curve_trees_[c] = std::move(tree);
    });
    return *curve_trees_[c];
  }

  // Vertices move by small steps, so the closest input point is near the
  // face v was last projected onto: walk from that face to a closer face of
  // its patch until the faces around the closest point are no closer (a
  // local minimum of the distance, found in a few point-triangle tests
  // instead of a tree search). Around a point on an edge: the face across
  // it; on a corner of the face: the faces at that corner; elsewhere (a
  // degenerate face, the patch's border) the faces that share a vertex with
  // it. False when the walk is long: use the tree.
  bool local_closest_point(std::uint32_t v, const Vec3& p, Vec3& point, Vec3& frame) const
  {
    constexpr int max_faces_crossed = 16;
    std::uint32_t f = hint_[v];
    if(f == UINT32_MAX) return false;
    const int home = face_patch_[f];
    Triangle_region region;
    Vec3 best = closest_on_face(f, p, &region);
    for(int step = 0;; ++step)
    {
      // Inside the face: its neighbours could only be closer across a
      // crease, and any point of the patch keeps v on the input. On it (p
      // is a corner, as at the start): no face is closer.
      if(region == Triangle_region::INTERIOR || (p[0] == best[0] && p[1] == best[1] && p[2] == best[2]))
        break;
      if(step == max_faces_crossed) return false;
      double best_d = squared_length(p - best);
      std::uint32_t best_face = f;
      Triangle_region best_region = region;
      auto try_face = [&](std::uint32_t g) {
        if(g == f || face_patch_[g] != home) return;
        Triangle_region rg;
        const Vec3 c = closest_on_face(g, p, &rg);
        const double dg = squared_length(p - c);
        if(dg < best_d) { best_d = dg; best = c; best_face = g; best_region = rg; }
      };
      auto try_faces_at = [&](std::uint32_t w) {
        for(std::uint32_t i = vertex_face_offsets_[w]; i < vertex_face_offsets_[w + 1]; ++i) try_face(vertex_faces_[i]);
      };
      const int edge = edge_of_region(region), corner = corner_of_region(region);
      if(edge >= 0 && across_[3 * std::size_t(f) + edge] != UINT32_MAX)
        try_face(across_[3 * std::size_t(f) + edge]);
      else if(corner >= 0)
        try_faces_at(faces_[f][corner]);
      else
        for(std::uint32_t w : faces_[f]) try_faces_at(w);
      if(best_face == f) break;
      f = best_face;
      region = best_region;
    }
    hint_[v] = f;
    point = best;
    frame = face_normal_[f];
    return true;
  }
  // The edge (0: ab, 1: bc, 2: ca) or the corner (0: a, 1: b, 2: c) a
  // region lies on, or -1.
  static int edge_of_region(Triangle_region region)
  {
    switch(region)
    {
    case Triangle_region::EDGE_AB: return 0;
    case Triangle_region::EDGE_BC: return 1;
    case Triangle_region::EDGE_CA: return 2;
    default: return -1;
    }
  }
  static int corner_of_region(Triangle_region region)
  {
    switch(region)
    {
    case Triangle_region::VERTEX_A: return 0;
    case Triangle_region::VERTEX_B: return 1;
    case Triangle_region::VERTEX_C: return 2;
    default: return -1;
    }
  }
  // For the walk: the face of the same patch across each edge of each face
  // (UINT32_MAX at the patch's border and at edges of more than two faces).
  void find_faces_across_edges()
  {
    across_.assign(3 * faces_.size(), UINT32_MAX);
    for(std::size_t f = 0; f < faces_.size(); ++f)
      for(int e = 0; e < 3; ++e)
      {
        const std::uint32_t a = faces_[f][e], b = faces_[f][(e + 1) % 3];
        std::uint32_t found = UINT32_MAX;
        int count = 0;
        for(std::uint32_t i = vertex_face_offsets_[a]; i < vertex_face_offsets_[a + 1]; ++i)
        {
          const std::uint32_t g = vertex_faces_[i];
          const auto& t = faces_[g];
          if(g == f || (t[0] != b && t[1] != b && t[2] != b)) continue;
          ++count;
          if(face_patch_[g] == face_patch_[f]) found = g;
        }
        if(count == 1) across_[3 * f + e] = found;
      }
  }
  Vec3 closest_on_face(std::uint32_t f, const Vec3& p, Triangle_region* region = nullptr) const
  {
    const auto& t = faces_[f];
    return closest_point_on_triangle(p, input_points_[t[0]], input_points_[t[1]], input_points_[t[2]], region);
  }

  Vec3 place(std::uint32_t v, const Vec3& p, Vec3& frame) const
  {
    if(!project_) return p;
    const Vec3 q = closest_point(v, p, frame);
    if(tolerance_ <= 0 || class_[v] != SURFACE) return q;
    const Vec3 off = p - q;
    const double len = std::sqrt(squared_length(off));
    return len <= tolerance_ ? p : q + (tolerance_ / len) * off;
  }

  // The squared distance from a sample of the edge (v, b) (fan entry i of v)
  // to the input stars of v and b; stops at the first face within `enough`.
  double squared_edge_sample_distance(std::uint32_t v, std::uint32_t b, std::uint32_t i, const Vec3& sample,
                                      double enough) const
  {
    const double from_v = squared_distance_to_input_star(sample, v, i, enough);
    return from_v <= enough ? from_v : (std::min)(from_v, squared_distance_to_input_star(sample, b, fan_offsets_[b], enough));
  }

  // The squared distance from w's input position to w's star with vertex v
  // (w itself or a neighbour) at y; stops at the first face within `enough`.
  double squared_cover_distance(std::uint32_t w, std::uint32_t v, const Vec3& y, double enough) const
  {
    const std::vector<Vec3>& pts = *current_;
    auto at = [&](std::uint32_t u) -> const Vec3& { return u == v ? y : pts[u]; };
    double nearest = std::numeric_limits<double>::infinity();
    for(std::uint32_t i = fan_offsets_[w]; i < fan_offsets_[w + 1] && nearest > enough; ++i)
      nearest = (std::min)(nearest, squared_distance_to_triangle(input_points_[w], at(w), at(fan_[i][0]), at(fan_[i][1])));
    return nearest;
  }

  // Whether moving v from x to y takes its star too far from the input: v's
  // input position farther from the star, or a sample point of the star
  // (face centroids, quarters of the edges at v) farther from the input
  // stars of its vertices, than `bound` and than with v at x. Those stars
  // are part of the input, so the distances are upper bounds. Each sample
  // is compared with itself: a vertex whose star is already past the bound
  // somewhere may not carry another part of it farther (with one allowance
  // per vertex, neighbours ratcheted a dragon's edge 30% past the bound).
  // Where a quarter is past half the bound (the edge is a chord across a
  // fold of the input, which peaks between samples) the eighths count too.
  bool deviation_exceeds(std::uint32_t v, const Vec3& x, const Vec3& y, double bound) const
  {
    const std::vector<Vec3>& pts = *current_;
    const std::uint32_t begin = fan_offsets_[v], end = fan_offsets_[v + 1];
    if(begin == end) return false;
    const double b2 = bound * bound, half2 = 0.25 * b2;
    const double covered = squared_cover_distance(v, v, y, b2);
    if(covered > b2 && squared_cover_distance(v, v, x, covered) < covered) return true;
    for(std::uint32_t i = begin; i < end; ++i)
    {
      const std::uint32_t b = fan_[i][0], c = fan_[i][1];
      // The input face of the same fan entry holds the samples' nearest
      // points most of the time: it is tried first.
      const double centroid = squared_distance_to_input_star((1.0 / 3) * (y + pts[b] + pts[c]), v, i, b2);
      if(centroid > b2 && squared_distance_to_input_star((1.0 / 3) * (x + pts[b] + pts[c]), v, i, centroid) < centroid)
        return true;
      auto sample_worsens = [&](int k, double enough, double& d) {
        d = squared_edge_sample_distance(v, b, i, y + (k / 8.0) * (pts[b] - y), enough);
        return d > b2 && squared_edge_sample_distance(v, b, i, x + (k / 8.0) * (pts[b] - x), d) < d;
      };
      bool near_bound = false;
      double d;
      for(int k = 2; k < 8; k += 2)
      {
        if(sample_worsens(k, half2, d)) return true;
        near_bound = near_bound || d > half2;
      }
      for(int k = 1; k < 8 && near_bound; k += 2)
        if(sample_worsens(k, b2, d)) return true;
    }
    return false;
  }

  // The squared distance from p to v's input star, trying fan entry `first`
  // first; the search stops at the first face within `enough` (its distance
  // is returned then, not the smallest).
  double squared_distance_to_input_star(const Vec3& p, std::uint32_t v, std::uint32_t first, double enough) const
  {
    const std::uint32_t begin = fan_offsets_[v], end = fan_offsets_[v + 1];
    double nearest = std::numeric_limits<double>::infinity();
    for(std::uint32_t k = 0; k < end - begin && nearest > enough; ++k)
    {
      const std::uint32_t j = first + k < end ? first + k : first + k - (end - begin);
      nearest = (std::min)(nearest, squared_distance_to_triangle(p, input_points_[v], input_points_[fan_[j][0]],
                                                                 input_points_[fan_[j][1]]));
    }
    return nearest;
  }

  // Fidelity is traded for quality where quality is poor: a vertex whose
  // star's smallest angle a is below 40 degrees may deviate (40 / a)^2 times
  // more, at most 3 times (a below 23 degrees). Measured on CGAL's samples
  // and jittered copies (benchmark_surface): with no allowance the jittered
  // elephant stayed at 17 degrees, where CGAL's angle smoothing reaches 21.1;
  // larger caps let the worst slivers of the hand and dragon (which no move
  // repairs) drag the result farther from the input than CGAL's.
  static constexpr double max_quality_allowance = 3;
  double quality_allowance(std::uint32_t v, const Vec3& x) const
  {
    const std::vector<Vec3>& pts = *current_;
    double worst_cos = -1;
    for(std::uint32_t i = fan_offsets_[v]; i < fan_offsets_[v + 1]; ++i)
    {
      const Vec3* corner[3] = {&x, &pts[fan_[i][0]], &pts[fan_[i][1]]};
      for(int k = 0; k < 3; ++k)
      {
        const Vec3 u = *corner[(k + 1) % 3] - *corner[k], w = *corner[(k + 2) % 3] - *corner[k];
        const double m = std::sqrt(squared_length(u) * squared_length(w));
        if(m > 0) worst_cos = (std::max)(worst_cos, dot(u, w) / m);
      }
    }
    const double angle = std::acos((std::min)(1.0, worst_cos)) * 180 / 3.14159265358979323846;
    const double ratio = 40 / (std::max)(angle, 1e-9);
    return angle >= 40 ? 1.0 : (std::min)(max_quality_allowance, ratio * ratio);
  }

  // Whether moving v from x to y uncovers the input position of a neighbour
  // w: w's star, which contains v, ends farther from it than the largest
  // bound (max_quality_allowance times the base) and than now. A vertex's
  // own test sees only its own input position; without this one its
  // neighbours carried the result away from it (CGAL's dragon: 30% past
  // the bound).
  bool uncovers_neighbour(std::uint32_t v, const Vec3& x, const Vec3& y) const
  {
    const std::vector<Vec3>& pts = *current_;
    const std::uint32_t begin = fan_offsets_[v], end = fan_offsets_[v + 1];
    for(std::uint32_t i = begin; i < end; ++i)
      for(int k = 0; k < 2; ++k)
      {
        const std::uint32_t w = fan_[i][k];
        if(k == 1) // the second vertex of an entry is the first of another, except at a border
        {
          bool seen = false;
          for(std::uint32_t j = begin; j < end && !seen; ++j) seen = fan_[j][0] == w;
          if(seen) continue;
        }
        if(!on_geometry_[w]) continue;
        const double bw = max_quality_allowance * deviation_bound(w);
        if(!(bw < std::numeric_limits<double>::infinity())) continue;
        const double b2 = bw * bw;
        if(squared_length(pts[w] - input_points_[w]) <= b2) continue;
        const double after = squared_cover_distance(w, v, y, b2);
        if(after > b2 && squared_cover_distance(w, v, x, after) < after) return true;
      }
    return false;
  }

  // The move x -> q, halved (and placed again) until v's star stays within
  // its bound of the input (deviation_exceeds) and no neighbour's input
  // position is uncovered (uncovers_neighbour); at most three halvings,
  // then v stays: each test costs a star's worth of distance queries.
  Vec3 limit_deviation(std::uint32_t v, const Vec3& x, const Vec3& q, Vec3& frame) const
  {
    const double bound = deviation_bound(v) * quality_allowance(v, x);
    if(!deviation_exceeds(v, x, q, bound) && !uncovers_neighbour(v, x, q)) return q;
    for(double s = 0.5; s >= 0.125; s *= 0.5)
    {
      Vec3 f = frame;
      const Vec3 y = place(v, x + s * (q - x), f);
      if(!deviation_exceeds(v, x, y, bound) && !uncovers_neighbour(v, x, y))
      {
        frame = f;
        return y;
      }
    }
    return x;
  }

  static std::uint32_t find(std::vector<std::uint32_t>& parent, std::uint32_t x)
  {
    while(parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  // True if faces f and g both traverse the edge (a, b) in the same direction.
  static bool same_direction(const std::array<std::uint32_t, 3>& f, const std::array<std::uint32_t, 3>& g,
                             std::uint32_t a, std::uint32_t b)
  {
    auto forward = [&](const std::array<std::uint32_t, 3>& t) {
      for(int i = 0; i < 3; ++i)
        if(t[i] == a && t[(i + 1) % 3] == b) return true;
      return false;
    };
    return forward(f) == forward(g);
  }

  const std::vector<Vec3>* current_;
  std::vector<std::array<std::uint32_t, 3>> faces_; // input faces
  std::vector<Vec3> input_points_, face_normal_;
  std::vector<int> face_patch_;
  std::vector<std::uint32_t> vertex_face_offsets_, vertex_faces_;
  std::vector<std::uint32_t> across_; // per face edge, for the walk (see find_faces_across_edges)
  mutable std::vector<std::uint32_t> hint_; // per vertex; each written only by its own vertex's projection
  mutable std::vector<std::uint32_t> tree_hint_; // likewise, for the tree search
  std::vector<std::uint32_t> face_in_patch_;     // per input face: its index in its patch's triangles
  double tolerance_;
  bool project_;
  std::vector<std::uint8_t> class_, on_geometry_;
  std::vector<std::uint32_t> fan_offsets_;
  std::vector<std::array<std::uint32_t, 2>> fan_;
  Volume_budget volume_;
  // Distances: the bound on every vertex's star, and on a cone tip's.
  double deviation_bound_ = std::numeric_limits<double>::infinity();
  double cone_tip_bound_ = std::numeric_limits<double>::infinity();
  std::vector<std::uint8_t> cone_tip_; // per vertex, with cone_tip_tolerance: a cone tip that slides
  double deviation_bound(std::uint32_t v) const
  {
    return !cone_tip_.empty() && cone_tip_[v] ? cone_tip_bound_ : deviation_bound_;
  }
  std::vector<int> home_; // patch of a surface vertex, curve of a curve vertex
  std::vector<Vec3> frames_;
  std::vector<std::uint32_t> patch_face_offsets_, patch_faces_; // the faces of each patch
  mutable std::vector<Triangles> patch_triangles_;                // each made with its tree
  std::vector<Segments> curve_segments_;
  mutable std::vector<std::unique_ptr<Triangle_tree>> patch_trees_; // each built on first use
  mutable std::vector<std::unique_ptr<Segment_tree>> curve_trees_;
  std::unique_ptr<std::once_flag[]> patch_tree_built_, curve_tree_built_;
};

// Counts the vertices of a run by how they moved (`Result` is
// Optimization_result): fixed, on a surface (with a surface tolerance,
// surface vertices have motion 3), along a curve, free.
template <class Result>
void count_vertex_classes(const std::vector<std::uint8_t>& motion, const Boundary_geometry* geometry, Result& result)
{
  for(std::size_t v = 0; v < motion.size(); ++v)
  {
    const std::uint8_t m = motion[v];
    const bool on_surface = geometry && geometry->vertex_class(v) == Boundary_geometry::SURFACE;
    if(m == 0) ++result.fixed_vertices;
    else if(m == 2 || on_surface) ++result.surface_vertices;
    else if(m == 1) ++result.curve_vertices;
    else ++result.free_vertices;
  }
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
