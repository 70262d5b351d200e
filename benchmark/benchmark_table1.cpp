// SPDX-License-Identifier: GPL-3.0-or-later
// The paper's Table 1, reproduced: TetGen meshes of a unit cube (about 1.6K
// vertices / 7.4K tetrahedra and 10K / 53K) and of CGAL's hand and dragon
// samples (about 10K and 100K tetrahedra, and 5K for the dragon), each
// optimized with a fixed boundary, then conformal and isometric with the
// boundary sliding on the input surface, beside the paper's figures.
//
// The hand and dragon surfaces CGAL ships have poor triangles (TetGen on them
// directly leaves slivers under 0.2 degrees at the boundary), so their TetGen
// meshes are made from the boundary of a raw Mesh_3 mesh of the same size.
//
// usage: benchmark_table1 [--smoke] [--data DIR] [--cases cube-1K,...] [--iterations N] [--out FILE.md]
//                         [--save-meshes DIR]   (writes each start mesh, to rerun with vmo)
#include "mesh_generation.h"

#include <CGAL/Variational_mesh_optimization/optimize_tetrahedral_mesh.h>
#include <CGAL/Variational_mesh_optimization/tetrahedral_mesh_quality.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace VMO = CGAL::Variational_mesh_optimization;
using VMO::IO::Medit_mesh;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

struct Paper_row
{
  const char* name;
  int vertices, tets;
  double original[2], fixed[2], conformal[2], isometric[2];
};

// Table 1 of Jiao, Wang & Zha (min / max dihedral angles in degrees); the
// paper's "14.1.3" for the isometric Cube-1K maximum is read as 141.3.
const Paper_row paper[] = {
  {"cube-1K", 1603, 7417, {18.9, 149.3}, {22.1, 141.7}, {22.1, 141.7}, {22.4, 141.3}},
  {"cube-10K", 10246, 53068, {14.4, 157.0}, {19.6, 152.7}, {19.6, 152.7}, {19.9, 151.9}},
  {"hand-10K", 3144, 10000, {7.9, 164.4}, {7.9, 163.5}, {13.7, 160.9}, {13.9, 160.9}},
  {"hand-100K", 16649, 99995, {3.6, 174.6}, {3.6, 174.6}, {6.1, 171.0}, {6.4, 170.8}},
  {"dragon-5K", 1490, 4999, {8.0, 161.2}, {8.6, 160.3}, {12.1, 160.3}, {12.1, 161.1}},
  {"dragon-100K", 26436, 100000, {3.4, 174.7}, {3.4, 174.7}, {4.8, 171.7}, {4.8, 171.7}},
};

vmo_tools::Surface unit_cube()
{
  vmo_tools::Surface sm;
  std::vector<vmo_tools::Surface::Vertex_index> v;
  for(int x = 0; x < 2; ++x)
    for(int y = 0; y < 2; ++y)
      for(int z = 0; z < 2; ++z) v.push_back(sm.add_vertex(vmo_tools::Kernel::Point_3(x, y, z)));
  auto id = [](int x, int y, int z) { return x * 4 + y * 2 + z; };
  const int quads[6][4][3] = {{{0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}}, {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}},
                              {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}}, {{0, 1, 0}, {0, 1, 1}, {1, 1, 1}, {1, 1, 0}},
                              {{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0}}, {{1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}}};
  for(const auto& q : quads)
  {
    int c[4];
    for(int k = 0; k < 4; ++k) c[k] = id(q[k][0], q[k][1], q[k][2]);
    sm.add_face(v[c[0]], v[c[1]], v[c[2]]);
    sm.add_face(v[c[0]], v[c[2]], v[c[3]]);
  }
  return sm;
}

// A TetGen mesh with about `target` tetrahedra (the count grows like size^-3).
Medit_mesh make_case(const std::string& model, double target, const std::string& data)
{
  vmo_tools::Surface surface;
  if(model != "cube")
    surface = vmo_tools::read_closed_surface(data + "/meshes/" + (model == "hand" ? "hand.off" : "ChineseDragon-10kv.off"),
                                             /*close_holes=*/true);
  const double diagonal = model == "cube" ? std::sqrt(3.0) : vmo_tools::bounding_box_diagonal(surface);
  double size = diagonal / 20;
  Medit_mesh m;
  for(int step = 0; step < 6; ++step)
  {
    if(model == "cube") m = vmo_tools::tetgen_mesh(unit_cube(), size, /*keep_surface=*/false);
    else m = vmo_tools::tetgen_mesh(vmo_tools::boundary_surface(vmo_tools::raw_mesh_3(surface, size)), size);
    const double count = double(m.tetrahedra.size());
    if(std::abs(count - target) < 0.08 * target) break;
    size *= std::cbrt(count / target);
  }
  vmo_tools::orient_positively(m);
  return m;
}

