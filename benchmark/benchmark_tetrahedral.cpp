// SPDX-License-Identifier: GPL-3.0-or-later
// Benchmark: the variational optimizer against CGAL's Mesh_3 optimizers and
// a Laplacian smoother, each from the same raw Mesh_3 mesh (regenerated for
// every method: Mesh_3 is deterministic, and copying a C3T3 is not safe in
// CGAL 5.5). The boundary is fixed for this optimizer (but in the "sliding"
// rows) and for the Laplacian.
//
// usage: benchmark_tetrahedral [--smoke] [--data DIR] [--models hand,dragon,elephant]
//                              [--sizes 10000,100000] [--iterations N] [--speed-tets N]
//                              (models: hand, dragon, elephant, fandisk, fandisk-features:
//                              fandisk with its sharp edges protected, detect_features(60))
//                              [--threads N] [--boundary-heavy hand,elephant,fandisk] [--out FILE.md]
// --threads N caps the threads of every run, the speed section's too
// (default: all the machine's).
// --speed-tets N adds the speed section: the kernel alone (array front end)
// on a raw Mesh_3 mesh of the hand with about N tetrahedra, on 1 and 2
// threads, against the Laplacian rule with the same step control, all
// measured in the same run.
// --boundary-heavy MODELS adds the section on meshes with no interior
// vertex: TetGen's mesh of each surface without added points, against a
// raw Mesh_3 mesh of about as many tetrahedra, both with vmo's defaults
// (sliding boundary) and with caps removed, in the same run.
#include "mesh_generation.h"

#include <CGAL/Variational_mesh_optimization/optimize_tetrahedral_mesh.h>
#include <CGAL/Variational_mesh_optimization/tetrahedral_mesh_quality.h>
#include <CGAL/exude_mesh_3.h>
#include <CGAL/lloyd_optimize_mesh_3.h>
#include <CGAL/odt_optimize_mesh_3.h>
#include <CGAL/perturb_mesh_3.h>
#include <CGAL/variational_optimize_mesh_3.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/global_control.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace VMO = CGAL::Variational_mesh_optimization;
using vmo_tools::C3T3;

namespace {

double now()
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Measure
{
  VMO::Tetrahedral_mesh_quality all, movable;
};

// Quality of the cells in the complex, and of those with a vertex inside a
// subdomain (the ones a fixed-boundary optimizer can change).
template <class Complex>
Measure measure(const Complex& c3t3)
{
  const auto& tr = c3t3.triangulation();
  std::map<typename Complex::Vertex_handle, int> id;
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<int, 4>> tets;
  std::vector<char> movable;
  for(auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c)
  {
    std::array<int, 4> t;
    bool m = false;
    for(int k = 0; k < 4; ++k)
    {
      auto v = c->vertex(k);
      auto it = id.find(v);
      if(it == id.end())
      {
        const auto& p = tr.point(v).point();
        it = id.emplace(v, int(points.size())).first;
        points.push_back({p.x(), p.y(), p.z()});
      }
      t[k] = it->second;
      m = m || c3t3.in_dimension(v) == 3;
    }
    tets.push_back(t);
    movable.push_back(m);
  }
  Measure r;
  r.all = VMO::tetrahedral_mesh_quality(points, tets);
  r.movable = VMO::tetrahedral_mesh_quality(points, tets, [&](std::size_t t) { return movable[t] != 0; });
  return r;
}

template <class T>
struct Complex_tag
{
  using type = T;
};

struct Row
{
  std::string mesh, method;
  std::size_t tets = 0;
  Measure q;
  double seconds = 0;
  int iterations = 0;
};

std::string format_row(const Row& r)
{
  char buf[512];
  const double per = r.iterations > 0 ? r.seconds / r.iterations / (r.tets / 1e6) : 0;
  std::snprintf(buf, sizeof buf, "| %s | %s | %zu | %.2f / %.2f | %.2f / %.2f | %zu / %zu | %.3f | %s |", r.mesh.c_str(),
                r.method.c_str(), r.tets, r.q.all.min_dihedral_angle, r.q.all.max_dihedral_angle,
                r.q.movable.min_dihedral_angle, r.q.movable.max_dihedral_angle,
                r.q.all.tetrahedra_with_min_angle_below_10, r.q.all.tetrahedra_with_max_angle_above_170, r.seconds,
                r.iterations > 0 ? (std::to_string(per).substr(0, 6)).c_str() : "-");
  return buf;
}

} // namespace

