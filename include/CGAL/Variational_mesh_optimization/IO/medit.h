// SPDX-License-Identifier: GPL-3.0-or-later
// Reading and writing MEDIT (.mesh) files, ASCII, dimension 3.
//
// The reader keeps everything the writer needs to give back the same file
// with new coordinates: vertex order, every element and every reference
// number, and the sections it does not interpret (kept verbatim, in order).
// A section the reader interprets may come more than once (Tetrahedra split
// in two, as the format allows): its records are appended in file order, and
// the writer gives them as one section where the first one stood. A second
// Vertices section is refused, as element indices could not tell which one
// they count in. Counts are checked against what the rest of the file can
// hold before anything is allocated. Errors name the file, the line and the
// problem.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_IO_MEDIT_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_IO_MEDIT_H

#include <algorithm>
#include <array>
#include <charconv>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <ostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <CGAL/Variational_mesh_optimization/IO/output_file.h>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace IO {

struct Medit_mesh
{
  std::string version = "1";
  std::vector<std::array<double, 3>> vertices;
  std::vector<int> vertex_references;
  std::vector<std::array<int, 2>> edges; // 0-based vertex indices
  std::vector<int> edge_references;
  std::vector<std::array<int, 3>> triangles;
  std::vector<int> triangle_references;
  std::vector<int> triangle_lines; // line of each triangle in the file, for messages
  std::vector<std::array<int, 4>> tetrahedra;
  std::vector<int> tetrahedron_references;
  std::vector<int> tetrahedron_lines; // line of each tetrahedron in the file, for messages
  std::vector<int> corners;            // 0-based vertex indices of the Corners section
  std::vector<int> required_vertices;  // 0-based vertex indices of the RequiredVertices section
  // Sections in file order; an uninterpreted one keeps its text.
  struct Section
  {
    std::string keyword;
    std::string verbatim; // empty for the interpreted sections
  };
  std::vector<Section> sections;
};

namespace internal_medit {

// A token is a view into the file's text, which the reader holds whole: a
// token list would cost tens of bytes per number (a 4M-tetrahedron file took
// 1.4 GB and 8 s to read that way).
struct Token
{
  std::string_view text;
  int line;
};

inline bool is_keyword(std::string_view t) { return !t.empty() && std::isalpha(static_cast<unsigned char>(t[0])); }

inline std::string lower(std::string_view s)
{
  std::string l(s);
  for(char& c : l) c = char(std::tolower(static_cast<unsigned char>(c)));
  return l;
}

// strtod and strtoll accept a leading '+', from_chars does not.
inline std::string_view without_plus(std::string_view t)
{
  if(t.size() > 1 && t[0] == '+' && t[1] != '+' && t[1] != '-') t.remove_prefix(1);
  return t;
}

// Where a number is read, for messages; spelled out only when one is needed.
struct Context
{
  const char* section = nullptr; // "Tetrahedra", ...; null for a plain `what`
  std::size_t record = 0, count = 0;
  const char* what = "";
  std::string str() const
  {
    if(!section) return what;
    return std::string("in ") + section + " record " + std::to_string(record) + " of " + std::to_string(count);
  }
};

class Reader
{
public:
  Reader(const std::string& file, std::string text) : file_(file), text_(std::move(text)) { advance(); }

  [[noreturn]] void fail(int line, const std::string& what) const
  {
    throw File_error(file_ + ":" + std::to_string(line) + ": " + what);
  }
  bool done() const { return next_.text.empty(); }
  const Token& peek() const { return next_; }
  // The line of the last token read, or of the file's last token at its end.
  int last_line() const { return last_line_; }