struct Result
{
  VMO::Tetrahedral_mesh_quality q;
  double seconds = 0, distance = 0, volume_change = 0;
};

} // namespace

int main(int argc, char** argv)
{
  bool smoke = false;
  std::string data = VMO_DEFAULT_DATA_DIR, out, save_dir;
  std::vector<std::string> cases = {"cube-1K", "cube-10K", "hand-10K", "hand-100K", "dragon-5K", "dragon-100K"};
  int iterations = 20;
  for(int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if(i + 1 >= argc) { std::fprintf(stderr, "%s needs a value\n", a.c_str()); std::exit(2); }
      return argv[++i];
    };
    if(a == "--smoke") smoke = true;
    else if(a == "--data") data = value();
    else if(a == "--cases")
    {
      cases.clear();
      std::stringstream ss(value());
      for(std::string c; std::getline(ss, c, ',');) cases.push_back(c);
    }
    else if(a == "--iterations") iterations = std::stoi(value());
    else if(a == "--out") out = value();
    else if(a == "--save-meshes") save_dir = value();
    else { std::fprintf(stderr, "unknown option %s\n", a.c_str()); return 2; }
  }
  if(smoke) { cases = {"cube-1K"}; iterations = 3; }
  if(!save_dir.empty())
  {
    std::error_code error;
    std::filesystem::create_directories(save_dir, error);
    if(error) { std::fprintf(stderr, "%s: cannot create the directory: %s\n", save_dir.c_str(), error.message().c_str()); return 1; }
  }

  std::ostringstream table;
  table << "| case | vertices / tets | method | min / max dihedral | change of min / max | paper's change "
           "| volume ratio | distance to input / diagonal | volume change | seconds |\n"
           "|---|---|---|---|---|---|---|---|---|---|\n";
  int failures = 0;
  std::vector<std::string> verdicts;
  for(const std::string& name : cases)
  {
    const Paper_row* p = nullptr;
    for(const auto& row : paper)
      if(name == row.name) p = &row;
    if(!p) { std::fprintf(stderr, "unknown case %s\n", name.c_str()); return 2; }
    const std::string model = name.substr(0, name.find('-'));
    Medit_mesh mesh;
    try { mesh = make_case(model, p->tets, data); }
    catch(const std::exception& e) { std::fprintf(stderr, "%s\n", e.what()); return 1; }
    double diagonal = 0;
    {
      std::array<double, 3> lo = mesh.vertices[0], hi = mesh.vertices[0];
      for(const auto& v : mesh.vertices)
        for(int c = 0; c < 3; ++c) { lo[c] = std::min(lo[c], v[c]); hi[c] = std::max(hi[c], v[c]); }
      for(int c = 0; c < 3; ++c) diagonal += (hi[c] - lo[c]) * (hi[c] - lo[c]);
      diagonal = std::sqrt(diagonal);
    }
    std::fprintf(stderr, "%s: %zu vertices, %zu tetrahedra\n", name.c_str(), mesh.vertices.size(), mesh.tetrahedra.size());
    if(!save_dir.empty()) VMO::IO::write_medit_atomically(save_dir + "/" + name + ".mesh", mesh);
    std::vector<std::array<int, 4>> triangles;
    for(std::size_t t = 0; t < mesh.triangles.size(); ++t)
      triangles.push_back({mesh.triangles[t][0], mesh.triangles[t][1], mesh.triangles[t][2], mesh.triangle_references[t]});

    auto run = [&](const std::function<VMO::Optimization_result(std::vector<std::array<double, 3>>&)>& f) {
      Result r;
      auto points = mesh.vertices;
      const double t0 = now();
      if(f)
      {
        const VMO::Optimization_result o = f(points);
        r.distance = o.max_distance_to_input_boundary / diagonal;
        r.volume_change = o.max_relative_volume_change();
      }
      r.seconds = f ? now() - t0 : 0;
      r.q = VMO::tetrahedral_mesh_quality(points, mesh.tetrahedra);
      return r;
    };
    // The cube's edges and corners are features (60 degrees, the default);
    // the hand and the dragon have none, and on their coarse surfaces a 60
    // degree threshold would freeze hundreds of vertices, so there is no
    // detection. Like the paper, the volume is not bounded in the main rows
    // (vertices stay on the input surface; its chords cut curved parts, which
    // the "volume change" column shows); the last two rows keep it within 0.1%.
    const double feature_angle = model == "cube" ? 60.0 : 180.0;
    auto common = [&](double mu, bool fixed, double volume_tolerance) {
      return VMO::parameters::mu(mu)
        .fixed_boundary(fixed)
        .feature_angle(feature_angle)
        .volume_tolerance(volume_tolerance)
        .boundary_triangles(std::cref(triangles))
        .convergence_tolerance(0.0)
        .number_of_iterations(iterations);
    };
    auto optimize = [&](double mu, bool fixed, double volume_tolerance) {
      return [&, mu, fixed, volume_tolerance](std::vector<std::array<double, 3>>& pts) {
        return VMO::optimize_tetrahedral_mesh(pts, mesh.tetrahedra, common(mu, fixed, volume_tolerance));
      };
    };
    const Result original = run(nullptr);
    const Result fixed = run(optimize(1.0, true, 1.0));
    const Result conformal = run(optimize(1.0, false, 1.0));
    const Result isometric = run(optimize(0.5, false, 1.0));
    const Result bounded = run(optimize(1.0, false, 1e-3));
    const Result bounded_isometric = run(optimize(0.5, false, 1e-3));

    auto line = [&](const char* method, const Result& r, const double* paper_start, const double* paper_end) {
      char buf[640], change[64] = "", paper_change[64] = "", moved[64] = "-", volume[64] = "-";
      if(paper_end)
      {
        std::snprintf(change, sizeof change, "%+.1f / %+.1f", r.q.min_dihedral_angle - original.q.min_dihedral_angle,
                      r.q.max_dihedral_angle - original.q.max_dihedral_angle);
        std::snprintf(paper_change, sizeof paper_change, "%+.1f / %+.1f", paper_end[0] - paper_start[0],
                      paper_end[1] - paper_start[1]);
        std::snprintf(moved, sizeof moved, "%.1e", r.distance);
        std::snprintf(volume, sizeof volume, "%.4f%%", 100 * r.volume_change);
      }
      std::snprintf(buf, sizeof buf, "| %s | %zu / %zu | %s | %.2f / %.2f (paper %.1f / %.1f) | %s | %s | %.2f | %s | %s | %.3f |\n",
                    name.c_str(), mesh.vertices.size(), mesh.tetrahedra.size(), method, r.q.min_dihedral_angle,
                    r.q.max_dihedral_angle, (paper_end ? paper_end : paper_start)[0], (paper_end ? paper_end : paper_start)[1],
                    change, paper_change, r.q.volume_ratio, moved, volume, r.seconds);
      table << buf;
      std::fprintf(stderr, "%s", buf);
    };
    line("original", original, p->original, nullptr);
    line("fixed boundary", fixed, p->original, p->fixed);
    line("conformal with surface", conformal, p->original, p->conformal);
    line("isometric with surface", isometric, p->original, p->isometric);
    line("conformal with surface, volume within 0.1%", bounded, p->original, p->conformal);
    line("isometric with surface, volume within 0.1%", bounded_isometric, p->original, p->isometric);

    // The target: each sliding row improves min and max at least as much as the paper's.
    auto meets = [&](const Result& r, const double* paper_end) {
      return r.q.min_dihedral_angle - original.q.min_dihedral_angle >= paper_end[0] - p->original[0] - 1e-9 &&
             r.q.max_dihedral_angle - original.q.max_dihedral_angle <= paper_end[1] - p->original[1] + 1e-9 &&
             r.q.inverted_or_flat == 0;
    };
    const bool ok_c = meets(conformal, p->conformal), ok_i = meets(isometric, p->isometric);
    const bool ok_bc = meets(bounded, p->conformal), ok_bi = meets(bounded_isometric, p->isometric);
    auto word = [](bool ok) { return ok ? "meets" : "misses"; };
    verdicts.push_back(name + ": conformal " + word(ok_c) + " the paper's change, isometric " + word(ok_i) +
                       " it; with the volume within 0.1%, conformal " + word(ok_bc) + " it, isometric " + word(ok_bi) +
                       " it");
    if(fixed.q.inverted_or_flat || conformal.q.inverted_or_flat || isometric.q.inverted_or_flat ||
       bounded.q.inverted_or_flat || bounded.volume_change >= 1e-3 || bounded_isometric.q.inverted_or_flat ||
       bounded_isometric.volume_change >= 1e-3)
      ++failures;
    if(smoke && !(conformal.q.min_dihedral_angle > original.q.min_dihedral_angle)) ++failures;
  }
  table << "\n";
  for(const auto& v : verdicts) table << "- " << v << "\n";
  std::printf("%s", table.str().c_str());
  if(!out.empty())
  {
    std::ofstream f(out + ".tmp");
    f << "Table 1 reproduction, " << iterations << " iterations per run.\n\n" << table.str();
    f.close();
    std::rename((out + ".tmp").c_str(), out.c_str());
  }
  if(smoke) std::printf("%d passed, %d failed\n", failures ? 0 : 1, failures ? 1 : 0);
  return failures ? 1 : 0;
}