int main(int argc, char** argv)
{
  bool smoke = false;
  std::string data = VMO_DEFAULT_DATA_DIR, out;
  std::vector<std::string> models = {"hand", "dragon", "elephant"};
  std::vector<double> sizes = {10000, 100000};
  int iterations = 10;
  double speed_tets = 0;
  int threads = 0;
  std::vector<std::string> boundary_heavy;
  auto split = [](const std::string& s) {
    std::vector<std::string> parts;
    std::stringstream ss(s);
    std::string p;
    while(std::getline(ss, p, ',')) parts.push_back(p);
    return parts;
  };
  for(int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if(i + 1 >= argc) { std::fprintf(stderr, "%s needs a value\n", a.c_str()); std::exit(2); }
      return argv[++i];
    };
    if(a == "--smoke") smoke = true;
    else if(a == "--data") data = value();
    else if(a == "--models") models = split(value());
    else if(a == "--sizes") { sizes.clear(); for(auto& s : split(value())) sizes.push_back(std::stod(s)); }
    else if(a == "--iterations") iterations = std::stoi(value());
    else if(a == "--out") out = value();
    else if(a == "--speed-tets") speed_tets = std::stod(value());
    else if(a == "--threads") threads = std::stoi(value());
    else if(a == "--boundary-heavy") boundary_heavy = split(value());
    else { std::fprintf(stderr, "unknown option %s\n", a.c_str()); return 2; }
  }
  if(smoke) { models = {"hand"}; sizes = {3000}; iterations = 2; speed_tets = 3000; boundary_heavy = {"hand"}; }
#ifdef CGAL_LINKED_WITH_TBB
  std::unique_ptr<tbb::global_control> thread_cap;
  if(threads > 0)
    thread_cap = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