  Token next(const Context& context)
  {
    if(done()) fail(last_line(), "unexpected end of file " + context.str());
    const Token t = next_;
    last_line_ = t.line;
    advance();
    return t;
  }
  long long integer(const Context& context)
  {
    const Token tk = next(context);
    const std::string_view digits = without_plus(tk.text);
    long long v = 0;
    const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    if(error != std::errc() || end != digits.data() + digits.size())
      fail(tk.line, "expected an integer " + context.str() + ", found '" + std::string(tk.text) + "'");
    return v;
  }
  double real(const Context& context, int& line)
  {
    const Token tk = next(context);
    line = tk.line;
    const std::string_view digits = without_plus(tk.text);
    double v = 0;
    const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    // Out of range is not an error of the file's syntax: give it the value
    // strtod would (an infinity or a zero), which later checks name.
    if(error == std::errc::result_out_of_range && end == digits.data() + digits.size())
      return std::strtod(std::string(digits).c_str(), nullptr);
    if(error != std::errc() || end != digits.data() + digits.size())
      fail(tk.line, "expected a number " + context.str() + ", found '" + std::string(tk.text) + "'");
    return v;
  }
  // The number of records of a section of `tokens_per_record` tokens each,
  // refused when the rest of the file is too short to hold them (each token
  // takes a character and a separator), so a tiny file cannot make the
  // reader allocate gigabytes.
  std::size_t count(const std::string& section, std::size_t tokens_per_record)
  {
    const int line = done() ? last_line() : peek().line;
    const std::string what = "for the number of " + section;
    const long long n = integer({nullptr, 0, 0, what.c_str()});
    if(n < 0) fail(line, "negative number of " + section + ": " + std::to_string(n));
    const std::size_t most = (remaining_characters() + 1) / (2 * tokens_per_record);
    if(std::size_t(n) > most)
      fail(line, std::to_string(n) + " " + section + " announced, but the rest of the file (" +
                   std::to_string(remaining_characters()) + " characters) holds at most " + std::to_string(most) +
                   " (" + std::to_string(tokens_per_record) + (tokens_per_record == 1 ? " number" : " numbers") + " each)");
    return std::size_t(n);
  }
  // Characters from the next token to the end of the text.
  std::size_t remaining_characters() const
  {
    return done() ? 0 : text_.size() - std::size_t(next_.text.data() - text_.data());
  }
  // Reads a 1-based vertex index and returns it 0-based.
  int vertex_index(const Context& context, std::size_t number_of_vertices)
  {
    const int line = done() ? last_line() : peek().line;
    const long long v = integer(context);
    if(v < 1 || std::size_t(v) > number_of_vertices)
      fail(line, context.str() + " refers to vertex " + std::to_string(v) + "; vertices are numbered 1.." +
                   std::to_string(number_of_vertices));
    return int(v - 1);
  }
  // Collects the tokens of an uninterpreted section, line by line.
  std::string verbatim()
  {
    std::string text;
    int line = -1;
    while(!done() && !is_keyword(peek().text))
    {
      const Token tk = next({});
      if(line != -1) text += (tk.line == line) ? " " : "\n";
      text += tk.text;
      line = tk.line;
    }
    if(!text.empty()) text += "\n";
    return text;
  }

private:
  // Finds the token after the current one; '#' starts a comment to the end of its line.
  void advance()
  {
    const std::size_t n = text_.size();
    while(pos_ < n)
    {
      const char c = text_[pos_];
      if(c == '\n') { ++line_; ++pos_; }
      else if(c == '#') { while(pos_ < n && text_[pos_] != '\n') ++pos_; }
      else if(std::isspace(static_cast<unsigned char>(c))) ++pos_;
      else break;
    }
    const std::size_t begin = pos_;
    while(pos_ < n && text_[pos_] != '#' && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    next_ = {std::string_view(text_).substr(begin, pos_ - begin), line_};
  }

  std::string file_;
  std::string text_;
  std::size_t pos_ = 0;
  int line_ = 1;
  Token next_{{}, 1};
  int last_line_ = 1;
};

// Appends a section of elements of N vertices and a reference each.
template <std::size_t N>
void read_elements(Reader& r, const char* name, std::size_t number_of_vertices,
                   std::vector<std::array<int, N>>& elements, std::vector<int>& references,
                   std::vector<int>* lines = nullptr)
{
  const std::size_t n = r.count(name, N + 1), first = elements.size();
  elements.resize(first + n);
  references.resize(first + n);
  if(lines) lines->resize(first + n);
  for(std::size_t e = 0; e < n; ++e)
  {
    const Context context{name, e + 1, n};
    if(lines) (*lines)[first + e] = r.done() ? r.last_line() : r.peek().line;
    for(std::size_t k = 0; k < N; ++k) elements[first + e][k] = r.vertex_index(context, number_of_vertices);
    references[first + e] = int(r.integer(context));
  }
}

inline std::string read_whole_file(const std::string& file)
{
  std::ifstream in(file, std::ios::binary);
  if(!in) throw File_error(file + ": cannot open: " + std::strerror(errno));
  std::string text;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if(size > 0)
  {
    text.resize(std::size_t(size));
    in.seekg(0, std::ios::beg);
    in.read(&text[0], size);
    text.resize(std::size_t(in.gcount()));
  }
  if(in.bad()) throw File_error(file + ": cannot read: " + std::strerror(errno));
  return text;
}

// Whether `m` lists an interpreted section of this (lower-case) keyword.
inline bool has_section(const Medit_mesh& m, const std::string& keyword)
{
  for(const auto& s : m.sections)
    if(s.verbatim.empty() && lower(s.keyword) == keyword) return true;
  return false;
}

} // namespace internal_medit

/// Reads an ASCII MEDIT file. Throws File_error naming the file and line.
inline Medit_mesh read_medit(const std::string& file)
{
  using namespace internal_medit;
  std::string text = read_whole_file(file);
  // libMeshb's binary files start with the 32-bit integer 1 (their byte order).
  if(text.size() >= 4 && (text.compare(0, 4, std::string("\1\0\0\0", 4)) == 0 ||
                          text.compare(0, 4, std::string("\0\0\0\1", 4)) == 0))
    throw File_error(file + ": a binary MEDIT file (.meshb); only ASCII MEDIT files (.mesh) are read, convert it first");
  const std::size_t nul = text.find('\0');
  if(nul != std::string::npos)
    throw File_error(file + ": not a text file (a NUL byte at offset " + std::to_string(nul) + "); MEDIT files are ASCII");
  Reader r(file, std::move(text));
  Medit_mesh m;
  bool has_vertices = false, has_dimension = false, ended = false;
  while(!r.done() && !ended)
  {
    const Token token = r.next({});
    const std::string word(token.text);
    if(!is_keyword(word)) r.fail(token.line, "expected a section keyword, found '" + word + "'");
    const std::string k = lower(word);
    if(k == "meshversionformatted") { m.version = std::to_string(r.integer({nullptr, 0, 0, "after MeshVersionFormatted"})); }
    else if(k == "dimension")
    {
      const long long d = r.integer({nullptr, 0, 0, "after Dimension"});
      if(d != 3) r.fail(token.line, "dimension " + std::to_string(d) + " is not supported (only 3)");
      has_dimension = true;
    }
    else if(k == "vertices")
    {
      if(has_vertices) r.fail(token.line, "second Vertices section");
      const std::size_t n = r.count("vertices", 4);
      m.vertices.resize(n);
      m.vertex_references.resize(n);
      for(std::size_t v = 0; v < n; ++v)
      {
        const Context context{"Vertices", v + 1, n};
        int line = 0;
        for(int c = 0; c < 3; ++c)
        {
          m.vertices[v][c] = r.real(context, line);
          if(!std::isfinite(m.vertices[v][c]))
            r.fail(line, "vertex " + std::to_string(v + 1) + " has a non-finite coordinate");
        }
        m.vertex_references[v] = int(r.integer(context));
      }
      has_vertices = true;
      m.sections.push_back({"Vertices", ""});
    }
    else if(k == "edges" || k == "triangles" || k == "tetrahedra")
    {
      if(!has_vertices) r.fail(token.line, word + " before Vertices");
      const std::size_t nv = m.vertices.size();
      if(k == "edges") read_elements(r, "Edges", nv, m.edges, m.edge_references);
      if(k == "triangles") read_elements(r, "Triangles", nv, m.triangles, m.triangle_references, &m.triangle_lines);
      if(k == "tetrahedra") read_elements(r, "Tetrahedra", nv, m.tetrahedra, m.tetrahedron_references, &m.tetrahedron_lines);
      if(!has_section(m, k)) m.sections.push_back({word, ""});
    }
    else if(k == "corners" || k == "requiredvertices")
    {
      if(!has_vertices) r.fail(token.line, word + " before Vertices");
      std::vector<int>& list = k == "corners" ? m.corners : m.required_vertices;
      const char* name = k == "corners" ? "Corners" : "RequiredVertices";
      const std::size_t n = r.count(name, 1), first = list.size();
      list.resize(first + n);
      for(std::size_t i = 0; i < n; ++i)
        list[first + i] = r.vertex_index({name, i + 1, n}, m.vertices.size());
      if(!has_section(m, k)) m.sections.push_back({name, ""});
    }
    else if(k == "end") { ended = true; }
    else { m.sections.push_back({word, r.verbatim()}); }
  }
  if(!has_dimension && m.sections.empty()) throw File_error(file + ":1: not a MEDIT mesh (no Dimension, no Vertices)");
  if(!has_vertices) throw File_error(file + ":" + std::to_string(r.last_line()) + ": no Vertices section");
  return m;
}

/// The number of vertices of an element of a MEDIT section this library
/// does not optimize but whose vertices it must not move (Hexahedra in a
/// mixed mesh, second-order elements), or 0 for any other keyword.
inline int vertices_per_other_element(const std::string& keyword)
{
  static const std::map<std::string, int> counts = {
    {"quadrilaterals", 4}, {"pyramids", 5}, {"prisms", 6}, {"hexahedra", 8}, {"edgesp2", 3},
    {"trianglesp2", 6}, {"quadrilateralsq2", 9}, {"tetrahedrap2", 10}, {"hexahedraq2", 27}};
  const auto it = counts.find(internal_medit::lower(keyword));
  return it == counts.end() ? 0 : it->second;
}

/// The vertices (0-based, sorted, each once) of the elements of `m`'s other
/// sections that `vertices_per_other_element` knows: moving them would
/// change elements nobody checks, so the optimizers keep them in place.
/// `names` gets the keywords of the sections that have any. Throws
/// File_error when such a section does not hold its count of records of
/// vertex indices and a reference.
inline std::vector<int> vertices_of_other_elements(const Medit_mesh& m, const std::string& file,
                                                   std::vector<std::string>* names = nullptr)
{
  std::vector<int> vertices;
  for(const auto& section : m.sections)
  {
    const int k = section.verbatim.empty() ? 0 : vertices_per_other_element(section.keyword);
    if(k == 0) continue;
    std::istringstream in(section.verbatim);
    long long n = -1;
    in >> n;
    const auto bad = [&](const std::string& what) {
      throw File_error(file + ": section " + section.keyword + ": " + what);
    };
    if(!in || n < 0) bad("expected the number of elements");
    for(long long e = 0; e < n; ++e)
      for(int i = 0; i <= k; ++i)
      {
        long long v;
        if(!(in >> v))
          bad("expected " + std::to_string(n) + (n == 1 ? " record of " : " records of ") + std::to_string(k) +
              " vertex indices and a reference");
        if(i == k) continue; // the reference
        if(v < 1 || v > (long long)m.vertices.size())
          bad("element " + std::to_string(e + 1) + " refers to vertex " + std::to_string(v) + " but there are " +
              std::to_string(m.vertices.size()));
        vertices.push_back(int(v - 1));
      }
    if(n > 0 && names) names->push_back(section.keyword);
  }
  std::sort(vertices.begin(), vertices.end());
  vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
  return vertices;
}

/// Writes `m` as an ASCII MEDIT file to `out`.
inline void write_medit(std::ostream& out, const Medit_mesh& m)
{
  out << "MeshVersionFormatted " << m.version << "\nDimension 3\n";
  char buf[128];
  auto write_elements = [&](const char* name, const auto& elems, const std::vector<int>& refs) {
    out << name << "\n" << elems.size() << "\n";
    for(std::size_t e = 0; e < elems.size(); ++e)
    {
      for(int v : elems[e]) out << v + 1 << ' ';
      out << refs[e] << '\n';
    }
  };
  for(const auto& s : m.sections)
  {
    const std::string k = internal_medit::lower(s.keyword);
    if(!s.verbatim.empty()) out << s.keyword << "\n" << s.verbatim;
    else if(k == "vertices")
    {
      out << "Vertices\n" << m.vertices.size() << "\n";
      for(std::size_t v = 0; v < m.vertices.size(); ++v)
      {
        std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %d\n", m.vertices[v][0], m.vertices[v][1],
                      m.vertices[v][2], m.vertex_references[v]);
        out << buf;
      }
    }
    else if(k == "edges") write_elements("Edges", m.edges, m.edge_references);
    else if(k == "triangles") write_elements("Triangles", m.triangles, m.triangle_references);
    else if(k == "tetrahedra") write_elements("Tetrahedra", m.tetrahedra, m.tetrahedron_references);
    else if(k == "corners" || k == "requiredvertices")
    {
      const std::vector<int>& list = k == "corners" ? m.corners : m.required_vertices;
      out << s.keyword << "\n" << list.size() << "\n";
      for(int v : list) out << v + 1 << '\n';
    }
    else out << s.keyword << "\n"; // an uninterpreted section without records
  }
  out << "End\n";
}

/// Writes `m` to `file` with `write_output`: atomically for a regular file
/// (a temporary file renamed at the end, so a failure leaves no partial
/// output), directly to a device or pipe.
inline void write_medit_atomically(const std::string& file, const Medit_mesh& m)
{
  write_output(file, [&](std::ostream& out) { write_medit(out, m); });
}

} // namespace IO
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
