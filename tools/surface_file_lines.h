// Line numbers for the text surface formats (OFF and OBJ), so that `vmo`
// can say where a problem is: CGAL's readers only say that a file could not
// be read. `scan_surface_text` reads the file on its own, strictly, and
// records the line of every vertex and face record, or the first line it
// cannot make sense of and why. Binary formats (PLY, STL) have no lines;
// their problems are reported by record index.
#ifndef VMO_TOOLS_SURFACE_FILE_LINES_H
#define VMO_TOOLS_SURFACE_FILE_LINES_H

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace vmo_tools {

struct Surface_text_lines
{
  bool scanned = false;             // false: not a text format this scanner knows
  std::vector<int> vertex_lines;    // line of vertex i (1-based), up to the problem
  std::vector<int> face_lines;      // line of face f, up to the problem
  int problem_line = 0;             // 0: no problem found
  std::string problem;
};

namespace surface_lines_detail {

// The tokens of one line, comments (from '#') removed.
inline std::vector<std::string> tokens_of(const std::string& line)
{
  std::istringstream in(line.substr(0, line.find('#')));
  std::vector<std::string> t;
  for(std::string w; in >> w;) t.push_back(w);
  return t;
}

inline bool parse_double(const std::string& s, double& x)
{
  char* end = nullptr;
  errno = 0;
  x = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0';
}

inline bool parse_long(const std::string& s, long long& x)
{
  char* end = nullptr;
  errno = 0;
  x = std::strtoll(s.c_str(), &end, 10);
  return end != s.c_str() && *end == '\0' && errno == 0;
}

inline void scan_off(std::ifstream& in, Surface_text_lines& r)
{
  std::string line;
  int number = 0;
  auto fail = [&](int at, const std::string& why) {
    r.problem_line = at;
    r.problem = why;
  };
  auto next_tokens = [&](std::vector<std::string>& t) {
    while(std::getline(in, line))
    {
      ++number;
      t = tokens_of(line);
      if(!t.empty()) return true;
    }
    return false;
  };
  std::vector<std::string> t;
  if(!next_tokens(t)) return fail(number, "the file is empty");
  // The header keyword (OFF, COFF, NOFF, STOFF, ...), possibly followed by the counts.
  const std::string& head = t[0];
  if(head.size() < 3 || head.compare(head.size() - 3, 3, "OFF") != 0)
    return fail(number, "expected an OFF header, found '" + head + "'");
  const bool has_colors = head.find('C') != std::string::npos, has_normals = head.find('N') != std::string::npos;
  const bool has_texture = head.find("ST") != std::string::npos;
  t.erase(t.begin());
  if(t.empty() && !next_tokens(t)) return fail(number, "the file ends before the vertex and face counts");
  long long nv = 0, nf = 0;
  if(t.size() < 2 || !parse_long(t[0], nv) || !parse_long(t[1], nf) || nv < 0 || nf < 0)
    return fail(number, "expected the numbers of vertices and faces");
  const std::size_t needed = 3 + (has_normals ? 3 : 0) + (has_colors ? 3 : 0) + (has_texture ? 2 : 0);
  for(long long v = 0; v < nv; ++v)
  {
    if(!next_tokens(t))
      return fail(number, "the file ends after " + std::to_string(v) + " of " + std::to_string(nv) + " vertices");
    r.vertex_lines.push_back(number);
    if(t.size() < 3)
      return fail(number, "vertex " + std::to_string(v) + " has " + std::to_string(t.size()) + " numbers, expected " +
                            std::to_string(needed));
    for(int c = 0; c < 3; ++c)
    {
      double x;
      if(!parse_double(t[c], x)) return fail(number, "vertex " + std::to_string(v) + ": '" + t[c] + "' is not a number");
      if(!std::isfinite(x)) return fail(number, "vertex " + std::to_string(v) + " has a coordinate that is not finite");
    }
  }
  for(long long f = 0; f < nf; ++f)
  {
    if(!next_tokens(t))
      return fail(number, "the file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
    r.face_lines.push_back(number);
    long long n = 0;
    if(!parse_long(t[0], n) || n < 1) return fail(number, "face " + std::to_string(f) + ": expected its number of vertices");
    if(static_cast<long long>(t.size()) < n + 1)
      return fail(number, "face " + std::to_string(f) + " announces " + std::to_string(n) + " vertices but lists " +
                            std::to_string(t.size() - 1));
    for(long long i = 1; i <= n; ++i)
    {
      long long v = 0;
      if(!parse_long(t[i], v)) return fail(number, "face " + std::to_string(f) + ": '" + t[i] + "' is not a vertex index");
      if(v < 0 || v >= nv)
        return fail(number, "face " + std::to_string(f) + " refers to vertex " + std::to_string(v) + " but there are " +
                              std::to_string(nv) + " vertices");
    }
  }
}

inline void scan_obj(std::ifstream& in, Surface_text_lines& r)
{
  std::string line;
  int number = 0;
  std::vector<std::pair<int, std::vector<std::string>>> faces; // checked once all vertices are known
  while(std::getline(in, line))
  {
    ++number;
    const std::vector<std::string> t = tokens_of(line);
    if(t.empty()) continue;
    if(t[0] == "v")
    {
      r.vertex_lines.push_back(number);
      if(t.size() < 4)
      {
        r.problem_line = number;
        r.problem = "vertex " + std::to_string(r.vertex_lines.size() - 1) + " has " + std::to_string(t.size() - 1) +
                    " coordinates, expected 3";
        return;
      }
      for(int c = 1; c <= 3; ++c)
      {
        double x;
        if(!parse_double(t[c], x) || !std::isfinite(x))
        {
          r.problem_line = number;
          r.problem = "vertex " + std::to_string(r.vertex_lines.size() - 1) + ": '" + t[c] + "' is not a finite number";
          return;
        }
      }
    }
    else if(t[0] == "f")
      faces.push_back({number, std::vector<std::string>(t.begin() + 1, t.end())});
  }
  const long long nv = static_cast<long long>(r.vertex_lines.size());
  for(std::size_t f = 0; f < faces.size(); ++f)
  {
    const auto& [at, corners] = faces[f];
    r.face_lines.push_back(at);
    if(corners.size() < 3)
    {
      r.problem_line = at;
      r.problem = "face " + std::to_string(f) + " has " + std::to_string(corners.size()) + " vertices";
      return;
    }
    for(const std::string& c : corners)
    {
      long long v = 0;
      // "v", "v/vt", "v//vn", "v/vt/vn": the vertex index comes first; negative counts from the end.
      if(!parse_long(c.substr(0, c.find('/')), v) || v == 0 || v > nv || v < -nv)
      {
        r.problem_line = at;
        r.problem = "face " + std::to_string(f) + ": '" + c + "' is not a vertex index in 1.." + std::to_string(nv);
        return;
      }
    }
  }
}

} // namespace surface_lines_detail

/// Scans an OFF or OBJ file (by extension `ext`, lower case); other formats
/// are left unscanned.
inline Surface_text_lines scan_surface_text(const std::string& file, const std::string& ext)
{
  Surface_text_lines r;
  if(ext != "off" && ext != "obj") return r;
  std::ifstream in(file);
  if(!in) return r;
  r.scanned = true;
  if(ext == "off") surface_lines_detail::scan_off(in, r);
  else surface_lines_detail::scan_obj(in, r);
  return r;
}

} // namespace vmo_tools

#endif
