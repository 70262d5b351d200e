// SPDX-License-Identifier: GPL-3.0-or-later
// Tests of the surface front end on CGAL's samples: on elephant, fandisk
// (sharp features), hand and an open surface, with CGAL::Surface_mesh, no
// triangle flips or becomes flat (exact predicates), the connectivity and
// constrained vertices stay, vertices on sharp edges stay on the input's
// sharp edges and border vertices on the input border, every vertex stays on
// the input surface, and the minimum angle rises. The same run on
// CGAL::Polyhedron_3 and CGAL::Linear_cell_complex gives the same points.
// The aspect ratio matches Polygon_mesh_processing::face_aspect_ratio, and
// bad input is refused with a message.
#include "test_support.h"

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/Variational_mesh_optimization/internal/aabb_trees.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Linear_cell_complex_for_bgl_combinatorial_map_helper.h>
#include <CGAL/Linear_cell_complex_for_combinatorial_map.h>
#include <CGAL/boost/graph/graph_traits_Linear_cell_complex_for_combinatorial_map.h>
#include <CGAL/Polygon_mesh_processing/bbox.h>
#include <CGAL/Polygon_mesh_processing/detect_features.h>
#include <CGAL/Polygon_mesh_processing/distance.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polyhedron_3.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/IO/OFF.h>
#include <CGAL/boost/graph/graph_traits_Polyhedron_3.h>
#include <CGAL/Variational_mesh_optimization/triangle_mesh_quality.h>
#include <CGAL/variational_optimize_surface_mesh.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace VMO = CGAL::Variational_mesh_optimization;
namespace PMP = CGAL::Polygon_mesh_processing;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;

static std::vector<std::array<double, 3>> points_of(const Mesh& m)
{
  std::vector<std::array<double, 3>> p;
  for(auto v : m.vertices()) p.push_back({m.point(v).x(), m.point(v).y(), m.point(v).z()});
  return p;
}
static std::vector<std::array<std::uint32_t, 3>> triangles_of(const Mesh& m)
{
  std::vector<std::array<std::uint32_t, 3>> t;
  for(auto f : m.faces())
  {
    std::array<std::uint32_t, 3> a{};
    int k = 0;
    for(auto v : CGAL::vertices_around_face(m.halfedge(f), m)) a[k++] = std::uint32_t(v);
    t.push_back(a);
  }
  return t;
}
static double diagonal(const Mesh& m)
{
  const CGAL::Bbox_3 b = PMP::bbox(m);
  return std::sqrt(CGAL::square(b.xmax() - b.xmin()) + CGAL::square(b.ymax() - b.ymin()) + CGAL::square(b.zmax() - b.zmin()));
}

// One sample: optimize, then check everything the front promises.
static void check_surface(const std::string& name, const Mesh& input)
{
  Mesh m = input;
  auto sharp = m.add_property_map<Mesh::Edge_index, bool>("e:sharp", false).first;
  PMP::detect_sharp_edges(m, 60.0, sharp);
  // Every 50th vertex is constrained.
  auto pinned = m.add_property_map<Mesh::Vertex_index, bool>("v:pinned", false).first;
  for(auto v : m.vertices())
    if(std::size_t(v) % 50 == 7) pinned[v] = true;
  const VMO::Optimization_result r = CGAL::variational_optimize_surface_mesh(
    m, CGAL::parameters::edge_is_constrained_map(sharp).vertex_is_constrained_map(pinned).number_of_iterations(10));

  const auto before = points_of(input), after = points_of(m);
  const auto triangles = triangles_of(input);
  const VMO::Triangle_mesh_quality q0 = VMO::triangle_mesh_quality(before, triangles);
  const VMO::Triangle_mesh_quality q1 = VMO::triangle_mesh_quality(after, triangles);
  const std::size_t flipped = VMO::flipped_triangles(before, after, triangles);
  CHECK_MSG(flipped == 0, "%s: %zu triangles flipped", name.c_str(), flipped);
  CHECK_MSG(q1.degenerate == 0, "%s: %zu flat triangles", name.c_str(), q1.degenerate);
  CHECK_MSG(triangles_of(m) == triangles && m.number_of_vertices() == input.number_of_vertices(),
            "%s: connectivity changed", name.c_str());
  CHECK_MSG(q1.min_angle > q0.min_angle, "%s: min angle %.3f -> %.3f", name.c_str(), q0.min_angle, q1.min_angle);
  std::printf("%s: min / max angle %.2f / %.2f -> %.2f / %.2f, distance to the input %.2e of the diagonal\n",
              name.c_str(), q0.min_angle, q0.max_angle, q1.min_angle, q1.max_angle,
              r.max_distance_to_input_boundary / diagonal(input));

  bool pinned_kept = true;
  for(auto v : m.vertices())
    if(pinned[v]) pinned_kept = pinned_kept && m.point(v) == input.point(v);
  CHECK_MSG(pinned_kept, "%s: a constrained vertex moved", name.c_str());

  // On the input surface, on the input's sharp edges and border.
  using Tree = CGAL::AABB_tree<VMO::internal::Aabb_traits_of<K, CGAL::AABB_face_graph_triangle_primitive<Mesh>>>;
  Tree surface(faces(input).first, faces(input).second, input);
  std::vector<K::Segment_3> feature_segments;
  for(auto e : m.edges())
    if(sharp[e] || m.is_border(e))
      feature_segments.push_back(K::Segment_3(input.point(input.vertex(e, 0)), input.point(input.vertex(e, 1))));
  using Segment_tree = VMO::internal::Segment_tree_of<K, std::vector<K::Segment_3>::const_iterator>;
  Segment_tree features(feature_segments.begin(), feature_segments.end());
  double off_surface = 0, off_features = 0;
  for(auto v : m.vertices())
  {
    off_surface = (std::max)(off_surface, std::sqrt(surface.squared_distance(m.point(v))));
    bool on_feature = m.is_border(v);
    for(auto h : CGAL::halfedges_around_target(m.halfedge(v), m)) on_feature = on_feature || sharp[m.edge(h)];
    if(on_feature && !feature_segments.empty())
      off_features = (std::max)(off_features, std::sqrt(features.squared_distance(m.point(v))));
  }
  const double d = diagonal(input);
  CHECK_MSG(off_surface <= 1e-9 * d, "%s: a vertex is %.3g off the input surface", name.c_str(), off_surface / d);
  CHECK_MSG(off_features <= 1e-9 * d, "%s: a feature vertex is %.3g off the input features", name.c_str(), off_features / d);
  CHECK(r.max_distance_to_input_boundary <= 1e-9 * d);
}

