// SPDX-License-Identifier: GPL-3.0-or-later
// The surface half of the vmo program: `vmo optimize` and `vmo quality` on
// triangle surface meshes (OFF, OBJ, PLY, STL, and MEDIT files that hold
// triangles but no tetrahedra). Included by vmo.cpp.
#ifndef VMO_TOOLS_SURFACE_COMMANDS_H
#define VMO_TOOLS_SURFACE_COMMANDS_H

#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/Variational_mesh_optimization/IO/medit.h>
#include <CGAL/Variational_mesh_optimization/optimize_triangle_mesh.h>
#include <CGAL/Variational_mesh_optimization/triangle_mesh_quality.h>

#include "surface_file_scan.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace vmo_tools {

inline std::string lower_extension(const std::string& file)
{
  const std::size_t dot = file.find_last_of('.');
  if(dot == std::string::npos || file.find('/', dot) != std::string::npos) return "";
  std::string e = file.substr(dot + 1);
  for(char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

inline bool is_polygon_file(const std::string& file)
{
  const std::string e = lower_extension(file);
  return e == "off" || e == "obj" || e == "ply" || e == "stl";
}

/// A triangle surface as read from a file: points, triangles and, from a
/// MEDIT file, its references (kept and written back).
struct Surface_input
{
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<std::size_t, 3>> triangles;
  bool medit = false;
  CGAL::Variational_mesh_optimization::IO::Medit_mesh mesh; // when medit
};

// Whether the surface is one the optimizer refuses (a triangle with a
// repeated vertex, not manifold, not consistently oriented): the optimizer
// checks again, but only here are the file's lines known.
inline bool has_defect(const Surface_input& in, CGAL::Variational_mesh_optimization::internal::Surface_defect& defect)
{
  std::vector<std::array<std::uint32_t, 3>> faces(in.triangles.size());
  for(std::size_t f = 0; f < faces.size(); ++f)
    for(int k = 0; k < 3; ++k) faces[f][k] = std::uint32_t(in.triangles[f][k]);
  return CGAL::Variational_mesh_optimization::internal::find_surface_defect(in.points.size(), faces, defect);
}

inline Surface_input read_surface_input(const std::string& file)
{
  using CGAL::Variational_mesh_optimization::IO::File_error;
  Surface_input in;
  if(!is_polygon_file(file))
  {
    in.medit = true;
    in.mesh = CGAL::Variational_mesh_optimization::IO::read_medit(file);
    if(in.mesh.triangles.empty()) throw File_error(file + ": the mesh has neither tetrahedra nor triangles");
    in.points = in.mesh.vertices;
    for(const auto& t : in.mesh.triangles) in.triangles.push_back({std::size_t(t[0]), std::size_t(t[1]), std::size_t(t[2])});
    CGAL::Variational_mesh_optimization::internal::Surface_defect defect;
    if(has_defect(in, defect)) // MEDIT numbers from 1
    {
      const std::size_t line = defect.face < in.mesh.triangle_lines.size() ? std::size_t(in.mesh.triangle_lines[defect.face]) : 0;
      throw File_error(file + ":" + (line > 0 ? std::to_string(line) + ":" : "") + " " + defect.message(1));
    }
    return in;
  }
  std::vector<std::vector<std::size_t>> polygons;
  std::vector<CGAL::Epick::Point_3> points;
  {
    std::ifstream probe(file);
    if(!probe) throw File_error(file + ": cannot open the file");
  }
  // CGAL's readers trust the file: it is scanned first, and refused at its
  // first problem with its line.
  const Surface_text_lines lines = scan_surface_file(file, lower_extension(file));
  if(lines.has_problem()) throw File_error(lines.message(file));
  // The message for a problem found after reading: the line of the record
  // in the text formats.
  auto located = [&](bool is_face, std::size_t index, const std::string& what) {
    const std::vector<int>& at = is_face ? lines.face_lines : lines.vertex_lines;
    return File_error((index < at.size() ? file + ":" + std::to_string(at[index]) + ": " : file + ": ") + what);
  };
  if(!CGAL::IO::read_polygon_soup(file, points, polygons, CGAL::parameters::verbose(false)))
    throw File_error(file + ": cannot read it as " + lower_extension(file) + " (malformed, truncated or empty)");
  if(polygons.empty()) throw File_error(file + ": the file holds no faces");
  for(const auto& p : points)
  {
    if(!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()))
      throw located(false, in.points.size(), "vertex " + std::to_string(in.points.size()) +
                                                  " has a coordinate that is not finite");
    in.points.push_back({p.x(), p.y(), p.z()});
  }
  for(std::size_t f = 0; f < polygons.size(); ++f)
  {
    if(polygons[f].size() != 3)
      throw located(true, f, "face " + std::to_string(f) + " has " + std::to_string(polygons[f].size()) +
                               " vertices; only triangle meshes can be optimized");
    for(std::size_t v : polygons[f])
      if(v >= points.size())
        throw located(true, f, "face " + std::to_string(f) + " refers to vertex " + std::to_string(v) +
                                 " but there are " + std::to_string(points.size()) + " vertices");
    in.triangles.push_back({polygons[f][0], polygons[f][1], polygons[f][2]});
  }
  CGAL::Variational_mesh_optimization::internal::Surface_defect defect;
  // Numbered as the file numbers its vertices: OBJ from 1, OFF (and the binary formats) from 0.
  if(has_defect(in, defect)) throw located(true, defect.face, defect.message(lower_extension(file) == "obj" ? 1 : 0));
  return in;
}

/// Writes the surface to `file` in the format its extension names (MEDIT
/// otherwise, with the input's references when it came from MEDIT), through
/// a temporary file renamed at the end: no partial output on failure.
inline void write_surface_atomically(const std::string& file, const Surface_input& s)
{
  using CGAL::Variational_mesh_optimization::IO::File_error;
  if(!is_polygon_file(file))
  {
    CGAL::Variational_mesh_optimization::IO::Medit_mesh m;
    if(s.medit) m = s.mesh;
    else
      for(const auto& t : s.triangles)
      {
        m.triangles.push_back({int(t[0]), int(t[1]), int(t[2])});
        m.triangle_references.push_back(0);
      }
    m.vertices = s.points;
    if(m.vertex_references.size() != m.vertices.size()) m.vertex_references.assign(m.vertices.size(), 0);
    if(!s.medit) m.sections = {{"Vertices", ""}, {"Triangles", ""}};
    CGAL::Variational_mesh_optimization::IO::write_medit_atomically(file, m);
    return;
  }
  std::vector<CGAL::Epick::Point_3> points;
  for(const auto& p : s.points) points.emplace_back(p[0], p[1], p[2]);
  std::vector<std::vector<std::size_t>> polygons;
  for(const auto& t : s.triangles) polygons.push_back({t[0], t[1], t[2]});
  const std::string format = lower_extension(file);
  // STL holds 32-bit floats: a larger coordinate would be written as an
  // infinity, a file nobody can read back.
  if(format == "stl")
    for(std::size_t v = 0; v < s.points.size(); ++v)
      for(int c = 0; c < 3; ++c)
        if(!(std::abs(s.points[v][c]) <= double(std::numeric_limits<float>::max())))
        {
          char value[32];
          std::snprintf(value, sizeof value, "%g", s.points[v][c]);
          throw File_error(file + ": vertex " + std::to_string(v) + " has a coordinate (" + value +
                           ") beyond the 32-bit floats of STL; write .off, .obj or .ply instead");
        }
  CGAL::Variational_mesh_optimization::IO::write_output(file, [&](std::ostream& out) {
    // PLY and STL binary, as CGAL writes them to a file name.
    const auto np = CGAL::parameters::stream_precision(17);
    bool written = false;
    if(format == "off") written = CGAL::IO::write_OFF(out, points, polygons, np);
    else if(format == "obj") written = CGAL::IO::write_OBJ(out, points, polygons, np);
    else
    {
      CGAL::IO::set_mode(out, CGAL::IO::BINARY);
      written = format == "ply" ? CGAL::IO::write_PLY(out, points, polygons, np) : CGAL::IO::write_STL(out, points, polygons, np);
    }
    if(!written) throw File_error(file + ": cannot write it as " + format);
  });
}

/// `text` as a JSON string: quoted, with quotes, backslashes and control
/// characters escaped (file names may hold any of them).
inline std::string json_string(const std::string& text)
{
  std::string q = "\"";
  for(const char c : text)
  {
    if(c == '"' || c == '\\') { q += '\\'; q += c; }
    else if(static_cast<unsigned char>(c) < 0x20)
    {
      char code[8];
      std::snprintf(code, sizeof code, "\\u%04x", c);
      q += code;
    }
    else q += c;
  }
  return q + "\"";
}

/// `json` with every non-finite number (printed as inf, -inf, nan, -nan)
/// outside strings replaced by null: JSON has no such numbers, and a
/// measure of a degenerate element (an infinite aspect ratio) has no value.
inline std::string json_with_null_for_non_finite(const std::string& json)
{
  std::string out;
  out.reserve(json.size());
  bool in_string = false;
  for(std::size_t i = 0; i < json.size(); ++i)
  {
    const char c = json[i];
    if(in_string)
    {
      out += c;
      if(c == '\\' && i + 1 < json.size()) out += json[++i];
      else if(c == '"') in_string = false;
      continue;
    }
    if(c == '"') { in_string = true; out += c; continue; }
    std::size_t j = i + (c == '-' ? 1 : 0);
    const bool word = json.compare(j, 3, "inf") == 0 || json.compare(j, 3, "nan") == 0;
    if(word && (i == 0 || !std::isalnum(static_cast<unsigned char>(json[i - 1]))))
    {
      j += 3;
      while(j < json.size() && (std::isalnum(static_cast<unsigned char>(json[j])) || json[j] == '(' || json[j] == ')')) ++j;
      out += "null";
      i = j - 1;
      continue;
    }
    out += c;
  }
  return out;
}

inline std::string json_surface_quality(const CGAL::Variational_mesh_optimization::Triangle_mesh_quality& q)
{
  std::ostringstream o;
  o.precision(10);
  o << "{\"triangles\": " << q.number_of_triangles << ", \"min_angle\": " << q.min_angle
    << ", \"max_angle\": " << q.max_angle << ", \"triangles_min_angle_below_10\": " << q.triangles_with_min_angle_below_10
    << ", \"triangles_max_angle_above_160\": " << q.triangles_with_max_angle_above_160
    << ", \"max_aspect_ratio\": " << q.max_aspect_ratio << ", \"mean_aspect_ratio\": " << q.mean_aspect_ratio
    << ", \"area_ratio\": " << q.area_ratio << ", \"degenerate\": " << q.degenerate
    << ", \"angle_histogram_10_degree_bins\": [";
  for(std::size_t i = 0; i < q.angle_histogram.size(); ++i) o << (i ? ", " : "") << q.angle_histogram[i];
  o << "]}";
  return json_with_null_for_non_finite(o.str());
}

inline void print_surface_quality(std::ostream& out, const CGAL::Variational_mesh_optimization::Triangle_mesh_quality& q)
{
  char line[512];
  std::snprintf(line, sizeof line,
                "triangles           %zu\nmin angle           %.3f\nmax angle           %.3f\n"
                "min angle < 10      %zu\nmax angle > 160     %zu\nmax aspect ratio    %.4g\n"
                "mean aspect ratio   %.4f\narea ratio          %.4g\ndegenerate          %zu\n",
                q.number_of_triangles, q.min_angle, q.max_angle, q.triangles_with_min_angle_below_10,
                q.triangles_with_max_angle_above_160, q.max_aspect_ratio, q.mean_aspect_ratio, q.area_ratio,
                q.degenerate);
  out << line << "angle histogram (10-degree bins):";
  for(std::size_t c : q.angle_histogram) out << ' ' << c;
  out << '\n';
}

inline double diagonal_of(const std::vector<std::array<double, 3>>& points)
{
  if(points.empty()) return 0;
  std::array<double, 3> lo = points.front(), hi = points.front();
  for(const auto& p : points)
    for(int c = 0; c < 3; ++c) { lo[c] = std::min(lo[c], p[c]); hi[c] = std::max(hi[c], p[c]); }
  return std::hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]); // no overflow for coordinates past 1e154
}

} // namespace vmo_tools

#endif
