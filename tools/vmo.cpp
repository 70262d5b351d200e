// SPDX-License-Identifier: GPL-3.0-or-later
// vmo: the command-line front end of the variational mesh optimizer.
//   vmo optimize IN -o OUT [options]   improve a MEDIT tetrahedral mesh, or a
//                                      triangle surface (OFF, OBJ, PLY, STL, MEDIT)
//   vmo quality IN [--json]            print its quality measures
//   vmo mesh SURFACE.off -o OUT.mesh [--size H] [--tetgen | --features]   make a raw mesh to improve
//   vmo demo [DIR]                                the main job on CGAL's hand sample
#include "mesh_generation.h"
#include "surface_commands.h"

#include <CGAL/Variational_mesh_optimization/IO/medit.h>
#include <CGAL/Variational_mesh_optimization/optimize_tetrahedral_mesh.h>
#include <CGAL/Variational_mesh_optimization/tetrahedral_mesh_quality.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/global_control.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

namespace VMO = CGAL::Variational_mesh_optimization;
using VMO::IO::File_error;
using VMO::IO::Medit_mesh;

namespace {

struct Usage_error : std::runtime_error
{
  using std::runtime_error::runtime_error;
};

const char* usage_text =
  "usage:\n"
  "  vmo optimize IN -o OUT [--conformal | --isometric | --mu M] [--iterations N]\n"
  "               [--time-limit S] [--fixed-boundary] [--feature-angle A] [--no-projection]\n"
  "               [--surface-tolerance D] [--volume-tolerance F] [--deviation-tolerance F]\n"
  "               [--sizing neighbours|uniform|H] [--remove-caps A] [--threads T]\n"
  "               [--report REPORT.json]\n"
  "  vmo quality IN [--json]\n"
  "  vmo mesh SURFACE.off -o OUT.mesh [--size H] [--tetgen | --features] [--fill-holes]\n"
  "  vmo demo [DIR]\n"
  "Tetrahedral meshes are ASCII MEDIT files. By default boundary vertices slide on\n"
  "the input boundary: patches from the references of the Triangles and edges\n"
  "sharper than the feature angle (default 60 degrees), feature curves from patch\n"
  "borders and the Edges section; Corners and RequiredVertices stay. Vertices where\n"
  "the boundary is sharp but no feature edge passes, and the ends, turns and\n"
  "branches of sharp edges found by the angle alone within one patch, slide too,\n"
  "their faces kept within --deviation-tolerance (default 0.05 of the mean edge\n"
  "length) of the input.\n"
  "--fixed-boundary keeps every boundary vertex in place. --volume-tolerance is\n"
  "for tetrahedral meshes only.\n"
  "Connectivity is kept, unless --remove-caps A: then, after the iterations,\n"
  "tetrahedra with two faces on the boundary and an angle of A degrees or more\n"
  "at their common edge (flat caps, which no move along the surface opens) are\n"
  "removed, the Triangles updated, and the iterations run again.\n"
  "Triangle surfaces are .off, .obj, .ply, .stl files, or MEDIT files with\n"
  "Triangles and no Tetrahedra; OUT's extension sets its format. Vertices slide on\n"
  "the input surface, features (sharp, border and marked edges) slide along\n"
  "themselves; --fixed-boundary keeps the border of an open surface;\n"
  "--deviation-tolerance (default 0.05 of the mean edge length) bounds how far the\n"
  "result may leave the input where the surface bends.\n";

// ---------------------------------------------------------------- input

struct Tetrahedral_input
{
  Medit_mesh mesh;
  std::vector<std::array<int, 4>> tets; // positively oriented (CGAL's sense)
  bool flipped = false;                 // the file's tetrahedra are all negatively oriented
};

// Accepts either orientation convention as long as it is consistent; a flat
// tetrahedron, one oriented against all the others, a tetrahedron given
// twice, a face of more than two tetrahedra or two tetrahedra on the same
// side of their common face is an error.
Tetrahedral_input read_tetrahedral_mesh(const std::string& file, Medit_mesh mesh)
{
  Tetrahedral_input in;
  in.mesh = std::move(mesh);
  const Medit_mesh& m = in.mesh;
  if(m.tetrahedra.empty()) throw File_error(file + ": the mesh has no tetrahedra");
  std::vector<int> sign(m.tetrahedra.size());
  std::size_t positive = 0, negative = 0;
  using P = vmo_tools::Kernel::Point_3;
  for(std::size_t t = 0; t < m.tetrahedra.size(); ++t)
  {
    const auto& c = m.tetrahedra[t];
    P p[4];
    for(int k = 0; k < 4; ++k) p[k] = P(m.vertices[c[k]][0], m.vertices[c[k]][1], m.vertices[c[k]][2]);
    const CGAL::Orientation o = CGAL::orientation(p[0], p[1], p[2], p[3]);
    if(o == CGAL::COPLANAR)
      throw File_error(file + ":" + std::to_string(m.tetrahedron_lines[t]) + ": tetrahedron " + std::to_string(t + 1) +
                       " is flat (its four vertices are coplanar)");
    sign[t] = (o == CGAL::POSITIVE) ? 1 : -1;
    (o == CGAL::POSITIVE ? positive : negative) += 1;
  }
  if(positive && negative)
  {
    const int minority = positive < negative ? 1 : -1;
    for(std::size_t t = 0; t < sign.size(); ++t)
      if(sign[t] == minority)
        throw File_error(file + ":" + std::to_string(m.tetrahedron_lines[t]) + ": tetrahedron " + std::to_string(t + 1) +
                         " is inverted (" + std::to_string(std::min(positive, negative)) + " of " +
                         std::to_string(sign.size()) + " tetrahedra are oriented against the others)");
  }
  in.flipped = negative > 0;
  in.tets = m.tetrahedra;
  if(in.flipped)
    for(auto& t : in.tets) std::swap(t[2], t[3]);
  VMO::internal::Misplaced_face bad;
  if(VMO::internal::find_misplaced_face(in.tets, bad))
  {
    auto tet = [&](std::uint32_t t) { return std::to_string(t + 1) + " (line " + std::to_string(m.tetrahedron_lines[t]) + ")"; };
    const std::string where = file + ":" + std::to_string(m.tetrahedron_lines[bad.second_tet]) + ": ";
    const std::string pair = "tetrahedra " + tet(bad.first_tet) + " and " + tet(bad.second_tet);
    const std::string face = "face " + std::to_string(bad.vertices[0] + 1) + " " + std::to_string(bad.vertices[1] + 1) + " " +
                             std::to_string(bad.vertices[2] + 1);
    switch(bad.kind)
    {
    case VMO::internal::Misplaced_face::REPEATED_TETRAHEDRON: throw File_error(where + pair + " have the same vertices");
    case VMO::internal::Misplaced_face::SHARED_BY_MORE_THAN_TWO:
      throw File_error(where + face + " is shared by " + std::to_string(bad.tetrahedra) + " tetrahedra, among them " +
                       tet(bad.first_tet) + " and " + tet(bad.second_tet));
    default: throw File_error(where + pair + " overlap: both lie on the same side of their " + face);
    }
  }
  return in;
}

// A surface file, or a MEDIT file with triangles and no tetrahedra.
bool holds_surface(const std::string& file, Medit_mesh& medit)
{
  if(vmo_tools::is_polygon_file(file)) return true;
  medit = VMO::IO::read_medit(file);
  return medit.tetrahedra.empty() && !medit.triangles.empty();
}

// ---------------------------------------------------------------- output

std::string json_quality(const VMO::Tetrahedral_mesh_quality& q)
{
  std::ostringstream o;
  o.precision(10);
  o << "{\"tetrahedra\": " << q.number_of_tetrahedra << ", \"min_dihedral_angle\": " << q.min_dihedral_angle
    << ", \"max_dihedral_angle\": " << q.max_dihedral_angle
    << ", \"tetrahedra_min_dihedral_below_10\": " << q.tetrahedra_with_min_angle_below_10
    << ", \"tetrahedra_max_dihedral_above_170\": " << q.tetrahedra_with_max_angle_above_170
    << ", \"min_radius_ratio\": " << q.min_radius_ratio << ", \"mean_radius_ratio\": " << q.mean_radius_ratio
    << ", \"max_inverse_mean_ratio\": " << q.max_inverse_mean_ratio
    << ", \"mean_inverse_mean_ratio\": " << q.mean_inverse_mean_ratio << ", \"volume_ratio\": " << q.volume_ratio
    << ", \"inverted_or_flat\": " << q.inverted_or_flat << ", \"dihedral_histogram_10_degree_bins\": [";
  for(std::size_t i = 0; i < q.dihedral_histogram.size(); ++i) o << (i ? ", " : "") << q.dihedral_histogram[i];
  o << "]}";
  return vmo_tools::json_with_null_for_non_finite(o.str());
}

void print_quality(std::ostream& out, const VMO::Tetrahedral_mesh_quality& q)
{
  char line[256];
  std::snprintf(line, sizeof line,
                "tetrahedra          %zu\nmin dihedral angle  %.3f\nmax dihedral angle  %.3f\n"
                "min dihedral < 10   %zu\nmax dihedral > 170  %zu\nmin radius ratio    %.4f\n",
                q.number_of_tetrahedra, q.min_dihedral_angle, q.max_dihedral_angle,
                q.tetrahedra_with_min_angle_below_10, q.tetrahedra_with_max_angle_above_170, q.min_radius_ratio);
  out << line;
  std::snprintf(line, sizeof line,
                "mean radius ratio   %.4f\nmax inv. mean ratio %.4g\nmean inv. mean ratio %.4f\nvolume ratio        %.4g\n"
                "inverted or flat    %zu\n",
                q.mean_radius_ratio, q.max_inverse_mean_ratio, q.mean_inverse_mean_ratio, q.volume_ratio,
                q.inverted_or_flat);
  out << line << "dihedral histogram (10-degree bins):";
  for(std::size_t c : q.dihedral_histogram) out << ' ' << c;
  out << '\n';
}

void write_text_atomically(const std::string& file, const std::string& text)
{
  VMO::IO::write_output(file, [&](std::ostream& out) { out << text; });
}

const char* code_name(CGAL::Mesh_optimization_return_code c)
{
  switch(c)
  {
  case CGAL::BOUND_REACHED: return "BOUND_REACHED";
  case CGAL::TIME_LIMIT_REACHED: return "TIME_LIMIT_REACHED";
  case CGAL::CANT_IMPROVE_ANYMORE: return "CANT_IMPROVE_ANYMORE";
  case CGAL::CONVERGENCE_REACHED: return "CONVERGENCE_REACHED";
  case CGAL::MAX_ITERATION_NUMBER_REACHED: return "MAX_ITERATION_NUMBER_REACHED";
  case CGAL::ALL_VERTICES_FROZEN: return "ALL_VERTICES_FROZEN";
  default: return "MESH_OPTIMIZATION_UNKNOWN_ERROR";
  }
}

// ---------------------------------------------------------------- optimize

// One line of progress per iteration on stderr, rewritten in place.
std::function<bool(const VMO::Iteration_report&)> progress_callback(int iterations, bool progress)
{
  return [iterations, progress](const VMO::Iteration_report& it) {
    if(progress)
    {
      std::fprintf(stderr, "\riteration %d/%d  min %.2f  max %.2f  moved %zu  %.1fs   ", it.iteration, iterations,
                   it.min_angle, it.max_angle, it.moved_vertices, it.seconds);
      std::fflush(stderr);
    }
    return true;
  };
}

struct Optimize_options
{
  std::string input, output, report;
  double mu = 1.0;
  int iterations = 10;
  double time_limit = 0;
  int threads = 0;
  bool fixed_boundary = false;
  bool project = true;
  double feature_angle = 60;
  double surface_tolerance = 0;   // absolute distance
  double volume_tolerance = 1e-3; // relative
  double deviation_tolerance = 0.05; // fraction of the mean edge length of the input boundary
  std::string sizing = "neighbours"; // or "uniform", or an edge length
  double remove_caps = 0; // degrees; 0: connectivity kept
  // --time-limit counts from here: the input has been read (set when it is).
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  // What is left of --time-limit for the optimizer (0: no limit); a little
  // more than nothing when it has passed, so that the optimizer stops at once.
  double time_left() const
  {
    if(time_limit <= 0) return 0;
    const double spent = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return std::max(time_limit - spent, 1e-9);
  }
};

// "3 iterations (MAX_ITERATION_NUMBER_REACHED)", or what the time limit cut.
std::string iterations_summary(const VMO::Optimization_result& result, const char* code)
{
  if(result.time_limit_in_set_up) return "time limit reached in the set-up, no vertex moved (" + std::string(code) + ")";
  const int n = std::max(0, int(result.history.size()) - 1);
  return std::to_string(n) + (n == 1 ? " iteration (" : " iterations (") + code + ")";
}

struct Optimize_outcome
{
  VMO::Tetrahedral_mesh_quality before, after, before_movable, after_movable;
  VMO::Optimization_result result;
  std::size_t caps = 0; // tetrahedra with two or more faces on the boundary
  std::size_t tetrahedra_before = 0;
  double diagonal = 0;  // of the bounding box
  double seconds = 0;
};

// Tetrahedra with two or more boundary faces: with the boundary kept on the
// input surface, their shape is set by the surface, not by vertex motion.
std::size_t count_caps(const std::vector<std::array<int, 4>>& tets)
{
  std::vector<std::array<std::uint32_t, 4>> t(tets.size());
  for(std::size_t i = 0; i < tets.size(); ++i)
    for(int k = 0; k < 4; ++k) t[i][k] = std::uint32_t(tets[i][k]);
  return VMO::internal::cap_elements(t, t.size(), VMO::internal::boundary_faces(t)).size();
}

// The vertices of elements vmo does not optimize (the hexahedra of a mixed
// mesh, second-order nodes) stay, or those elements could be turned inside
// out unseen; says so on stderr.
void keep_vertices_of_other_elements(const Medit_mesh& mesh, const std::string& file, std::vector<char>& constrained)
{
  std::vector<std::string> names;
  const std::vector<int> kept = VMO::IO::vertices_of_other_elements(mesh, file, &names);
  if(kept.empty()) return;
  for(int v : kept) constrained[v] = 1;
  std::string list;
  for(std::size_t i = 0; i < names.size(); ++i) list += (i ? (i + 1 == names.size() ? " and " : ", ") : "") + names[i];
  std::fprintf(stderr, "vmo optimize: %s: the %zu vertices of its %s stay (only tetrahedra and triangles are optimized)\n",
               file.c_str(), kept.size(), list.c_str());
}

// Runs the optimizer on an oriented mesh in place; reports quality on all
// tetrahedra and on those with a vertex off the boundary.
// With --remove-caps: the tetrahedra the optimizer took out leave the mesh,
// and its Triangles follow (see VMO::internal::boundary_without_caps).
void remove_tetrahedra(Medit_mesh& mesh, std::vector<std::array<int, 4>>& tets, const std::vector<std::size_t>& removed)
{
  if(removed.empty()) return;
  std::vector<std::array<std::uint32_t, 3>> faces(mesh.triangles.size());
  std::vector<long long> labels(mesh.triangles.size());
  for(std::size_t i = 0; i < faces.size(); ++i)
  {
    for(int k = 0; k < 3; ++k) faces[i][k] = std::uint32_t(mesh.triangles[i][k]);
    labels[i] = mesh.triangle_references[i];
  }
  VMO::internal::boundary_without_caps(tets, removed, faces, labels);
  mesh.triangles.resize(faces.size());
  mesh.triangle_references.resize(faces.size());
  for(std::size_t i = 0; i < faces.size(); ++i)
  {
    for(int k = 0; k < 3; ++k) mesh.triangles[i][k] = int(faces[i][k]);
    mesh.triangle_references[i] = int(labels[i]);
  }
  mesh.triangle_lines.clear(); // the file's lines no longer match
  std::vector<char> gone(tets.size(), 0);
  for(std::size_t t : removed) gone[t] = 1;
  std::size_t m = 0;
  for(std::size_t t = 0; t < tets.size(); ++t)
    if(!gone[t])
    {
      tets[m] = tets[t];
      mesh.tetrahedra[m] = mesh.tetrahedra[t];
      mesh.tetrahedron_references[m] = mesh.tetrahedron_references[t];
      if(t < mesh.tetrahedron_lines.size()) mesh.tetrahedron_lines[m] = mesh.tetrahedron_lines[t];
      ++m;
    }
  tets.resize(m);
  mesh.tetrahedra.resize(m);
  mesh.tetrahedron_references.resize(m);
  if(mesh.tetrahedron_lines.size() > m) mesh.tetrahedron_lines.resize(m);
}

// Quality on the tetrahedra with a vertex off the boundary.
VMO::Tetrahedral_mesh_quality movable_quality(const Medit_mesh& mesh, const std::vector<std::array<int, 4>>& tets)
{
  const std::vector<bool> boundary = VMO::boundary_vertices(mesh.vertices.size(), tets);
  std::vector<char> movable(tets.size(), 0);
  for(std::size_t t = 0; t < tets.size(); ++t)
    for(int v : tets[t])
      if(!boundary[v]) movable[t] = 1;
  return VMO::tetrahedral_mesh_quality(mesh.vertices, tets, [&](std::size_t t) { return movable[t] != 0; });
}

Optimize_outcome optimize_in_place(Medit_mesh& mesh, std::vector<std::array<int, 4>>& tets,
                                   const Optimize_options& o, bool progress)
{
  Optimize_outcome r;
  r.tetrahedra_before = tets.size();
  r.before = VMO::tetrahedral_mesh_quality(mesh.vertices, tets);
  r.before_movable = movable_quality(mesh, tets);
  r.caps = count_caps(tets);
  r.diagonal = vmo_tools::diagonal_of(mesh.vertices);

  // What the file says about the boundary: triangle references (patches),
  // edges (feature curves), tetrahedron references (subdomains), corners.
  std::vector<std::array<int, 4>> triangles(mesh.triangles.size());
  for(std::size_t i = 0; i < triangles.size(); ++i)
    triangles[i] = {mesh.triangles[i][0], mesh.triangles[i][1], mesh.triangles[i][2], mesh.triangle_references[i]};
  std::vector<std::array<int, 3>> edges(mesh.edges.size());
  for(std::size_t i = 0; i < edges.size(); ++i) edges[i] = {mesh.edges[i][0], mesh.edges[i][1], mesh.edge_references[i]};
  std::vector<char> constrained(mesh.vertices.size(), 0);
  for(int v : mesh.corners) constrained[v] = 1;
  for(int v : mesh.required_vertices) constrained[v] = 1;
  keep_vertices_of_other_elements(mesh, o.input, constrained);

  const auto callback = progress_callback(o.iterations, progress);
  auto np = VMO::parameters::mu(o.mu)
              .fixed_boundary(o.fixed_boundary)
              .feature_angle(o.feature_angle)
              .boundary_triangles(std::cref(triangles))
              .feature_edges(std::cref(edges))
              .tetrahedron_subdomains(std::cref(mesh.tetrahedron_references))
              .surface_tolerance(o.surface_tolerance)
              .volume_tolerance(o.volume_tolerance)
              .deviation_tolerance(o.deviation_tolerance)
              .remove_boundary_caps(o.remove_caps)
              .iteration_callback(callback)
              .number_of_iterations(o.iterations)
              .maximum_running_time(o.time_left())
              .do_project(o.project)
              .vertex_is_constrained_map(CGAL::make_property_map(constrained));
  const auto start = std::chrono::steady_clock::now();
  if(o.sizing == "neighbours") r.result = VMO::optimize_tetrahedral_mesh(mesh.vertices, tets, np);
  else if(o.sizing == "uniform")
    r.result = VMO::optimize_tetrahedral_mesh(mesh.vertices, tets, VMO::parameters::sizing_field(VMO::Uniform_size(), np));
  else
    r.result = VMO::optimize_tetrahedral_mesh(mesh.vertices, tets, VMO::parameters::sizing_field(std::stod(o.sizing), np));
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if(progress) std::fprintf(stderr, "\n");
  remove_tetrahedra(mesh, tets, r.result.removed_caps);
  r.after = VMO::tetrahedral_mesh_quality(mesh.vertices, tets);
  r.after_movable = movable_quality(mesh, tets);
  return r;
}

std::string json_report(const Optimize_options& o, const Optimize_outcome& r)
{
  std::ostringstream j;
  j.precision(10);
  const auto& res = r.result;
  j << "{\n  \"input\": " << vmo_tools::json_string(o.input) << ",\n  \"output\": " << vmo_tools::json_string(o.output)
    << ",\n  \"mu\": " << o.mu
    << ",\n  \"iterations_requested\": " << o.iterations << ",\n  \"fixed_boundary\": "
    << (o.fixed_boundary ? "true" : "false") << ",\n  \"projection\": " << (o.project ? "true" : "false")
    << ",\n  \"feature_angle\": " << o.feature_angle << ",\n  \"surface_tolerance\": " << o.surface_tolerance
    << ",\n  \"volume_tolerance\": " << o.volume_tolerance
    << ",\n  \"deviation_tolerance\": " << o.deviation_tolerance << ",\n  \"sizing\": \"" << o.sizing
    << "\",\n  \"return_code\": \"" << code_name(res.code)
    << "\",\n  \"time_limit_in_set_up\": " << (res.time_limit_in_set_up ? "true" : "false") << ",\n  \"seconds\": " << r.seconds
    << ",\n  \"vertices\": {\"free\": " << res.free_vertices << ", \"surface\": " << res.surface_vertices
    << ", \"curve\": " << res.curve_vertices << ", \"fixed\": " << res.fixed_vertices << "}"
    << ",\n  \"caps\": " << r.caps << ",\n  \"caps_kept_flat\": " << res.caps_kept_flat
    << ",\n  \"remove_caps\": " << o.remove_caps << ",\n  \"removed_caps\": " << res.removed_caps.size()
    << ",\n  \"bounding_box_diagonal\": " << r.diagonal
    << ",\n  \"max_distance_to_input_boundary\": " << res.max_distance_to_input_boundary
    << ",\n  \"max_distance_to_input_boundary_relative\": "
    << (r.diagonal > 0 ? res.max_distance_to_input_boundary / r.diagonal : 0.0)
    << ",\n  \"max_relative_volume_change\": " << res.max_relative_volume_change() << ",\n  \"subdomain_volumes\": [";
  for(std::size_t i = 0; i < res.subdomain_volumes.size(); ++i)
  {
    const auto& s = res.subdomain_volumes[i];
    j << (i ? ", " : "") << "{\"reference\": " << s.label << ", \"before\": " << s.before << ", \"after\": " << s.after
      << "}";
  }
  j << "],\n  \"before\": " << json_quality(r.before) << ",\n  \"after\": " << json_quality(r.after)
    << ",\n  \"before_movable\": " << json_quality(r.before_movable)
    << ",\n  \"after_movable\": " << json_quality(r.after_movable) << ",\n  \"history\": [";
  for(std::size_t i = 0; i < res.history.size(); ++i)
  {
    const auto& h = res.history[i];
    j << (i ? ",\n    " : "\n    ") << "{\"iteration\": " << h.iteration << ", \"energy\": " << h.energy
      << ", \"min_dihedral_angle\": " << h.min_angle << ", \"max_dihedral_angle\": " << h.max_angle
      << ", \"moved_vertices\": " << h.moved_vertices << ", \"seconds\": " << h.seconds << "}";
  }
  j << "\n  ]\n}\n";
  return vmo_tools::json_with_null_for_non_finite(j.str());
}

// The files a command writes must not overwrite its input nor each other,
// under any spelling (a symbolic link, "./x", a hard link), and must be
// writable kinds of file (not a directory); checked before any work.
// Devices and pipes (-o /dev/null) may be named more than once.
void check_output_paths(const std::string& input, const std::vector<std::pair<std::string, std::string>>& outputs)
{
  for(std::size_t i = 0; i < outputs.size(); ++i)
  {
    const auto& [role, file] = outputs[i];
    if(file.empty()) throw Usage_error(role == "output" ? "missing -o OUT" : "missing " + role);
    if(file == input || VMO::IO::same_file(input, file))
      throw Usage_error("the " + role + " '" + file + "' would overwrite the input; choose another name");
    const bool stream = VMO::IO::output_target(file) == VMO::IO::Output_target::STREAM;
    for(std::size_t j = 0; j < i; ++j)
      if(!stream && (file == outputs[j].second || VMO::IO::same_file(file, outputs[j].second)))
        throw Usage_error("the " + role + " '" + file + "' and the " + outputs[j].first + " '" + outputs[j].second +
                          "' are the same file; choose another name");
  }
}

// Tetrahedral meshes are written as ASCII MEDIT whatever OUT is called:
// refuse a name that promises another format rather than fill it with MEDIT
// text. Surfaces take their format from the name, but not binary MEDIT.
void check_output_format(const std::string& output, bool tetrahedral)
{
  const std::string e = vmo_tools::lower_extension(output);
  if(e == "meshb")
    throw Usage_error("'" + output + "': binary MEDIT files (.meshb) are not written; name the output .mesh (ASCII MEDIT)");
  if(tetrahedral && (vmo_tools::is_polygon_file(output) || e == "vtk" || e == "vtu" || e == "msh"))
    throw Usage_error("'" + output + "': tetrahedral meshes are written as ASCII MEDIT files; name the output .mesh");
}

double parse_number(const std::string& option, const std::string& value)
{
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if(value.empty() || *end != '\0' || !std::isfinite(v))
    throw Usage_error("option " + option + " expects a number, got '" + value + "'");
  return v;
}

int parse_integer(const std::string& option, const std::string& value)
{
  char* end = nullptr;
  const long v = std::strtol(value.c_str(), &end, 10);
  if(value.empty() || *end != '\0' || v < 0 || v > 1000000000)
    throw Usage_error("option " + option + " expects a non-negative integer, got '" + value + "'");
  return int(v);
}

struct Arguments
{
  std::vector<std::string> a;
  std::size_t i = 0;
  bool more() const { return i < a.size(); }
  std::string next() { return a[i++]; }
  std::string value(const std::string& option)
  {
    if(!more()) throw Usage_error("option " + option + " needs a value");
    return next();
  }
};

// vmo optimize on a triangle surface.
int optimize_surface(Optimize_options o, bool progress)
{
  vmo_tools::Surface_input s = vmo_tools::read_surface_input(o.input);
  o.start = std::chrono::steady_clock::now();
  const std::vector<std::array<double, 3>> start = s.points;
  const VMO::Triangle_mesh_quality before = VMO::triangle_mesh_quality(s.points, s.triangles);
  // A MEDIT surface's references: patches, feature edges, corners.
  std::vector<int> patches;
  std::vector<std::array<int, 3>> edges;
  std::vector<char> constrained(s.points.size(), 0);
  if(s.medit)
  {
    patches = s.mesh.triangle_references;
    for(std::size_t i = 0; i < s.mesh.edges.size(); ++i)
      edges.push_back({s.mesh.edges[i][0], s.mesh.edges[i][1], s.mesh.edge_references[i]});
    for(int v : s.mesh.corners) constrained[v] = 1;
    for(int v : s.mesh.required_vertices) constrained[v] = 1;
    keep_vertices_of_other_elements(s.mesh, o.input, constrained);
  }
  else patches.assign(s.triangles.size(), 0);
  const auto callback = progress_callback(o.iterations, progress);
  auto np = VMO::parameters::mu(o.mu)
              .fixed_boundary(o.fixed_boundary)
              .feature_angle(o.feature_angle)
              .triangle_patches(std::cref(patches))
              .feature_edges(std::cref(edges))
              .surface_tolerance(o.surface_tolerance)
              .deviation_tolerance(o.deviation_tolerance)
              .iteration_callback(callback)
              .number_of_iterations(o.iterations)
              .maximum_running_time(o.time_left())
              .do_project(o.project)
              .vertex_is_constrained_map(CGAL::make_property_map(constrained));
  const auto t0 = std::chrono::steady_clock::now();
  VMO::Optimization_result result;
  if(o.sizing == "neighbours") result = VMO::optimize_triangle_mesh(s.points, s.triangles, np);
  else if(o.sizing == "uniform")
    result = VMO::optimize_triangle_mesh(s.points, s.triangles, VMO::parameters::sizing_field(VMO::Uniform_size(), np));
  else
    result = VMO::optimize_triangle_mesh(s.points, s.triangles, VMO::parameters::sizing_field(std::stod(o.sizing), np));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if(progress) std::fprintf(stderr, "\n");
  const VMO::Triangle_mesh_quality after = VMO::triangle_mesh_quality(s.points, s.triangles);
  const std::size_t flipped = VMO::flipped_triangles(start, s.points, s.triangles);
  if(s.medit) s.mesh.vertices = s.points;
  vmo_tools::write_surface_atomically(o.output, s);
  const double diagonal = vmo_tools::diagonal_of(start);
  if(!o.report.empty())
  {
    std::ostringstream j;
    j.precision(10);
    j << "{\n  \"input\": " << vmo_tools::json_string(o.input) << ",\n  \"output\": " << vmo_tools::json_string(o.output)
      << ",\n  \"element\": \"triangle\""
      << ",\n  \"mu\": " << o.mu << ",\n  \"iterations_requested\": " << o.iterations
      << ",\n  \"fixed_boundary\": " << (o.fixed_boundary ? "true" : "false")
      << ",\n  \"projection\": " << (o.project ? "true" : "false") << ",\n  \"feature_angle\": " << o.feature_angle
      << ",\n  \"surface_tolerance\": " << o.surface_tolerance << ",\n  \"deviation_tolerance\": " << o.deviation_tolerance
      << ",\n  \"sizing\": \"" << o.sizing << "\",\n  \"return_code\": \"" << code_name(result.code)
      << "\",\n  \"time_limit_in_set_up\": " << (result.time_limit_in_set_up ? "true" : "false")
      << ",\n  \"seconds\": " << seconds << ",\n  \"vertices\": {\"surface\": " << result.surface_vertices
      << ", \"curve\": " << result.curve_vertices << ", \"fixed\": " << result.fixed_vertices << "}"
      << ",\n  \"bounding_box_diagonal\": " << diagonal
      << ",\n  \"max_distance_to_input\": " << result.max_distance_to_input_boundary
      << ",\n  \"max_distance_to_input_relative\": " << (diagonal > 0 ? result.max_distance_to_input_boundary / diagonal : 0.0)
      << ",\n  \"flipped_triangles\": " << flipped << ",\n  \"before\": " << vmo_tools::json_surface_quality(before)
      << ",\n  \"after\": " << vmo_tools::json_surface_quality(after) << ",\n  \"history\": [";
    for(std::size_t i = 0; i < result.history.size(); ++i)
    {
      const auto& h = result.history[i];
      j << (i ? ",\n    " : "\n    ") << "{\"iteration\": " << h.iteration << ", \"energy\": " << h.energy
        << ", \"min_angle\": " << h.min_angle << ", \"max_angle\": " << h.max_angle
        << ", \"moved_vertices\": " << h.moved_vertices << ", \"seconds\": " << h.seconds << "}";
    }
    j << "\n  ]\n}\n";
    write_text_atomically(o.report, vmo_tools::json_with_null_for_non_finite(j.str()));
  }
  std::printf("%s: %zu triangles, %s in %.2f s\n", o.output.c_str(), s.triangles.size(),
              iterations_summary(result, code_name(result.code)).c_str(), seconds);
  std::printf("min angle %.2f -> %.2f, max angle %.2f -> %.2f, flipped triangles %zu\n", before.min_angle,
              after.min_angle, before.max_angle, after.max_angle, flipped);
  std::printf("vertices: %zu on the surface, %zu on feature curves, %zu fixed; largest distance to the input %.3g "
              "(%.2g of the diagonal)\n",
              result.surface_vertices, result.curve_vertices, result.fixed_vertices,
              result.max_distance_to_input_boundary, diagonal > 0 ? result.max_distance_to_input_boundary / diagonal : 0.0);
  return 0;
}

int run_optimize(Arguments args)
{
  Optimize_options o;
  bool mu_given = false;
  while(args.more())
  {
    const std::string s = args.next();
    if(s == "-o" || s == "--output") o.output = args.value(s);
    else if(s == "--conformal") { o.mu = 1.0; mu_given = true; }
    else if(s == "--isometric") { o.mu = 0.5; mu_given = true; }
    else if(s == "--mu")
    {
      o.mu = parse_number(s, args.value(s));
      if(o.mu < 0 || o.mu > 1) throw Usage_error("--mu must lie in [0, 1]");
      mu_given = true;
    }
    else if(s == "--iterations") o.iterations = parse_integer(s, args.value(s));
    else if(s == "--time-limit")
    {
      o.time_limit = parse_number(s, args.value(s));
      if(o.time_limit < 0) throw Usage_error("--time-limit must not be negative");
    }
    else if(s == "--fixed-boundary") o.fixed_boundary = true;
    else if(s == "--no-projection") o.project = false;
    else if(s == "--surface-tolerance")
    {
      o.surface_tolerance = parse_number(s, args.value(s));
      if(o.surface_tolerance < 0) throw Usage_error("--surface-tolerance must not be negative");
    }
    else if(s == "--volume-tolerance")
    {
      o.volume_tolerance = parse_number(s, args.value(s));
      if(o.volume_tolerance < 0) throw Usage_error("--volume-tolerance must not be negative");
    }
    else if(s == "--deviation-tolerance")
    {
      o.deviation_tolerance = parse_number(s, args.value(s));
      if(o.deviation_tolerance < 0) throw Usage_error("--deviation-tolerance must not be negative");
    }
    else if(s == "--feature-angle")
    {
      o.feature_angle = parse_number(s, args.value(s));
      if(!(o.feature_angle > 0 && o.feature_angle <= 180)) throw Usage_error("--feature-angle must lie in (0, 180]");
    }
    else if(s == "--sizing")
    {
      o.sizing = args.value(s);
      if(o.sizing != "neighbours" && o.sizing != "uniform" && !(parse_number(s, o.sizing) > 0))
        throw Usage_error("--sizing expects neighbours, uniform or a positive edge length, got '" + o.sizing + "'");
    }
    else if(s == "--remove-caps")
    {
      o.remove_caps = parse_number(s, args.value(s));
      if(!(o.remove_caps > 0 && o.remove_caps < 180)) throw Usage_error("--remove-caps expects an angle in (0, 180) degrees");
    }
    else if(s == "--threads") o.threads = parse_integer(s, args.value(s));
    else if(s == "--report") o.report = args.value(s);
    else if(!s.empty() && s[0] == '-') throw Usage_error("unknown option '" + s + "'");
    else if(o.input.empty()) o.input = s;
    else throw Usage_error("unexpected argument '" + s + "'");
  }
  (void)mu_given;
  if(o.input.empty()) throw Usage_error("missing input mesh");
  if(o.remove_caps > 0 && o.fixed_boundary)
    throw Usage_error("--remove-caps works with the sliding boundary; drop --fixed-boundary or --remove-caps");
  std::vector<std::pair<std::string, std::string>> outputs = {{"output", o.output}};
  if(!o.report.empty()) outputs.push_back({"report", o.report});
  check_output_paths(o.input, outputs);
#ifdef CGAL_LINKED_WITH_TBB
  std::unique_ptr<tbb::global_control> threads;
  if(o.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, o.threads);
#endif
  check_output_format(o.output, false);
  Medit_mesh medit;
  if(holds_surface(o.input, medit))
  {
    if(o.remove_caps > 0) throw Usage_error("--remove-caps is for tetrahedral meshes; '" + o.input + "' is a triangle surface");
    return optimize_surface(o, ::isatty(2));
  }
  check_output_format(o.output, true);
  Tetrahedral_input in = read_tetrahedral_mesh(o.input, std::move(medit));
  o.start = std::chrono::steady_clock::now();
  const Optimize_outcome r = optimize_in_place(in.mesh, in.tets, o, ::isatty(2));
  VMO::IO::write_medit_atomically(o.output, in.mesh);
  if(!o.report.empty()) write_text_atomically(o.report, json_report(o, r));
  std::printf("%s: %zu tetrahedra, %s in %.2f s\n", o.output.c_str(), in.tets.size(),
              iterations_summary(r.result, code_name(r.result.code)).c_str(), r.seconds);
  if(o.remove_caps > 0)
    std::printf("%zu boundary caps removed (%zu tetrahedra before)\n", r.result.removed_caps.size(), r.tetrahedra_before);
  std::printf("min dihedral %.2f -> %.2f, max dihedral %.2f -> %.2f\n", r.before.min_dihedral_angle,
              r.after.min_dihedral_angle, r.before.max_dihedral_angle, r.after.max_dihedral_angle);
  if(!o.fixed_boundary)
    std::printf("boundary: %zu surface, %zu curve, %zu fixed vertices; largest distance to the input %.3g "
                "(%.2g of the diagonal); largest subdomain volume change %.3g%%\n",
                r.result.surface_vertices, r.result.curve_vertices, r.result.fixed_vertices,
                r.result.max_distance_to_input_boundary, r.diagonal > 0 ? r.result.max_distance_to_input_boundary / r.diagonal : 0.0,
                100 * r.result.max_relative_volume_change());
  return 0;
}

int run_quality(Arguments args)
{
  std::string input;
  bool json = false;
  while(args.more())
  {
    const std::string s = args.next();
    if(s == "--json") json = true;
    else if(!s.empty() && s[0] == '-') throw Usage_error("unknown option '" + s + "'");
    else if(input.empty()) input = s;
    else throw Usage_error("unexpected argument '" + s + "'");
  }
  if(input.empty()) throw Usage_error("missing input mesh");
  Medit_mesh medit;
  if(holds_surface(input, medit))
  {
    const vmo_tools::Surface_input s = vmo_tools::read_surface_input(input);
    const auto q = VMO::triangle_mesh_quality(s.points, s.triangles);
    if(json) std::cout << vmo_tools::json_surface_quality(q) << "\n";
    else vmo_tools::print_surface_quality(std::cout, q);
    return 0;
  }
  const Tetrahedral_input in = read_tetrahedral_mesh(input, std::move(medit));
  const auto q = VMO::tetrahedral_mesh_quality(in.mesh.vertices, in.tets);
  const std::size_t caps = count_caps(in.tets);
  if(json)
  {
    std::string text = json_quality(q);
    text.insert(text.size() - 1, ", \"caps\": " + std::to_string(caps));
    std::cout << text << "\n";
  }
  else
  {
    print_quality(std::cout, q);
    std::cout << "caps (2+ faces on the boundary) " << caps << "\n";
  }
  return 0;
}

// "4800 billion", "5.8 billion", "3.9 million", "12000".
std::string rounded_count(double n)
{
  const double scale = n >= 1e9 ? 1e9 : n >= 1e6 ? 1e6 : 1;
  const char* unit = n >= 1e9 ? " billion" : n >= 1e6 ? " million" : "";
  char text[64];
  std::snprintf(text, sizeof text, n / scale >= 100 ? "%.0f%s" : "%.2g%s", n / scale, unit);
  return text;
}

// "3530 GB", "25.3 GB", "1.7 GB".
std::string gigabytes(double bytes)
{
  char text[64];
  std::snprintf(text, sizeof text, bytes >= 1e11 ? "%.0f GB" : "%.3g GB", bytes / 1e9);
  return text;
}

double physical_memory_bytes()
{
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? double(pages) * double(page) : 0;
}

// A size far too small for the surface (a size meant for a unit-sized model
// given for one a hundred units across) would have Mesh_3 or TetGen fill the
// memory for hours: refuse it up front, and say so when a run will be long.
void check_mesh_size(const std::string& surface_file, double size, double default_size, double expected)
{
  const double bytes = expected * vmo_tools::mesh_bytes_per_tetrahedron, memory = physical_memory_bytes();
  if(memory > 0 && bytes > memory)
  {
    char text[200], default_text[32];
    std::snprintf(text, sizeof text, "--size %g would make about %s tetrahedra, needing about %s of memory (this machine has %s); ",
                  size, rounded_count(expected).c_str(), gigabytes(bytes).c_str(), gigabytes(memory).c_str());
    std::snprintf(default_text, sizeof default_text, "%.3g", default_size);
    throw Usage_error(text + surface_file + "'s default size is " + default_text + " (its bounding-box diagonal / 30)");
  }
  if(expected > 2e6)
    std::fprintf(stderr, "vmo mesh: about %s tetrahedra expected at size %g (about %s of memory); this may take minutes\n",
                 rounded_count(expected).c_str(), size, gigabytes(bytes).c_str());
}

Medit_mesh generate(const std::string& surface_file, double size, bool tetgen, bool fill_holes = false,
                    bool features = false)
{
  const vmo_tools::Surface sm = vmo_tools::read_closed_surface(surface_file, fill_holes);
  const double default_size = vmo_tools::default_size(sm);
  if(size <= 0) size = default_size;
  check_mesh_size(surface_file, size, default_size, vmo_tools::expected_tetrahedra(sm, size, tetgen));
  Medit_mesh m;
  if(tetgen)
  {
#ifdef VMO_WITH_TETGEN
    // TetGen keeps the surface's triangles (Y) when they are about the size
    // asked for; kept, much coarser ones leave it no room for points inside
    // (a cube of 12 triangles stayed 6 tetrahedra), so it refines them too.
    const double edge = vmo_tools::mean_edge_length(sm);
    const bool keep_surface = edge <= 2 * size;
    if(!keep_surface)
      std::fprintf(stderr, "vmo mesh: %s: the surface's edges (mean %.3g) are longer than twice the size %.3g; TetGen refines its triangles\n",
                   surface_file.c_str(), edge, size);
    m = vmo_tools::tetgen_mesh(sm, size, keep_surface, surface_file);
#else
    throw Usage_error("this vmo was built without TetGen");
#endif
  }
  else
  {
    // Mesh_3 meshes it, but which side of the surface is inside is then
    // ambiguous where it crosses itself.
    if(const std::size_t crossing = vmo_tools::self_intersections(sm))
      std::fprintf(stderr, "vmo mesh: warning: %s: the surface intersects itself (%zu %s); the domain is ambiguous there\n",
                   surface_file.c_str(), crossing, crossing == 1 ? "pair of triangles" : "pairs of triangles");
    m = features ? vmo_tools::raw_mesh_3_with_features(sm, size) : vmo_tools::raw_mesh_3(sm, size);
  }
  if(m.tetrahedra.empty()) throw File_error(surface_file + ": meshing produced no tetrahedra (is the surface closed and consistently oriented?)");
  vmo_tools::orient_positively(m);
  return m;
}

int run_mesh(Arguments args)
{
  std::string input, output;
  double size = 0;
  bool tetgen = false, fill_holes = false, features = false;
  while(args.more())
  {
    const std::string s = args.next();
    if(s == "-o" || s == "--output") output = args.value(s);
    else if(s == "--fill-holes") fill_holes = true;
    else if(s == "--features") features = true;
    else if(s == "--size")
    {
      size = parse_number(s, args.value(s));
      if(size <= 0) throw Usage_error("--size must be positive");
    }
    else if(s == "--tetgen") tetgen = true;
    else if(!s.empty() && s[0] == '-') throw Usage_error("unknown option '" + s + "'");
    else if(input.empty()) input = s;
    else throw Usage_error("unexpected argument '" + s + "'");
  }
  if(input.empty()) throw Usage_error("missing input surface");
  if(tetgen && features) throw Usage_error("--features works with Mesh_3 only, not with --tetgen");
  check_output_paths(input, {{"output", output}});
  check_output_format(output, true);
  const Medit_mesh m = generate(input, size, tetgen, fill_holes, features);
  VMO::IO::write_medit_atomically(output, m);
  std::printf("%s: %zu vertices, %zu tetrahedra, %zu boundary triangles, %zu feature edges, %zu corners\n",
              output.c_str(), m.vertices.size(), m.tetrahedra.size(), m.triangles.size(), m.edges.size(), m.corners.size());
  return 0;
}

bool file_exists(const std::string& f)
{
  struct stat st;
  return ::stat(f.c_str(), &st) == 0;
}

// CGAL's hand sample: from the data folder found at build time, or unpacked
// from Debian's libcgal-demo archive into the demo folder.
std::string find_hand_sample(const std::string& dir)
{
  std::vector<std::string> candidates;
  if(const char* env = std::getenv("VMO_DATA_DIR")) candidates.push_back(std::string(env) + "/meshes/hand.off");
#ifdef VMO_DEFAULT_DATA_DIR
  candidates.push_back(std::string(VMO_DEFAULT_DATA_DIR) + "/meshes/hand.off");
#endif
  candidates.push_back(dir + "/data/meshes/hand.off");
  for(const auto& c : candidates)
    if(file_exists(c)) return c;
  const std::string archive = "/usr/share/doc/libcgal-dev/data.tar.gz";
  if(file_exists(archive))
  {
    const std::string cmd = "tar -xzf " + archive + " -C '" + dir + "' data/meshes/hand.off";
    if(std::system(cmd.c_str()) == 0 && file_exists(dir + "/data/meshes/hand.off")) return dir + "/data/meshes/hand.off";
  }
  throw File_error("hand.off: CGAL's sample data was not found; install Debian's libcgal-demo package "
                   "(apt-get install libcgal-demo) or set VMO_DATA_DIR to a folder holding meshes/hand.off");
}

int run_demo(Arguments args)
{
  std::string dir = "vmo-demo";
  if(args.more()) dir = args.next();
  if(args.more()) throw Usage_error("unexpected argument '" + args.next() + "'");
  if(!file_exists(dir) && ::mkdir(dir.c_str(), 0777) != 0) throw File_error(dir + ": cannot create the folder");
  const std::string hand = find_hand_sample(dir);
  std::printf("meshing %s with CGAL Mesh_3 (no optimizers)...\n", hand.c_str());
  std::fflush(stdout);
  Medit_mesh raw = generate(hand, 0, false);
  const std::string raw_file = dir + "/hand-raw.mesh", out_file = dir + "/hand-optimized.mesh";
  VMO::IO::write_medit_atomically(raw_file, raw);
  Optimize_options o;
  o.input = raw_file;
  o.output = out_file;
  o.report = dir + "/hand-report.json";
  Medit_mesh optimized = raw;
  std::printf("optimizing %zu tetrahedra (conformal, 10 iterations, boundary sliding on the input surface)...\n",
              raw.tetrahedra.size());
  std::fflush(stdout);
  const Optimize_outcome r = optimize_in_place(optimized, optimized.tetrahedra, o, ::isatty(2));
  VMO::IO::write_medit_atomically(out_file, optimized);
  write_text_atomically(o.report, json_report(o, r));
  std::printf("\n%-34s %12s %12s\n", "", "raw Mesh_3", "optimized");
  auto row = [](const char* name, double a, double b, const char* fmt) {
    char fa[32], fb[32];
    std::snprintf(fa, sizeof fa, fmt, a);
    std::snprintf(fb, sizeof fb, fmt, b);
    std::printf("%-34s %12s %12s\n", name, fa, fb);
  };
  row("min dihedral (all tets)", r.before.min_dihedral_angle, r.after.min_dihedral_angle, "%.2f");
  row("max dihedral (all tets)", r.before.max_dihedral_angle, r.after.max_dihedral_angle, "%.2f");
  row("min dihedral (tets w/ free vertex)", r.before_movable.min_dihedral_angle, r.after_movable.min_dihedral_angle, "%.2f");
  row("max dihedral (tets w/ free vertex)", r.before_movable.max_dihedral_angle, r.after_movable.max_dihedral_angle, "%.2f");
  row("tets with min dihedral < 10", double(r.before.tetrahedra_with_min_angle_below_10),
      double(r.after.tetrahedra_with_min_angle_below_10), "%.0f");
  row("tets with max dihedral > 170", double(r.before.tetrahedra_with_max_angle_above_170),
      double(r.after.tetrahedra_with_max_angle_above_170), "%.0f");
  row("mean radius ratio", r.before.mean_radius_ratio, r.after.mean_radius_ratio, "%.4f");
  row("mean inverse mean ratio", r.before.mean_inverse_mean_ratio, r.after.mean_inverse_mean_ratio, "%.4f");
  std::printf("\nboundary: %zu vertices slid on the surface, %zu along feature curves, %zu stayed; largest distance\n"
              "to the input boundary %.2g of the bounding-box diagonal; volume change %.3f%%\n",
              r.result.surface_vertices, r.result.curve_vertices, r.result.fixed_vertices,
              r.diagonal > 0 ? r.result.max_distance_to_input_boundary / r.diagonal : 0.0,
              100 * r.result.max_relative_volume_change());
  std::printf("\n%s, %s and %s written; %.2f s\n", raw_file.c_str(), out_file.c_str(), o.report.c_str(), r.seconds);
  return 0;
}

} // namespace

int main(int argc, char** argv)
{
  VMO::IO::remove_temporary_output_on_signals();
  Arguments args;
  for(int i = 2; i < argc; ++i) args.a.push_back(argv[i]);
  const std::string command = argc > 1 ? argv[1] : "";
  try
  {
    if(command == "optimize") return run_optimize(args);
    if(command == "quality") return run_quality(args);
    if(command == "mesh") return run_mesh(args);
    if(command == "demo") return run_demo(args);
    if(command == "-h" || command == "--help" || command == "help") { std::cout << usage_text; return 0; }
    std::cerr << "vmo: " << (command.empty() ? "missing command" : "unknown command '" + command + "'") << "\n"
              << usage_text;
    return 2;
  }
  catch(const Usage_error& e)
  {
    std::cerr << "vmo " << command << ": " << e.what() << "\n" << usage_text;
    return 2;
  }
  catch(const File_error& e)
  {
    std::cerr << "vmo " << command << ": " << e.what() << "\n";
    return 1;
  }
  catch(const std::exception& e)
  {
    std::cerr << "vmo " << command << ": error: " << e.what() << "\n";
    return 1;
  }
}