static Mesh read(const std::string& file)
{
  Mesh m;
  const bool ok = CGAL::IO::read_OFF(file, m);
  CHECK_MSG(ok && !m.is_empty(), "cannot read %s", file.c_str());
  return m;
}

// The elephant with the faces above a plane removed: an open surface.
static Mesh open_elephant(const Mesh& elephant)
{
  Mesh m = elephant;
  const CGAL::Bbox_3 b = PMP::bbox(m);
  const double cut = b.zmin() + 0.6 * (b.zmax() - b.zmin());
  std::vector<Mesh::Face_index> above;
  for(auto f : m.faces())
  {
    double z = 0;
    for(auto v : CGAL::vertices_around_face(m.halfedge(f), m)) z += m.point(v).z() / 3;
    if(z > cut) above.push_back(f);
  }
  for(auto f : above) CGAL::Euler::remove_face(m.halfedge(f), m);
  m.collect_garbage();
  return m;
}

static void test_aspect_ratio_matches_cgal(const Mesh& m)
{
  double worst = 0;
  for(auto f : m.faces())
  {
    const auto h = m.halfedge(f);
    const Point &a = m.point(m.source(h)), &b = m.point(m.target(h)), &c = m.point(m.target(m.next(h)));
    const double ours = VMO::triangle_aspect_ratio({a.x(), a.y(), a.z()}, {b.x(), b.y(), b.z()}, {c.x(), c.y(), c.z()});
    worst = (std::max)(worst, std::abs(ours - PMP::face_aspect_ratio(f, m)) / ours);
  }
  CHECK_MSG(worst < 1e-9, "aspect ratio differs from CGAL's by %.3g", worst);
}

// The front works on any FaceGraph: the same input gives the same points.
static void test_other_face_graphs(const std::string& file, const Mesh& reference_result)
{
  using Polyhedron = CGAL::Polyhedron_3<K>;
  Polyhedron p;
  CHECK(CGAL::IO::read_OFF(file, p));
  CGAL::variational_optimize_surface_mesh(p);
  using LCC = CGAL::Linear_cell_complex_for_bgl_combinatorial_map_helper<2, 3, CGAL::Linear_cell_complex_traits<3, K>>::type;
  LCC lcc;
  CHECK(CGAL::IO::read_OFF(file, lcc));
  CGAL::variational_optimize_surface_mesh(lcc);
  auto same_points = [&](const auto& g) {
    std::vector<std::array<double, 3>> pts;
    for(auto v : vertices(g))
    {
      const auto& q = get(CGAL::vertex_point, g, v);
      pts.push_back({CGAL::to_double(q.x()), CGAL::to_double(q.y()), CGAL::to_double(q.z())});
    }
    return pts == points_of(reference_result);
  };
  CHECK_MSG(same_points(p), "Polyhedron_3 result differs from Surface_mesh's");
  CHECK_MSG(same_points(lcc), "Linear_cell_complex result differs from Surface_mesh's");
}

