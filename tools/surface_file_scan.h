// SPDX-License-Identifier: GPL-3.0-or-later
// A strict scan of a surface file (OFF, OBJ, PLY ASCII and binary, STL ASCII
// and binary) on its own, before CGAL's readers see it: those readers trust
// their input (a PLY `property` before any `element` crashes CGAL 5.5's; an
// OFF or PLY count of a billion makes them allocate gigabytes from a tiny
// file) and only say that a file could not be read. The scan walks every
// record without allocating per announced count, and records the line of
// every vertex and face record of the text formats, or the first problem:
// its line for text, its record and byte offset for binary data.
#ifndef VMO_TOOLS_SURFACE_FILE_SCAN_H
#define VMO_TOOLS_SURFACE_FILE_SCAN_H

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace vmo_tools {

struct Surface_text_lines
{
  std::vector<int> vertex_lines;    // line of vertex i (1-based), up to the problem (text formats)
  std::vector<int> face_lines;      // line of face f, up to the problem (text formats)
  int problem_line = 0;             // the problem's line; 0: no problem, NO_LINE: found in binary data
  std::string problem;
  static constexpr int NO_LINE = -1;
  bool has_problem() const { return problem_line != 0; }
  // "FILE:LINE: problem", or "FILE: problem" for binary data.
  std::string message(const std::string& file) const
  {
    return file + (problem_line > 0 ? ":" + std::to_string(problem_line) : std::string()) + ": " + problem;
  }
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

// ---------------------------------------------------------------- PLY

struct Ply_property
{
  std::string name;
  int size = 0;            // bytes of a scalar, or of a list's entries
  bool is_float = false;
  bool is_signed = true;   // integer types: all but uchar, ushort, uint and uintN
  bool is_list = false;
  int count_size = 0;      // bytes of a list's count
};

struct Ply_element
{
  std::string name;
  long long count = 0;
  std::vector<Ply_property> properties;
  int header_line = 0;
};

// The size in bytes of a PLY type name, 0 if it is none; sets is_float.
inline int ply_type_size(const std::string& type, bool& is_float)
{
  static const std::map<std::string, std::pair<int, bool>> types = {
    {"char", {1, false}},  {"uchar", {1, false}},  {"int8", {1, false}},    {"uint8", {1, false}},
    {"short", {2, false}}, {"ushort", {2, false}}, {"int16", {2, false}},   {"uint16", {2, false}},
    {"int", {4, false}},   {"uint", {4, false}},   {"int32", {4, false}},   {"uint32", {4, false}},
    {"float", {4, true}},  {"float32", {4, true}}, {"double", {8, true}},   {"float64", {8, true}}};
  const auto it = types.find(type);
  if(it == types.end()) return 0;
  is_float = it->second.second;
  return it->second.first;
}

inline void scan_ply(const std::string& text, Surface_text_lines& r)
{
  auto fail = [&](int line, const std::string& why) {
    r.problem_line = line;
    r.problem = why;
  };
  // The header, line by line.
  std::size_t pos = 0;
  int line_number = 0;
  auto next_line = [&](std::string& line) {
    if(pos >= text.size()) return false;
    const std::size_t end = text.find('\n', pos);
    line = text.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
    if(!line.empty() && line.back() == '\r') line.pop_back();
    pos = end == std::string::npos ? text.size() : end + 1;
    ++line_number;
    return true;
  };
  std::string line;
  if(!next_line(line) || line != "ply") return fail(1, "not a PLY file (it does not start with a 'ply' line)");
  enum class Format { ASCII, BINARY_LITTLE, BINARY_BIG, NONE } format = Format::NONE;
  std::vector<Ply_element> elements;
  bool ended = false;
  while(!ended && next_line(line))
  {
    std::istringstream words(line);
    std::vector<std::string> w{std::istream_iterator<std::string>(words), std::istream_iterator<std::string>()};
    if(w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if(w[0] == "format")
    {
      if(w.size() != 3 || w[2] != "1.0") return fail(line_number, "expected 'format ascii|binary_little_endian|binary_big_endian 1.0'");
      if(w[1] == "ascii") format = Format::ASCII;
      else if(w[1] == "binary_little_endian") format = Format::BINARY_LITTLE;
      else if(w[1] == "binary_big_endian") format = Format::BINARY_BIG;
      else return fail(line_number, "unknown PLY format '" + w[1] + "'");
    }
    else if(w[0] == "element")
    {
      long long n = 0;
      if(w.size() != 3 || !parse_long(w[2], n) || n < 0)
        return fail(line_number, "expected 'element NAME COUNT' with a non-negative count");
      elements.push_back({w[1], n, {}, line_number});
    }
    else if(w[0] == "property")
    {
      if(elements.empty()) return fail(line_number, "a property before any element");
      Ply_property p;
      if(w.size() == 5 && w[1] == "list")
      {
        bool count_is_float = false;
        p.is_list = true;
        p.count_size = ply_type_size(w[2], count_is_float);
        p.size = ply_type_size(w[3], p.is_float);
        if(p.count_size == 0 || count_is_float) return fail(line_number, "'" + w[2] + "' is not an integer PLY type for a list's count");
        if(p.size == 0) return fail(line_number, "unknown PLY type '" + w[3] + "'");
        p.name = w[4];
        p.is_signed = w[3][0] != 'u';
      }
      else if(w.size() == 3)
      {
        p.size = ply_type_size(w[1], p.is_float);
        if(p.size == 0) return fail(line_number, "unknown PLY type '" + w[1] + "'");
        p.name = w[2];
        p.is_signed = w[1][0] != 'u';
      }
      else return fail(line_number, "expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME'");
      elements.back().properties.push_back(p);
    }
    else if(w[0] == "end_header") ended = true;
    else return fail(line_number, "unexpected '" + w[0] + "' in the PLY header");
  }
  if(!ended) return fail(line_number, "the PLY header has no end_header line");
  if(format == Format::NONE) return fail(line_number, "the PLY header has no format line");
  // What CGAL's reader relies on: scalar coordinates, integer lists of vertex indices.
  long long number_of_vertices = 0;
  for(const Ply_element& e : elements)
  {
    if(e.count > 0 && e.properties.empty())
      return fail(e.header_line, "element " + e.name + " has " + std::to_string(e.count) + " records but no properties");
    for(const Ply_property& p : e.properties)
    {
      if(e.name == "vertex" && (p.name == "x" || p.name == "y" || p.name == "z") && p.is_list)
        return fail(e.header_line, "vertex property " + p.name + " is a list; coordinates must be numbers");
      if(e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index") && (!p.is_list || p.is_float))
        return fail(e.header_line, "face property " + p.name + " must be a list of integers");
    }
    if(e.name == "vertex") number_of_vertices = e.count;
  }
  // The body: every record, without allocating per count.
  const bool ascii = format == Format::ASCII;
  const bool big_endian = format == Format::BINARY_BIG;
  std::size_t at = pos;
  int body_line = line_number + 1;
  auto where = [&](const Ply_element& e, long long record) {
    return "element " + e.name + " record " + std::to_string(record) + " of " + std::to_string(e.count);
  };
  // ASCII: the next token, with its line.
  auto token = [&](std::string& t, int& token_line) {
    while(at < text.size() && std::isspace(static_cast<unsigned char>(text[at])))
      if(text[at++] == '\n') ++body_line;
    if(at >= text.size()) return false;
    const std::size_t begin = at;
    while(at < text.size() && !std::isspace(static_cast<unsigned char>(text[at]))) ++at;
    t = text.substr(begin, at - begin);
    token_line = body_line;
    return true;
  };
  // Binary: a value of `size` bytes as a double (integers exactly up to 2^53).
  auto binary_value = [&](int size, bool is_float, bool is_signed, double& value) {
    if(text.size() - at < std::size_t(size)) return false;
    unsigned char b[8];
    for(int i = 0; i < size; ++i) b[i] = static_cast<unsigned char>(text[at + (big_endian ? size - 1 - i : i)]);
    at += std::size_t(size);
    std::uint64_t u = 0;
    for(int i = size - 1; i >= 0; --i) u = (u << 8) | b[i];
    if(is_float)
    {
      if(size == 4) { std::uint32_t u32 = std::uint32_t(u); float f; std::memcpy(&f, &u32, 4); value = f; }
      else { double d; std::memcpy(&d, &u, 8); value = d; }
    }
    else if(is_signed && size < 8 && (u >> (8 * size - 1)) != 0) value = double(std::int64_t(u) - (std::int64_t(1) << (8 * size)));
    else value = double(u);
    return true;
  };
  for(const Ply_element& e : elements)
  {
    std::size_t smallest = 0; // bytes (binary) or tokens (ASCII) of a record at least
    for(const Ply_property& p : e.properties) smallest += ascii ? 1 : std::size_t(p.is_list ? p.count_size : p.size);
    const std::size_t left = text.size() - at;
    if(e.count > 0 && std::size_t(e.count) > (ascii ? (left + 1) / (2 * smallest) : left / smallest))
      return fail(ascii ? body_line : Surface_text_lines::NO_LINE,
                  std::to_string(e.count) + " " + e.name + " records announced (line " + std::to_string(e.header_line) +
                    "), but the rest of the file (" + std::to_string(left) + " bytes) cannot hold them");
    for(long long record = 0; record < e.count; ++record)
    {
      int record_line = 0;
      for(const Ply_property& p : e.properties)
      {
        const bool coordinate = e.name == "vertex" && (p.name == "x" || p.name == "y" || p.name == "z");
        const bool indices = e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index");
        long long n = 1;
        if(p.is_list)
        {
          double count = 0;
          if(ascii)
          {
            std::string t;
            if(!token(t, record_line)) return fail(body_line, "the file ends in " + where(e, record));
            if(!parse_long(t, n) || n < 0) return fail(record_line, where(e, record) + ": '" + t + "' is not a list length");
          }
          else
          {
            if(!binary_value(p.count_size, false, false, count))
              return fail(Surface_text_lines::NO_LINE, "the file ends in " + where(e, record));
            n = (long long)count;
          }
          if(ascii ? std::size_t(n) > (text.size() - at + 1) / 2 : std::size_t(n) * std::size_t(p.size) > text.size() - at)
            return fail(ascii ? record_line : Surface_text_lines::NO_LINE,
                        where(e, record) + ": a list of " + std::to_string(n) + " entries runs past the end of the file");
        }
        for(long long i = 0; i < n; ++i)
        {
          double value = 0;
          if(ascii)
          {
            std::string t;
            if(!token(t, record_line)) return fail(body_line, "the file ends in " + where(e, record));
            long long integer = 0;
            if(p.is_float ? !parse_double(t, value) : !parse_long(t, integer))
              return fail(record_line, where(e, record) + ": '" + t + "' is not " + (p.is_float ? "a number" : "an integer") +
                                         " (property " + p.name + ")");
            if(!p.is_float) value = double(integer);
          }
          else if(!binary_value(p.size, p.is_float, p.is_signed, value))
            return fail(Surface_text_lines::NO_LINE, "the file ends in " + where(e, record));
          const int line = ascii ? record_line : Surface_text_lines::NO_LINE;
          if(coordinate && !std::isfinite(value))
            return fail(line, where(e, record) + ": coordinate " + p.name + " is not finite");
          if(indices && (value < 0 || value >= double(number_of_vertices)))
            return fail(line, where(e, record) + " refers to vertex " + std::to_string((long long)value) +
                                " but there are " + std::to_string(number_of_vertices) + " vertices");
        }
        if(ascii && e.name == "vertex" && p.name == "x") r.vertex_lines.push_back(record_line);
        if(ascii && indices) r.face_lines.push_back(record_line);
      }
    }
  }
}

// ---------------------------------------------------------------- STL

inline void scan_stl(const std::string& text, Surface_text_lines& r)
{
  std::size_t first = 0;
  while(first < text.size() && std::isspace(static_cast<unsigned char>(text[first]))) ++first;
  const bool looks_ascii = text.compare(first, 5, "solid") == 0 && first + 5 < text.size() &&
                           std::isspace(static_cast<unsigned char>(text[first + 5]));
  // Binary: an 80-byte header, the number of triangles, 50 bytes each.
  std::uint32_t n = 0;
  if(text.size() >= 84) std::memcpy(&n, text.data() + 80, 4); // little endian, as this machine
  const bool binary_size = text.size() >= 84 && text.size() - 84 == 50 * std::uint64_t(n);
  if(looks_ascii && !binary_size)
  {
    // ASCII: facet [normal nx ny nz] outer loop vertex x y z (three times) endloop endfacet.
    std::istringstream in(text);
    std::string line;
    int number = 0, in_facet = 0, vertices = 0, facet_line = 0;
    while(std::getline(in, line))
    {
      ++number;
      std::istringstream words(line);
      std::string w;
      if(!(words >> w)) continue;
      if(w == "facet") { in_facet = 1; vertices = 0; facet_line = number; }
      else if(w == "vertex")
      {
        if(!in_facet) { r.problem_line = number; r.problem = "a vertex outside a facet"; return; }
        for(int c = 0; c < 3; ++c)
        {
          std::string t;
          double x = 0;
          if(!(words >> t) || !parse_double(t, x) || !std::isfinite(x))
          {
            r.problem_line = number;
            r.problem = "a vertex needs three finite coordinates";
            return;
          }
        }
        if(++vertices > 3) { r.problem_line = number; r.problem = "a facet with more than three vertices"; return; }
      }
      else if(w == "endfacet")
      {
        if(vertices != 3) { r.problem_line = number; r.problem = "a facet with " + std::to_string(vertices) + " vertices"; return; }
        r.face_lines.push_back(facet_line);
        in_facet = 0;
      }
    }
    if(in_facet) { r.problem_line = number; r.problem = "the file ends inside a facet"; }
    return;
  }
  if(text.size() < 84)
  {
    r.problem_line = Surface_text_lines::NO_LINE;
    r.problem = "not an STL file: too short for a binary header (" + std::to_string(text.size()) + " bytes) and not ASCII";
    return;
  }
  if(!binary_size)
  {
    r.problem_line = Surface_text_lines::NO_LINE;
    r.problem = "a binary STL file announcing " + std::to_string(n) + " triangles must have " +
                std::to_string(84 + 50 * std::uint64_t(n)) + " bytes, this one has " + std::to_string(text.size());
    return;
  }
  for(std::uint32_t t = 0; t < n; ++t)
    for(int c = 3; c < 12; ++c)
    {
      float x;
      std::memcpy(&x, text.data() + 84 + 50 * std::size_t(t) + 4 * std::size_t(c), 4);
      if(!std::isfinite(x))
      {
        r.problem_line = Surface_text_lines::NO_LINE;
        r.problem = "triangle " + std::to_string(t) + " has a coordinate that is not finite";
        return;
      }
    }
}

} // namespace surface_lines_detail

/// Scans a surface file of extension `ext` (lower case: off, obj, ply, stl);
/// other formats are left unscanned. A file that cannot be opened is left
/// for the reader to report.
inline Surface_text_lines scan_surface_file(const std::string& file, const std::string& ext)
{
  Surface_text_lines r;
  if(ext == "off" || ext == "obj")
  {
    std::ifstream in(file);
    if(!in) return r;
    if(ext == "off") surface_lines_detail::scan_off(in, r);
    else surface_lines_detail::scan_obj(in, r);
  }
  else if(ext == "ply" || ext == "stl")
  {
    std::ifstream in(file, std::ios::binary);
    if(!in) return r;
    const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    if(ext == "ply") surface_lines_detail::scan_ply(text, r);
    else surface_lines_detail::scan_stl(text, r);
  }
  return r;
}

} // namespace vmo_tools

#endif