#endif
  const std::map<std::string, std::string> files = {
    {"hand", "hand.off"}, {"dragon", "ChineseDragon-10kv.off"}, {"elephant", "elephant.off"}, {"fandisk", "fandisk.off"},
    {"fandisk-features", "fandisk.off"}};

  std::vector<Row> rows;
  double pipeline_vmo_seconds = 0;
  std::vector<std::string> notes;
  for(const auto& model : models)
  {
    vmo_tools::Surface surface;
    try { surface = vmo_tools::read_closed_surface(data + "/meshes/" + files.at(model), /*close_holes=*/true); }
    catch(const std::exception& e) { std::fprintf(stderr, "%s\n", e.what()); return 1; }
    // Every method starts from the same mesh, made by `make_mesh` (Mesh_3
    // with or without protected features) for the complex type of `tag`.
    auto bench = [&](auto tag, const auto& make_mesh, auto& domain) {
      using Complex = typename decltype(tag)::type;
      for(double target : sizes)
      {
        // Find the Mesh_3 size that gives about `target` tetrahedra
        // (the count grows like size^-3).
        double size = vmo_tools::bounding_box_diagonal(surface) / 20;
        std::size_t count = 0;
        for(int step = 0; step < 4; ++step)
        {
          Complex probe;
          make_mesh(surface, size, probe);
          count = probe.number_of_cells_in_complex();
          if(std::abs(double(count) - target) < 0.15 * target) break;
          size *= std::cbrt(double(count) / target);
        }
        char label[64];
        std::snprintf(label, sizeof label, "%s-%.0fK", model.c_str(), target / 1000);
        std::fprintf(stderr, "%s: Mesh_3 size %.5g gives %zu tetrahedra\n", label, size, count);

        auto run = [&](const std::string& method, int its, const std::function<void(Complex&)>& f) {
          Complex c3t3;
          make_mesh(surface, size, c3t3);
          const double t0 = now();
          f(c3t3);
          Row r;
          r.seconds = now() - t0;
          r.mesh = label;
          r.method = method;
          r.iterations = its;
          r.tets = c3t3.number_of_cells_in_complex();
          r.q = measure(c3t3);
          rows.push_back(r);
          std::fprintf(stderr, "%s\n", format_row(r).c_str());
        };
        run("raw Mesh_3", 0, [](Complex&) {});
        run("VMO conformal", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(1.0).convergence_tolerance(0.0).number_of_iterations(iterations));
        });
        run("VMO isometric", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(0.5).convergence_tolerance(0.0).number_of_iterations(iterations));
        });
        run("VMO conformal, sliding surface", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(
            c, VMO::parameters::mu(1.0).fixed_boundary(false).convergence_tolerance(0.0).number_of_iterations(iterations));
        });
        // The triangulation then covers the domain only (remove_cells_outside_complex.h).
        run("VMO conformal, sliding, outside cells removed", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(1.0)
                                                 .fixed_boundary(false)
                                                 .remove_outside_cells(true)
                                                 .convergence_tolerance(0.0)
                                                 .number_of_iterations(iterations));
        });
        // Flat boundary caps, which no move along the surface opens, leave
        // the complex (the tets column counts what is left).
        run("VMO conformal, sliding, caps removed (170 degrees)", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(1.0)
                                                 .fixed_boundary(false)
                                                 .remove_boundary_caps(170.0)
                                                 .convergence_tolerance(0.0)
                                                 .number_of_iterations(iterations));
        });
        run("VMO conformal, sliding, caps and outside cells removed", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(1.0)
                                                 .fixed_boundary(false)
                                                 .remove_boundary_caps(170.0)
                                                 .remove_outside_cells(true)
                                                 .convergence_tolerance(0.0)
                                                 .number_of_iterations(iterations));
        });
        run("VMO conformal, sliding, volume unbounded", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(1.0)
                                                 .fixed_boundary(false)
                                                 .volume_tolerance(1.0)
                                                 .convergence_tolerance(0.0)
                                                 .number_of_iterations(iterations));
        });
        // Off the surface by at most 1e-3 of the diagonal: caps can be repaired.
        const double tolerance = 1e-3 * vmo_tools::bounding_box_diagonal(surface);
        run("VMO conformal, sliding, surface tolerance 1e-3 diag, volume unbounded", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(1.0)
                                                 .fixed_boundary(false)
                                                 .surface_tolerance(tolerance)
                                                 .volume_tolerance(1.0)
                                                 .convergence_tolerance(0.0)
                                                 .number_of_iterations(iterations));
        });
        // Both: caps can open (dents are no longer held back by the hull or
        // outside cells), the volume still within 0.1%.
        run("VMO conformal, sliding, surface tolerance 1e-3 diag, outside cells removed", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(1.0)
                                                 .fixed_boundary(false)
                                                 .surface_tolerance(tolerance)
                                                 .remove_outside_cells(true)
                                                 .convergence_tolerance(0.0)
                                                 .number_of_iterations(iterations));
        });
        run("Laplacian, same step control", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::direction_rule(VMO::Direction_rule::LAPLACIAN)
                                                 .worst_element_guard(false)
                                                 .convergence_tolerance(0.0)
                                                 .number_of_iterations(iterations));
        });
        // Close to a "smart" Laplacian: moves that would worsen the worst
        // element are cut back by the same guard.
        run("Laplacian, same step control + guard", iterations, [&](Complex& c) {
          CGAL::variational_optimize_mesh_3(c, VMO::parameters::direction_rule(VMO::Direction_rule::LAPLACIAN)
                                                 .convergence_tolerance(0.0)
                                                 .number_of_iterations(iterations));
        });
        namespace P = CGAL::parameters;
  #if CGAL_VERSION_MAJOR >= 6
        run("CGAL odt_optimize_mesh_3", iterations, [&](Complex& c) {
          CGAL::odt_optimize_mesh_3(c, domain, P::max_iteration_number(iterations).convergence(0).freeze_bound(0));
        });
        run("CGAL lloyd_optimize_mesh_3", iterations, [&](Complex& c) {
          CGAL::lloyd_optimize_mesh_3(c, domain, P::max_iteration_number(iterations).convergence(0).freeze_bound(0));
        });
        if(!smoke)
        {
          run("CGAL perturb_mesh_3", 0, [&](Complex& c) { CGAL::perturb_mesh_3(c, domain); });
          run("CGAL exude_mesh_3", 0, [&](Complex& c) { CGAL::exude_mesh_3(c); });
        }
  #else
        run("CGAL odt_optimize_mesh_3", iterations, [&](Complex& c) {
          CGAL::odt_optimize_mesh_3(c, domain, P::max_iteration_number = iterations, P::convergence = 0, P::freeze_bound = 0);
        });
        run("CGAL lloyd_optimize_mesh_3", iterations, [&](Complex& c) {
          CGAL::lloyd_optimize_mesh_3(c, domain, P::max_iteration_number = iterations, P::convergence = 0, P::freeze_bound = 0);
        });
        if(!smoke)
        {
          run("CGAL perturb_mesh_3", 0, [&](Complex& c) { CGAL::perturb_mesh_3(c, domain); });
          run("CGAL exude_mesh_3", 0, [&](Complex& c) { CGAL::exude_mesh_3(c); });
        }
  #endif
        if(!smoke)
        {
          // Post-processing an already good mesh: the guard must keep it from
          // getting worse. Each pipeline is deterministic, so its row is the
          // start of the two after it.
          auto post_process = [&](const std::string& name, const std::function<void(Complex&)>& pipeline) {
            run(name, 0, pipeline);
            run("  then VMO conformal", iterations, [&](Complex& c) {
              pipeline(c);
              const double t0 = now();
              CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(1.0).number_of_iterations(iterations));
              pipeline_vmo_seconds = now() - t0;
            });
            rows.back().seconds = pipeline_vmo_seconds;
            run("  then VMO conformal, sliding surface", iterations, [&](Complex& c) {
              pipeline(c);
              const double t0 = now();
              CGAL::variational_optimize_mesh_3(c, VMO::parameters::mu(1.0).fixed_boundary(false).number_of_iterations(iterations));
              pipeline_vmo_seconds = now() - t0;
            });
            rows.back().seconds = pipeline_vmo_seconds;
            run("  then VMO conformal, sliding, outside cells removed", iterations, [&](Complex& c) {
              pipeline(c);
              const double t0 = now();
              CGAL::variational_optimize_mesh_3(
                c, VMO::parameters::mu(1.0).fixed_boundary(false).remove_outside_cells(true).number_of_iterations(iterations));
              pipeline_vmo_seconds = now() - t0;
            });
            rows.back().seconds = pipeline_vmo_seconds;
          };
          post_process("CGAL ODT + perturb + exude", [&](Complex& c) {
  #if CGAL_VERSION_MAJOR >= 6
            CGAL::odt_optimize_mesh_3(c, domain, P::max_iteration_number(iterations));
  #else
            CGAL::odt_optimize_mesh_3(c, domain, P::max_iteration_number = iterations);
  #endif
            CGAL::perturb_mesh_3(c, domain);
            CGAL::exude_mesh_3(c);
          });
          // What make_mesh_3 does by default after refinement.
          post_process("CGAL perturb + exude (make_mesh_3 default)", [&](Complex& c) {
            CGAL::perturb_mesh_3(c, domain);
            CGAL::exude_mesh_3(c);
          });
        }
      }
    };
    if(model == "fandisk-features")
    {
      vmo_tools::Feature_domain domain(surface);
      domain.detect_features(60);
      bench(Complex_tag<vmo_tools::Feature_c3t3>{}, vmo_tools::make_raw_mesh_3_with_features, domain);
    }
    else
    {
      vmo_tools::Domain domain(surface);
      bench(Complex_tag<C3T3>{}, vmo_tools::make_raw_mesh_3, domain);
    }
  }

  // ---------------------------------------------------------------- speed
  std::ostringstream speed;
  if(speed_tets > 0)
  {
    const vmo_tools::Surface surface = vmo_tools::read_closed_surface(data + "/meshes/hand.off");
    double size = vmo_tools::bounding_box_diagonal(surface) / 20;
    VMO::IO::Medit_mesh raw;
    for(int step = 0; step < 4; ++step)
    {
      raw = vmo_tools::raw_mesh_3(surface, size);
      if(std::abs(double(raw.tetrahedra.size()) - speed_tets) < 0.1 * speed_tets) break;
      size *= std::cbrt(double(raw.tetrahedra.size()) / speed_tets);
    }
    struct Timing { std::string name; double kernel = 0, total = 0; std::size_t memory = 0; };
    std::vector<Timing> timings;
    auto time_run = [&](const std::string& name, int threads, auto params) {
      auto points = raw.vertices;
#ifdef CGAL_LINKED_WITH_TBB
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
#endif
      const double t0 = now();
      const VMO::Optimization_result r = VMO::optimize_tetrahedral_mesh(points, raw.tetrahedra, params);
      Timing t;
      t.name = name;
      t.total = now() - t0;
      t.kernel = r.history.back().seconds - r.history.front().seconds;
      t.memory = r.working_memory_bytes;
      timings.push_back(t);
      std::fprintf(stderr, "%s: kernel %.3f s, total %.3f s\n", name.c_str(), t.kernel, t.total);
    };
    auto newton = VMO::parameters::mu(1.0).convergence_tolerance(0.0).number_of_iterations(iterations);
    auto laplacian = VMO::parameters::direction_rule(VMO::Direction_rule::LAPLACIAN)
                       .worst_element_guard(false)
                       .convergence_tolerance(0.0)
                       .number_of_iterations(iterations);
    time_run("VMO conformal, 1 thread", 1, newton);
    time_run("VMO conformal, 2 threads", 2, newton);
    time_run("Laplacian, same step control, 2 threads", 2, laplacian);
    const double mtets = raw.tetrahedra.size() / 1e6;
    char line[512];
    std::snprintf(line, sizeof line, "Speed on a raw Mesh_3 mesh of the hand: %zu vertices, %zu tetrahedra, %d iterations.\n\n",
                  raw.vertices.size(), raw.tetrahedra.size(), iterations);
    speed << line << "| run | kernel seconds | s / iteration / M tets | with extraction, seconds | working memory, bytes / vertex |\n|---|---|---|---|---|\n";
    for(const auto& t : timings)
    {
      std::snprintf(line, sizeof line, "| %s | %.3f | %.4f | %.3f | %.0f |\n", t.name.c_str(), t.kernel,
                    t.kernel / iterations / mtets, t.total, double(t.memory) / raw.vertices.size());
      speed << line;
    }
    std::snprintf(line, sizeof line, "\nSpeed-up from 1 to 2 threads: %.2fx. VMO / Laplacian time per iteration (2 threads): %.2f.\n",
                  timings[0].kernel / timings[1].kernel, timings[1].kernel / timings[2].kernel);
    speed << line;
  }

  // ------------------------------------------------------- boundary-heavy
  std::ostringstream heavy;
  if(!boundary_heavy.empty())
  {
    heavy << "Meshes with no interior vertex (TetGen, no added point) against raw Mesh_3 meshes of about as many "
             "tetrahedra, sliding boundary, "
          << iterations << " iterations.\n\n"
          << "| mesh | vertices (on the boundary) | tets | caps removed at | min / max dihedral | seconds | iterations | s / "
             "iteration / M tets | seconds / Mesh_3's |\n|---|---|---|---|---|---|---|---|---|\n";
    for(const auto& model : boundary_heavy)
    {
      const vmo_tools::Surface surface = vmo_tools::read_closed_surface(data + "/meshes/" + files.at(model), true);
      const VMO::IO::Medit_mesh only_surface =
        vmo_tools::tetgen_mesh(surface, 1.0, true, model, vmo_tools::Tetgen_points::SURFACE_ONLY);
      double size = vmo_tools::bounding_box_diagonal(surface) / 20;
      VMO::IO::Medit_mesh ordinary;
      for(int step = 0; step < 4; ++step)
      {
        ordinary = vmo_tools::raw_mesh_3(surface, size);
        const double ratio = double(ordinary.tetrahedra.size()) / double(only_surface.tetrahedra.size());
        if(std::abs(ratio - 1) < 0.1) break;
        size *= std::cbrt(ratio);
      }
      for(double caps : {0.0, 160.0})
      {
        double mesh_3_seconds = 0;
        for(const VMO::IO::Medit_mesh* m : {static_cast<const VMO::IO::Medit_mesh*>(&ordinary), &only_surface})
        {
          auto points = m->vertices;
          auto tets = m->tetrahedra;
          std::vector<char> on_boundary(points.size(), 0);
          for(const auto& f : VMO::internal::boundary_faces(tets))
            for(auto v : f) on_boundary[v] = 1;
          const double t0 = now();
          const VMO::Optimization_result r = VMO::optimize_tetrahedral_mesh(
            points, tets,
            VMO::parameters::fixed_boundary(false).remove_boundary_caps(caps).convergence_tolerance(0.0).number_of_iterations(
              iterations));
          const double seconds = now() - t0;
          std::vector<char> removed(tets.size(), 0);
          for(std::size_t t : r.removed_caps) removed[t] = 1;
          std::vector<std::array<int, 4>> kept;
          for(std::size_t t = 0; t < tets.size(); ++t)
            if(!removed[t]) kept.push_back(tets[t]);
          const VMO::Tetrahedral_mesh_quality q = VMO::tetrahedral_mesh_quality(points, kept);
          const bool mesh_3 = m == &ordinary;
          // Caps are removed between runs of the optimizer, up to three.
          const int done = r.history.empty() ? 0 : r.history.back().iteration;
          if(mesh_3) mesh_3_seconds = seconds;
          char line[512];
          std::snprintf(line, sizeof line, "| %s, %s | %zu (%zu) | %zu | %s | %.2f / %.2f | %.3f | %d | %.4f | %.2f |\n",
                        model.c_str(), mesh_3 ? "Mesh_3" : "TetGen, no interior vertex", points.size(),
                        std::size_t(std::count(on_boundary.begin(), on_boundary.end(), 1)), tets.size(),
                        caps > 0 ? "160°" : "-", q.min_dihedral_angle, q.max_dihedral_angle, seconds, done,
                        seconds / (std::max)(done, 1) / (tets.size() / 1e6), seconds / mesh_3_seconds);
          heavy << line;
          std::fprintf(stderr, "%s", line);
        }
      }
    }
  }

  std::ostringstream table;
  table << "| mesh | method | tets | min / max dihedral (all) | min / max dihedral (tets with a free vertex) "
           "| tets < 10° / > 170° | seconds | s / iteration / M tets |\n|---|---|---|---|---|---|---|---|\n";
  for(const auto& r : rows) table << format_row(r) << "\n";
  if(speed_tets > 0) table << "\n" << speed.str();
  if(!boundary_heavy.empty()) table << "\n" << heavy.str();
  std::printf("%s", table.str().c_str());
  if(!out.empty())
  {
    std::ofstream f(out + ".tmp");
    f << table.str();
    f.close();
    std::rename((out + ".tmp").c_str(), out.c_str());
  }
  // In smoke mode, fail if the optimizer did not improve the movable tetrahedra.
  if(smoke)
  {
    const bool ok = rows.size() > 1 && rows[1].q.movable.min_dihedral_angle > rows[0].q.movable.min_dihedral_angle &&
                    rows[1].q.all.inverted_or_flat == 0;
    std::printf("%d passed, %d failed\n", ok ? 1 : 0, ok ? 0 : 1);
    return ok ? 0 : 1;
  }
  return 0;
}
