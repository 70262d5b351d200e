// Reading and writing MEDIT (.mesh) files, ASCII, dimension 3.
//
// The reader keeps everything the writer needs to give back the same file
// with new coordinates: vertex order, every element and every reference
// number, and the sections it does not interpret (kept verbatim, in order).
// Errors name the file, the line and the problem.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_IO_MEDIT_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_IO_MEDIT_H

#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace IO {

/// A problem with an input or output file; what() reads "FILE:LINE: problem".
struct File_error : std::runtime_error
{
  using std::runtime_error::runtime_error;
};

struct Medit_mesh
{
  std::string version = "1";
  std::vector<std::array<double, 3>> vertices;
  std::vector<int> vertex_references;
  std::vector<std::array<int, 2>> edges; // 0-based vertex indices
  std::vector<int> edge_references;
  std::vector<std::array<int, 3>> triangles;
  std::vector<int> triangle_references;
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

struct Token
{
  std::string text;
  int line;
};

inline std::vector<Token> tokenize(std::istream& in)
{
  std::vector<Token> tokens;
  std::string line;
  int number = 0;
  while(std::getline(in, line))
  {
    ++number;
    const std::size_t hash = line.find('#');
    if(hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::string t;
    while(ls >> t) tokens.push_back({t, number});
  }
  return tokens;
}

inline bool is_keyword(const std::string& t) { return !t.empty() && std::isalpha(static_cast<unsigned char>(t[0])); }

inline std::string lower(std::string s)
{
  for(char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

class Reader
{
public:
  Reader(const std::string& file, std::vector<Token> tokens) : file_(file), t_(std::move(tokens)) {}

  [[noreturn]] void fail(int line, const std::string& what) const
  {
    throw File_error(file_ + ":" + std::to_string(line) + ": " + what);
  }
  bool done() const { return i_ >= t_.size(); }
  const Token& peek() const { return t_[i_]; }
  int last_line() const { return t_.empty() ? 1 : t_.back().line; }

  const Token& next(const std::string& context)
  {
    if(done()) fail(last_line(), "unexpected end of file " + context);
    return t_[i_++];
  }
  long long integer(const std::string& context)
  {
    const Token& tk = next(context);
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(tk.text.c_str(), &end, 10);
    if(*end != '\0' || errno == ERANGE || tk.text.empty())
      fail(tk.line, "expected an integer " + context + ", found '" + tk.text + "'");
    return v;
  }
  double real(const std::string& context, int& line)
  {
    const Token& tk = next(context);
    line = tk.line;
    char* end = nullptr;
    const double v = std::strtod(tk.text.c_str(), &end);
    if(*end != '\0' || tk.text.empty()) fail(tk.line, "expected a number " + context + ", found '" + tk.text + "'");
    return v;
  }
  std::size_t count(const std::string& section)
  {
    const int line = done() ? last_line() : peek().line;
    const long long n = integer("for the number of " + section);
    if(n < 0) fail(line, "negative number of " + section + ": " + std::to_string(n));
    return std::size_t(n);
  }
  // Reads a 1-based vertex index and returns it 0-based.
  int vertex_index(const std::string& context, std::size_t number_of_vertices)
  {
    const int line = done() ? last_line() : peek().line;
    const long long v = integer(context);
    if(v < 1 || std::size_t(v) > number_of_vertices)
      fail(line, context + " refers to vertex " + std::to_string(v) + "; vertices are numbered 1.." +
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
      const Token& tk = t_[i_++];
      if(line != -1) text += (tk.line == line) ? " " : "\n";
      text += tk.text;
      line = tk.line;
    }
    if(!text.empty()) text += "\n";
    return text;
  }

private:
  std::string file_;
  std::vector<Token> t_;
  std::size_t i_ = 0;
};

template <std::size_t N>
void read_elements(Reader& r, const std::string& name, std::size_t number_of_vertices,
                   std::vector<std::array<int, N>>& elements, std::vector<int>& references,
                   std::vector<int>* lines = nullptr)
{
  const std::size_t n = r.count(name);
  elements.resize(n);
  references.resize(n);
  if(lines) lines->resize(n);
  const std::string singular = name.substr(0, name.size() - (name.back() == 's' ? 1 : 0));
  for(std::size_t e = 0; e < n; ++e)
  {
    const std::string context = "in " + name + " record " + std::to_string(e + 1) + " of " + std::to_string(n);
    if(lines) (*lines)[e] = r.done() ? r.last_line() : r.peek().line;
    for(std::size_t k = 0; k < N; ++k) elements[e][k] = r.vertex_index(context, number_of_vertices);
    references[e] = int(r.integer(context));
  }
}

} // namespace internal_medit

/// Reads an ASCII MEDIT file. Throws File_error naming the file and line.
inline Medit_mesh read_medit(const std::string& file)
{
  using namespace internal_medit;
  std::ifstream in(file);
  if(!in) throw File_error(file + ": cannot open: " + std::strerror(errno));
  Reader r(file, tokenize(in));
  Medit_mesh m;
  bool has_vertices = false, has_dimension = false, ended = false;
  while(!r.done() && !ended)
  {
    const Token keyword = r.next("");
    if(!is_keyword(keyword.text)) r.fail(keyword.line, "expected a section keyword, found '" + keyword.text + "'");
    const std::string k = lower(keyword.text);
    if(k == "meshversionformatted") { m.version = std::to_string(r.integer("after MeshVersionFormatted")); }
    else if(k == "dimension")
    {
      const long long d = r.integer("after Dimension");
      if(d != 3) r.fail(keyword.line, "dimension " + std::to_string(d) + " is not supported (only 3)");
      has_dimension = true;
    }
    else if(k == "vertices")
    {
      if(has_vertices) r.fail(keyword.line, "second Vertices section");
      const std::size_t n = r.count("vertices");
      m.vertices.resize(n);
      m.vertex_references.resize(n);
      for(std::size_t v = 0; v < n; ++v)
      {
        const std::string context = "in Vertices record " + std::to_string(v + 1) + " of " + std::to_string(n);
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
      if(!has_vertices) r.fail(keyword.line, keyword.text + " before Vertices");
      const std::size_t nv = m.vertices.size();
      if(k == "edges") read_elements(r, "Edges", nv, m.edges, m.edge_references);
      if(k == "triangles") read_elements(r, "Triangles", nv, m.triangles, m.triangle_references);
      if(k == "tetrahedra") read_elements(r, "Tetrahedra", nv, m.tetrahedra, m.tetrahedron_references, &m.tetrahedron_lines);
      m.sections.push_back({keyword.text, ""});
    }
    else if(k == "corners" || k == "requiredvertices")
    {
      if(!has_vertices) r.fail(keyword.line, keyword.text + " before Vertices");
      std::vector<int>& list = k == "corners" ? m.corners : m.required_vertices;
      const std::string name = k == "corners" ? "Corners" : "RequiredVertices";
      const std::size_t n = r.count(name);
      list.resize(n);
      for(std::size_t i = 0; i < n; ++i)
        list[i] = r.vertex_index("in " + name + " record " + std::to_string(i + 1) + " of " + std::to_string(n),
                                 m.vertices.size());
      m.sections.push_back({name, ""});
    }
    else if(k == "end") { ended = true; }
    else { m.sections.push_back({keyword.text, r.verbatim()}); }
  }
  if(!has_dimension && m.sections.empty()) throw File_error(file + ":1: not a MEDIT mesh (no Dimension, no Vertices)");
  if(!has_vertices) throw File_error(file + ":" + std::to_string(r.last_line()) + ": no Vertices section");
  return m;
}

/// Writes `m` to `file` atomically: to a temporary file in the same folder,
/// then renamed over `file`, so a failure leaves no partial output.
inline void write_medit_atomically(const std::string& file, const Medit_mesh& m)
{
  const std::string tmp = file + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp);
    if(!out) throw File_error(file + ": cannot write: " + std::strerror(errno));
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
      if(k == "vertices")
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
      else out << s.keyword << "\n" << s.verbatim;
    }
    out << "End\n";
    out.flush();
    if(!out)
    {
      std::remove(tmp.c_str());
      throw File_error(file + ": write failed");
    }
  }
  if(std::rename(tmp.c_str(), file.c_str()) != 0)
  {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw File_error(file + ": cannot rename the temporary output into place: " + why);
  }
}

/// True if `a` and `b` name the same existing file.
inline bool same_file(const std::string& a, const std::string& b)
{
  struct stat sa, sb;
  if(::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0) return false;
  return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

} // namespace IO
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
