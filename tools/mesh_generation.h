// SPDX-License-Identifier: GPL-3.0-or-later
// Making raw input meshes from closed surfaces: CGAL Mesh_3 without its
// optimizers, or TetGen's library. Shared by the vmo program, the tests and
// the benchmarks, so they all start from the same meshes.
#ifndef VMO_TOOLS_MESH_GENERATION_H
#define VMO_TOOLS_MESH_GENERATION_H

#include <CGAL/Variational_mesh_optimization/IO/c3t3_to_medit.h>
#include <CGAL/Variational_mesh_optimization/IO/medit.h>
#include <CGAL/Variational_mesh_optimization/internal/tetrahedral_boundary.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/version.h>
#if CGAL_VERSION_MAJOR >= 6
#include <CGAL/IO/polygon_mesh_io.h>
#else
#include <CGAL/Polygon_mesh_processing/IO/polygon_mesh_io.h>
#endif
#include <CGAL/Mesh_complex_3_in_triangulation_3.h>
#include <CGAL/Mesh_criteria_3.h>
#include <CGAL/Mesh_triangulation_3.h>
#include <CGAL/Polygon_mesh_processing/bbox.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/shape_predicates.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Polyhedral_mesh_domain_3.h>
#include <CGAL/Polyhedral_mesh_domain_with_features_3.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>
#include <CGAL/make_mesh_3.h>

#ifdef VMO_WITH_TETGEN
#define TETLIBRARY
#include <tetgen.h>
#endif

#include <cmath>
#include <array>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>
#include <cctype>

#include "surface_file_scan.h"