// The deviation bound (default 0.05 of the mean edge length, up to 3 times
// that where the star is poor) keeps the result near the input: its
// symmetric Hausdorff distance stays within 3 such bounds (the samples are
// points, and moves of one colour are concurrent, so this is measured, not
// implied), and below what the same run reaches with no bound.
static void test_deviation_is_bounded(const std::string& name, const Mesh& input)
{
  double edges = 0;
  for(auto e : input.edges()) edges += PMP::edge_length(e, input);
  const double bound = 0.05 * edges / double(input.number_of_edges()), d = diagonal(input);
  auto distance = [&](double tolerance) {
    Mesh m = input;
    CGAL::variational_optimize_surface_mesh(m, VMO::parameters::deviation_tolerance(tolerance));
    return PMP::bounded_error_symmetric_Hausdorff_distance<CGAL::Sequential_tag>(m, input, 1e-4 * bound);
  };
  const double bounded = distance(0.05), unbounded = distance(1e30);
  std::printf("%s: Hausdorff distance %.3g bounds (%.2e of the diagonal), %.3g with no bound\n", name.c_str(),
              bounded / bound, bounded / d, unbounded / bound);
  CHECK_MSG(bounded <= 3 * bound, "%s: Hausdorff distance %.3g bounds", name.c_str(), bounded / bound);
  CHECK_MSG(bounded < unbounded, "%s: the bound changed nothing", name.c_str());
}

static void test_bad_input_is_rejected()
{
  auto message = [](Mesh m) {
    try { CGAL::variational_optimize_surface_mesh(m); }
    catch(const std::invalid_argument& e) { return std::string(e.what()); }
    return std::string();
  };
  Mesh quad;
  auto a = quad.add_vertex(Point(0, 0, 0)), b = quad.add_vertex(Point(1, 0, 0)), c = quad.add_vertex(Point(1, 1, 0)),
       d = quad.add_vertex(Point(0, 1, 0));
  quad.add_face(a, b, c, d);
  CHECK(message(quad).find("has 4 vertices") != std::string::npos);
  Mesh pinch; // two triangles sharing only a vertex
  auto o = pinch.add_vertex(Point(0, 0, 0));
  auto p1 = pinch.add_vertex(Point(1, 0, 0)), p2 = pinch.add_vertex(Point(0, 1, 0));
  auto p3 = pinch.add_vertex(Point(-1, 0, 0)), p4 = pinch.add_vertex(Point(0, -1, 0));
  pinch.add_face(o, p1, p2);
  pinch.add_face(o, p3, p4);
  CHECK(message(pinch).find("several fans") != std::string::npos);

  // The array check names its first culprit by indices (vmo turns the face
  // into a file line), numbered from 0 or, for MEDIT and OBJ, from 1.
  using VMO::internal::Surface_defect;
  using Faces = std::vector<std::array<std::uint32_t, 3>>;
  auto defect_of = [](std::size_t n, const Faces& faces, Surface_defect& found) {
    return VMO::internal::find_surface_defect(n, faces, found);
  };
  Surface_defect defect;
  const Faces tetrahedron = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  CHECK(!defect_of(4, tetrahedron, defect));
  CHECK(defect_of(4, {{0, 2, 1}, {0, 0, 3}}, defect) && defect.kind == Surface_defect::REPEATED_VERTEX &&
        defect.face == 1);
  Faces flipped = tetrahedron;
  flipped[2] = {0, 2, 3}; // now runs 0 -> 2 along edge (0, 2), as face 0 does
  CHECK(defect_of(4, flipped, defect) && defect.kind == Surface_defect::INCONSISTENT_ORIENTATION &&
        defect.a == 0 && defect.b == 2 &&
        ((defect.face == 0 && defect.other_face == 2) || (defect.face == 2 && defect.other_face == 0)));
  CHECK(defect.message(1).find("edge (1, 3)") != std::string::npos);
  const Faces fin = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}}; // edge (0, 1) on three faces
  CHECK(defect_of(5, fin, defect) && defect.kind == Surface_defect::EDGE_OF_MANY_FACES && defect.a == 0 &&
        defect.b == 1 && defect.faces_on_edge == 3);
  const Faces bow_tie = {{0, 1, 2}, {0, 3, 4}}; // vertex 0 between two fans
  CHECK(defect_of(5, bow_tie, defect) && defect.kind == Surface_defect::PINCHED_VERTEX && defect.a == 0 &&
        defect.face == 1);
  CHECK(defect.message(0) == "vertex 0 joins several fans of triangles: the surface is not manifold there");
}

int main(int argc, char** argv)
{
  const std::string data = argc > 1 ? argv[1] : "data";
  const Mesh elephant = read(data + "/meshes/elephant.off");
  check_surface("elephant", elephant);
  check_surface("fandisk", read(data + "/meshes/fandisk.off"));
  check_surface("hand", read(data + "/meshes/hand.off"));
  check_surface("open elephant", open_elephant(elephant));
  test_aspect_ratio_matches_cgal(elephant);
  Mesh fandisk = read(data + "/meshes/fandisk.off");
  CGAL::variational_optimize_surface_mesh(fandisk);
  test_other_face_graphs(data + "/meshes/fandisk.off", fandisk);
  test_deviation_is_bounded("elephant", elephant);
  test_deviation_is_bounded("fandisk", read(data + "/meshes/fandisk.off"));
  test_bad_input_is_rejected();
  return vmo_test::finish();
}