namespace vmo_tools {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Surface = CGAL::Surface_mesh<Kernel::Point_3>;
using Domain = CGAL::Polyhedral_mesh_domain_3<Surface, Kernel>;
using Tr = CGAL::Mesh_triangulation_3<Domain, CGAL::Default, CGAL::Sequential_tag>::type;
using C3T3 = CGAL::Mesh_complex_3_in_triangulation_3<Tr>;
using Criteria = CGAL::Mesh_criteria_3<Tr>;
using CGAL::Variational_mesh_optimization::IO::File_error;
using CGAL::Variational_mesh_optimization::IO::Medit_mesh;

inline bool read_surface(const std::string& file, Surface& sm)
{
#if CGAL_VERSION_MAJOR >= 6
  return CGAL::IO::read_polygon_mesh(file, sm);
#else
  return CGAL::Polygon_mesh_processing::IO::read_polygon_mesh(file, sm);
#endif
}

/// Closes every hole of `sm` with a triangulated patch; returns how many.
inline std::size_t fill_holes(Surface& sm)
{
  std::vector<Surface::Halfedge_index> borders;
  CGAL::Polygon_mesh_processing::extract_boundary_cycles(sm, std::back_inserter(borders));
  for(auto h : borders)
  {
    std::vector<Surface::Face_index> patch;
#if CGAL_VERSION_MAJOR >= 6
    CGAL::Polygon_mesh_processing::triangulate_hole(
      sm, h, CGAL::parameters::face_output_iterator(std::back_inserter(patch)));
#else
    CGAL::Polygon_mesh_processing::triangulate_hole(sm, h, std::back_inserter(patch));
#endif
  }
  return borders.size();
}

/// Reads a closed triangle surface; throws File_error saying what is wrong.
/// With `close_holes`, holes are filled first (CGAL's ChineseDragon-10kv.off
/// has two small ones).
inline Surface read_closed_surface(const std::string& file, bool close_holes = false)
{
  Surface sm;
  // CGAL's readers trust the file: it is scanned first.
  std::string ext = file.substr(file.find_last_of('.') == std::string::npos ? file.size() : file.find_last_of('.') + 1);
  for(char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  const Surface_text_lines lines = scan_surface_file(file, ext);
  if(lines.has_problem())
  {
    Surface_text_lines said = lines;
    said.problem = "cannot read a surface mesh: " + lines.problem;
    throw File_error(said.message(file));
  }
  if(!read_surface(file, sm) || sm.is_empty())
    throw File_error(file + ": cannot read a surface mesh (OFF, OBJ, PLY, STL; missing, malformed or empty file)");
  if(!CGAL::is_triangle_mesh(sm)) throw File_error(file + ": the surface has faces that are not triangles");
  if(close_holes) fill_holes(sm);
  if(!CGAL::is_closed(sm))
    throw File_error(file + ": the surface is not closed (it has border edges; vmo mesh --fill-holes closes them)");
  return sm;
}

/// The number of triangles of the surface whose vertices are collinear.
inline std::size_t degenerate_triangles(const Surface& sm)
{
  std::size_t n = 0;
  for(auto f : sm.faces()) n += CGAL::Polygon_mesh_processing::is_degenerate_triangle_face(f, sm) ? 1 : 0;
  return n;
}

/// The number of pairs of triangles of the surface that intersect (other
/// than along the edges and vertices they share).
inline std::size_t self_intersections(const Surface& sm)
{
  std::vector<std::pair<Surface::Face_index, Surface::Face_index>> crossing;
  CGAL::Polygon_mesh_processing::self_intersections(sm, std::back_inserter(crossing));
  return crossing.size();
}

inline double bounding_box_diagonal(const Surface& sm)
{
  const CGAL::Bbox_3 b = CGAL::Polygon_mesh_processing::bbox(sm);
  return std::sqrt(CGAL::square(b.xmax() - b.xmin()) + CGAL::square(b.ymax() - b.ymin()) +
                   CGAL::square(b.zmax() - b.zmin()));
}

/// The mean length of the surface's edges.
inline double mean_edge_length(const Surface& sm)
{
  double sum = 0;
  for(auto e : sm.edges())
    sum += std::sqrt(CGAL::to_double(CGAL::squared_distance(sm.point(sm.vertex(e, 0)), sm.point(sm.vertex(e, 1)))));
  return sm.number_of_edges() ? sum / double(sm.number_of_edges()) : 0;
}

/// The default element size: a thirtieth of the bounding-box diagonal
/// (about 10K tetrahedra on CGAL's hand sample).
inline double default_size(const Surface& sm) { return bounding_box_diagonal(sm) / 30; }

/// About how many tetrahedra `vmo mesh` makes of the closed surface `sm` at
/// element size `size`, from the enclosed volume: a Mesh_3 mesh at these
/// criteria has about 4.8 V / size^3 of them (measured at about 100K on
/// CGAL's hand, elephant and fandisk: 4.72, 4.83, 4.81), TetGen's about 1.8
/// times as many (hand: 8.85). A lower bound at small counts, where the
/// surface's refinement dominates; for telling a hopeless size in advance.
inline double expected_tetrahedra(const Surface& sm, double size, bool tetgen)
{
  const double volume = std::abs(CGAL::to_double(CGAL::Polygon_mesh_processing::volume(sm)));
  return (tetgen ? 8.8 : 4.8) * volume / (size * size * size);
}

/// Peak memory of `vmo mesh` per tetrahedron made, in bytes (Mesh_3 on the
/// hand: 50 MB for 100K tetrahedra, 1.5 GB for 3.9M).
constexpr double mesh_bytes_per_tetrahedron = 400;

/// Mesh_3 with its refinement criteria only: no ODT, Lloyd, perturbation or
/// exudation, so the result is the "raw" mesh optimizers start from.
/// Mesh_3 is deterministic: the same surface and size give the same mesh.
inline void make_raw_mesh_3(const Surface& sm, double size, C3T3& c3t3)
{
  Domain domain(sm);
  namespace P = CGAL::parameters;
#if CGAL_VERSION_MAJOR >= 6
  Criteria criteria(P::facet_angle(25).facet_size(size).facet_distance(size / 10).cell_radius_edge_ratio(3).cell_size(size));
  c3t3 = CGAL::make_mesh_3<C3T3>(domain, criteria, P::no_perturb().no_exude().no_odt().no_lloyd());
#else
  Criteria criteria(P::facet_angle = 25, P::facet_size = size, P::facet_distance = size / 10,
                    P::cell_radius_edge_ratio = 3, P::cell_size = size);
  c3t3 = CGAL::make_mesh_3<C3T3>(domain, criteria, P::no_perturb(), P::no_exude(), P::no_odt(), P::no_lloyd());
#endif
}

inline Medit_mesh raw_mesh_3(const Surface& sm, double size)
{
  C3T3 c3t3;
  make_raw_mesh_3(sm, size, c3t3);
  return CGAL::Variational_mesh_optimization::IO::c3t3_to_medit(c3t3);
}

// Domains with sharp features (CGAL's detect_features at 60 degrees): the
// mesh protects them, so it has curves (edges in the complex) and corners.
using Feature_domain = CGAL::Polyhedral_mesh_domain_with_features_3<Kernel, Surface>;
using Feature_tr = CGAL::Mesh_triangulation_3<Feature_domain, CGAL::Default, CGAL::Sequential_tag>::type;
using Feature_c3t3 = CGAL::Mesh_complex_3_in_triangulation_3<Feature_tr, Feature_domain::Corner_index,
                                                              Feature_domain::Curve_index>;

inline void make_raw_mesh_3_with_features(const Surface& sm, double size, Feature_c3t3& c3t3)
{
  Feature_domain domain(sm);
  domain.detect_features(60);
  namespace P = CGAL::parameters;
  using Feature_criteria = CGAL::Mesh_criteria_3<Feature_tr>;
#if CGAL_VERSION_MAJOR >= 6
  Feature_criteria criteria(P::edge_size(size).facet_angle(25).facet_size(size).facet_distance(size / 10)
                              .cell_radius_edge_ratio(3).cell_size(size));
  c3t3 = CGAL::make_mesh_3<Feature_c3t3>(domain, criteria, P::no_perturb().no_exude().no_odt().no_lloyd());
#else
  Feature_criteria criteria(P::edge_size = size, P::facet_angle = 25, P::facet_size = size,
                            P::facet_distance = size / 10, P::cell_radius_edge_ratio = 3, P::cell_size = size);
  c3t3 = CGAL::make_mesh_3<Feature_c3t3>(domain, criteria, P::no_perturb(), P::no_exude(), P::no_odt(), P::no_lloyd());
#endif
}

inline Medit_mesh raw_mesh_3_with_features(const Surface& sm, double size)
{
  Feature_c3t3 c3t3;
  make_raw_mesh_3_with_features(sm, size, c3t3);
  return CGAL::Variational_mesh_optimization::IO::c3t3_to_medit(c3t3);
}

#ifdef VMO_WITH_TETGEN
/// Which points TetGen may add to the surface's.
enum class Tetgen_points
{
  FOR_QUALITY,  ///< inside and on the surface, for a radius-edge bound of 1.4 and the volume bound of `size`
  SURFACE_ONLY  ///< none: every vertex is a vertex of the surface (a mesh with no interior vertex)
};

/// TetGen's mesh of the inside of `sm`. With `keep_surface` (TetGen's Y
/// switch) the surface triangles are kept as they are; without, TetGen
/// refines them too (for a cube given by 12 triangles). `name` starts the
/// error messages.
inline Medit_mesh tetgen_mesh(const Surface& sm, double size, bool keep_surface = true,
                              const std::string& name = "the surface", Tetgen_points points = Tetgen_points::FOR_QUALITY)
{
  // TetGen 1.5 throws on a degenerate triangle or a self-intersecting
  // surface, then crashes freeing its memory while the exception unwinds:
  // refuse such a surface first.
  const std::string instead = "; TetGen cannot mesh it (vmo mesh without --tetgen uses Mesh_3)";
  if(const std::size_t flat = degenerate_triangles(sm))
    throw File_error(name + ": the surface has " + std::to_string(flat) +
                     (flat == 1 ? " degenerate triangle" : " degenerate triangles") + " (collinear vertices)" + instead);
  if(const std::size_t crossing = self_intersections(sm))
    throw File_error(name + ": the surface intersects itself (" + std::to_string(crossing) +
                     (crossing == 1 ? " pair of triangles)" : " pairs of triangles)") + instead);
  tetgenio in, out;
  in.firstnumber = 0;
  in.numberofpoints = int(sm.number_of_vertices());
  in.pointlist = new REAL[3 * in.numberofpoints];
  std::vector<int> id(sm.number_of_vertices());
  int i = 0;
  for(auto v : sm.vertices())
  {
    id[v] = i;
    const auto& p = sm.point(v);
    in.pointlist[3 * i] = p.x();
    in.pointlist[3 * i + 1] = p.y();
    in.pointlist[3 * i + 2] = p.z();
    ++i;
  }
  in.numberoffacets = int(sm.number_of_faces());
  in.facetlist = new tetgenio::facet[in.numberoffacets];
  in.facetmarkerlist = new int[in.numberoffacets];
  int f = 0;
  for(auto face : sm.faces())
  {
    tetgenio::facet& fc = in.facetlist[f];
    fc.numberofpolygons = 1;
    fc.polygonlist = new tetgenio::polygon[1];
    fc.numberofholes = 0;
    fc.holelist = nullptr;
    tetgenio::polygon& poly = fc.polygonlist[0];
    poly.numberofvertices = 3;
    poly.vertexlist = new int[3];
    int k = 0;
    for(auto v : CGAL::vertices_around_face(sm.halfedge(face), sm)) poly.vertexlist[k++] = id[v];
    in.facetmarkerlist[f] = 1;
    ++f;
  }
  const double volume = size * size * size / (6 * std::sqrt(2.0));
  char bound[64];
  std::snprintf(bound, sizeof bound, "%.6g", volume); // std::to_string would keep 6 decimals only
  std::string switches = std::string(points == Tetgen_points::FOR_QUALITY ? std::string("pq1.4a") + bound : "p") +
                         (keep_surface ? "QY" : "Q");
  std::vector<char> sw(switches.begin(), switches.end());
  sw.push_back('\0');
  try { tetrahedralize(sw.data(), &in, &out); }
  catch(...) { throw File_error(name + ": TetGen failed on this surface (not watertight?)"); }
  Medit_mesh m;
  for(int v = 0; v < out.numberofpoints; ++v)
  {
    m.vertices.push_back({out.pointlist[3 * v], out.pointlist[3 * v + 1], out.pointlist[3 * v + 2]});
    m.vertex_references.push_back(0);
  }
  for(int t = 0; t < out.numberoftetrahedra; ++t)
  {
    std::array<int, 4> c;
    for(int k = 0; k < 4; ++k) c[k] = out.tetrahedronlist[4 * t + k];
    m.tetrahedra.push_back(c);
    m.tetrahedron_references.push_back(1);
  }
  for(int t = 0; t < out.numberoftrifaces; ++t)
  {
    m.triangles.push_back({out.trifacelist[3 * t], out.trifacelist[3 * t + 1], out.trifacelist[3 * t + 2]});
    m.triangle_references.push_back(out.trifacemarkerlist ? out.trifacemarkerlist[t] : 1);
  }
  m.sections = {{"Vertices", ""}, {"Triangles", ""}, {"Tetrahedra", ""}};
  return m;
}
#endif

/// Makes the tetrahedra of a generated mesh positively oriented.
inline void orient_positively(Medit_mesh& m)
{
  using P = Kernel::Point_3;
  for(auto& c : m.tetrahedra)
  {
    P p[4];
    for(int k = 0; k < 4; ++k) p[k] = P(m.vertices[c[k]][0], m.vertices[c[k]][1], m.vertices[c[k]][2]);
    if(CGAL::orientation(p[0], p[1], p[2], p[3]) == CGAL::NEGATIVE) std::swap(c[2], c[3]);
  }
}

/// The boundary of a MEDIT tetrahedral mesh as a surface, oriented outwards.
inline Surface boundary_surface(Medit_mesh m)
{
  orient_positively(m);
  std::vector<std::array<std::uint32_t, 4>> tets(m.tetrahedra.size());
  for(std::size_t t = 0; t < tets.size(); ++t)
    for(int k = 0; k < 4; ++k) tets[t][k] = std::uint32_t(m.tetrahedra[t][k]);
  Surface sm;
  std::map<std::uint32_t, Surface::Vertex_index> id;
  auto vertex = [&](std::uint32_t v) {
    auto it = id.find(v);
    if(it == id.end())
      it = id.emplace(v, sm.add_vertex(Kernel::Point_3(m.vertices[v][0], m.vertices[v][1], m.vertices[v][2]))).first;
    return it->second;
  };
  for(const auto& f : CGAL::Variational_mesh_optimization::internal::boundary_faces(tets))
    if(sm.add_face(vertex(f[0]), vertex(f[1]), vertex(f[2])) == Surface::null_face())
      throw File_error("the boundary of the tetrahedral mesh is not a manifold surface");
  return sm;
}

} // namespace vmo_tools

#endif
