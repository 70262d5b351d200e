// SPDX-License-Identifier: GPL-3.0-or-later
// Triangle surface meshes: this package (conformal and isometric) against
// CGAL's Polygon_mesh_processing::angle_and_area_smoothing (angle only: it
// keeps the connectivity, like this package) and tangential_relaxation, each
// from the same start with the same features (sharp edges at 60 degrees,
// CGAL's detect_sharp_edges, given to every method as constrained edges), on
// CGAL's elephant, fandisk, hand and dragon samples, the boundary surface of
// a raw Mesh_3 mesh of the hand, and jittered copies of each (vertices off
// features pushed in their tangent plane).
//
// Reported: min / max angle, triangles under 10 and over 160 degrees, the
// symmetric Hausdorff distance to the start (CGAL's bounded-error Hausdorff
// distance, relative to the bounding-box diagonal), normal flips against the
// start and flat triangles (exact predicates), seconds. Every method runs the
// same number of iterations.
//
// usage: benchmark_surface [--smoke] [--data DIR] [--cases elephant,fandisk-jittered,...]
//                          [--iterations N] [--threads T] [--deviation F] [--out FILE.md]
// (--deviation: this package's deviation_tolerance, default 0.05)
#include "mesh_generation.h"

#include <CGAL/Polygon_mesh_processing/angle_and_area_smoothing.h>
#include <CGAL/Polygon_mesh_processing/compute_normal.h>
#include <CGAL/Polygon_mesh_processing/detect_features.h>
#include <CGAL/Polygon_mesh_processing/distance.h>
#include <CGAL/Polygon_mesh_processing/tangential_relaxation.h>
#include <CGAL/Variational_mesh_optimization/triangle_mesh_quality.h>
#include <CGAL/variational_optimize_surface_mesh.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/global_control.h>
#endif

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace VMO = CGAL::Variational_mesh_optimization;
namespace PMP = CGAL::Polygon_mesh_processing;
using vmo_tools::Kernel;
using vmo_tools::Surface;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

using Edge_flags = Surface::Property_map<Surface::Edge_index, bool>;

Edge_flags sharp_edges(Surface& sm)
{
  Edge_flags sharp = sm.add_property_map<Surface::Edge_index, bool>("e:vmo_sharp", false).first;
  PMP::detect_sharp_edges(sm, 60.0, sharp);
  return sharp;
}

// Every vertex not on a sharp or border edge moves in its tangent plane by up
// to `amount` times its shortest edge, in random directions; a move that
// would flip an incident triangle is halved until it does not.
Surface jittered(const Surface& start, double amount, unsigned seed)
{
  Surface sm = start;
  Edge_flags sharp = sharp_edges(sm);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for(auto v : sm.vertices())
  {
    bool on_feature = sm.is_border(v);
    double shortest = 1e300;
    for(auto h : CGAL::halfedges_around_target(sm.halfedge(v), sm))
    {
      on_feature = on_feature || sharp[sm.edge(h)];
      shortest = (std::min)(shortest, std::sqrt(CGAL::squared_distance(sm.point(sm.source(h)), sm.point(v))));
    }
    if(on_feature) continue;
    const Kernel::Vector_3 n = PMP::compute_vertex_normal(v, sm);
    Kernel::Vector_3 r(u(rng), u(rng), u(rng));
    r = r - (r * n) * n;
    const double len = std::sqrt(r.squared_length());
    if(len == 0) continue;
    r = r * (amount * shortest * std::abs(u(rng)) / len);
    const Kernel::Point_3 old = sm.point(v);
    for(int attempt = 0; attempt < 8; ++attempt, r = r / 2)
    {
      std::vector<Kernel::Vector_3> before;
      for(auto f : CGAL::faces_around_target(sm.halfedge(v), sm))
        if(f != Surface::null_face()) before.push_back(PMP::compute_face_normal(f, sm));
      sm.point(v) = old + r;
      bool ok = true;
      std::size_t i = 0;
      for(auto f : CGAL::faces_around_target(sm.halfedge(v), sm))
        if(f != Surface::null_face())
        {
          const auto& a = sm.point(sm.target(sm.halfedge(f)));
          const auto& b = sm.point(sm.target(sm.next(sm.halfedge(f))));
          const auto& c = sm.point(sm.source(sm.halfedge(f)));
          ok = ok && CGAL::cross_product(b - a, c - a) * before[i++] > 0;
        }
      if(ok) break;
      sm.point(v) = old;
    }
  }
  sm.remove_property_map(sharp);
  return sm;
}

struct Case
{
  std::string name;
  Surface start;
};

struct Result
{
  VMO::Triangle_mesh_quality q;
  double seconds = 0, hausdorff = 0;
  std::size_t flipped = 0;
  std::size_t iterations = 0; // ours: iterations run
};

std::vector<std::array<double, 3>> point_array(const Surface& sm)
{
  std::vector<std::array<double, 3>> p;
  for(auto v : sm.vertices()) p.push_back({sm.point(v).x(), sm.point(v).y(), sm.point(v).z()});
  return p;
}
std::vector<std::array<std::uint32_t, 3>> triangle_array(const Surface& sm)
{
  std::vector<std::array<std::uint32_t, 3>> t;
  for(auto f : sm.faces())
  {
    std::array<std::uint32_t, 3> a;
    int k = 0;
    for(auto v : CGAL::vertices_around_face(sm.halfedge(f), sm)) a[k++] = std::uint32_t(v);
    t.push_back(a);
  }
  return t;
}

Result measure(const Surface& start, const Surface& end, double seconds, double diagonal)
{
  Result r;
  const auto triangles = triangle_array(end);
  const auto p0 = point_array(start), p1 = point_array(end);
  r.q = VMO::triangle_mesh_quality(p1, triangles);
  r.flipped = VMO::flipped_triangles(p0, p1, triangles);
  r.seconds = seconds;
  r.hausdorff = PMP::bounded_error_symmetric_Hausdorff_distance<CGAL::Sequential_tag>(end, start, 1e-5 * diagonal) / diagonal;
  return r;
}

} // namespace

int main(int argc, char** argv)
{
  std::string data = VMO_DEFAULT_DATA_DIR, out, only;
  int iterations = 10, threads = 0;
  double deviation = 0.05;
  bool smoke = false;
  for(int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if(i + 1 >= argc) { std::fprintf(stderr, "benchmark_surface: %s needs a value\n", a.c_str()); std::exit(2); }
      return argv[++i];
    };
    if(a == "--smoke") smoke = true;
    else if(a == "--data") data = value();
    else if(a == "--cases") only = "," + value() + ",";
    else if(a == "--iterations") iterations = std::stoi(value());
    else if(a == "--threads") threads = std::stoi(value());
    else if(a == "--deviation") deviation = std::stod(value());
    else if(a == "--out") out = value();
    else { std::fprintf(stderr, "benchmark_surface: unknown option %s\n", a.c_str()); return 2; }
  }
#ifdef CGAL_LINKED_WITH_TBB
  std::unique_ptr<tbb::global_control> limit;
  if(threads > 0) limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
#endif
  if(smoke)
  {
    iterations = 2;
    if(only.empty()) only = ",elephant-jittered,";
  }
  auto wanted = [&](const std::string& name) { return only.empty() || only.find("," + name + ",") != std::string::npos; };

  std::vector<Case> cases;
  const char* models[][2] = {{"elephant", "elephant.off"}, {"fandisk", "fandisk.off"}, {"hand", "hand.off"},
                             {"dragon", "ChineseDragon-10kv.off"}};
  for(const auto& m : models)
  {
    const std::string name = m[0];
    if(!wanted(name) && !wanted(name + "-jittered")) continue;
    Surface sm;
    if(!vmo_tools::read_surface(data + "/meshes/" + m[1], sm) || sm.is_empty())
    {
      std::fprintf(stderr, "benchmark_surface: cannot read %s/meshes/%s\n", data.c_str(), m[1]);
      return 1;
    }
    if(wanted(name)) cases.push_back({name, sm});
    if(wanted(name + "-jittered")) cases.push_back({name + "-jittered", jittered(sm, 0.45, 7)});
  }
  if(wanted("mesh3-hand") || wanted("mesh3-hand-jittered"))
  {
    const Surface hand = vmo_tools::read_closed_surface(data + "/meshes/hand.off");
    const Surface boundary =
      vmo_tools::boundary_surface(vmo_tools::raw_mesh_3(hand, vmo_tools::default_size(hand)));
    if(wanted("mesh3-hand")) cases.push_back({"mesh3-hand", boundary});
    if(wanted("mesh3-hand-jittered")) cases.push_back({"mesh3-hand-jittered", jittered(boundary, 0.45, 7)});
  }

  std::ostringstream md;
  md << "| surface | vertices | method | min angle | max angle | < 10° | > 160° | Hausdorff / diag | flips | flat | seconds |\n"
     << "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  int passed = 0, passed_timed = 0, failed = 0;
  std::string verdicts;
  for(Case& c : cases)
  {
    const double diagonal = vmo_tools::bounding_box_diagonal(c.start);
    auto row = [&](const std::string& method, const Result& r) {
      char line[512];
      std::snprintf(line, sizeof line, "| %s | %zu | %s | %.2f | %.2f | %zu | %zu | %.2e | %zu | %zu | %.3f |\n",
                    c.name.c_str(), std::size_t(c.start.number_of_vertices()), method.c_str(), r.q.min_angle,
                    r.q.max_angle, r.q.triangles_with_min_angle_below_10, r.q.triangles_with_max_angle_above_160,
                    r.hausdorff, r.flipped, r.q.degenerate, r.seconds);
      md << line;
      std::fputs(line, stdout);
      std::fflush(stdout);
    };
    Result start;
    start.q = VMO::triangle_mesh_quality(point_array(c.start), triangle_array(c.start));
    row("start", start);

    // time_limit: maximum_running_time, 0 for none.
    auto run_ours = [&](double mu, int run_iterations, double time_limit = 0) {
      Surface sm = c.start;
      Edge_flags sharp = sharp_edges(sm);
      const double t0 = now();
      const VMO::Optimization_result result = CGAL::variational_optimize_surface_mesh(
        sm, VMO::parameters::mu(mu, CGAL::parameters::number_of_iterations(run_iterations)
                                      .maximum_running_time(time_limit)
                                      .edge_is_constrained_map(sharp))
              .deviation_tolerance(deviation));
      const double t = now() - t0;
      sm.remove_property_map(sharp);
      Result r = measure(c.start, sm, t, diagonal);
      r.iterations = result.history.size() - 1;
      return r;
    };
    const Result conformal = run_ours(1.0, iterations), isometric = run_ours(0.5, iterations);
    row("vmo conformal", conformal);
    row("vmo isometric", isometric);

    Result angle;
    bool angle_stopped_early = false;
    {
      auto smooth = [&](Surface& sm, int run_iterations) {
        Edge_flags sharp = sharp_edges(sm);
        const double t0 = now();
        PMP::angle_and_area_smoothing(sm, CGAL::parameters::number_of_iterations(run_iterations)
                                            .use_area_smoothing(false)
                                            .edge_is_constrained_map(sharp));
        const double t = now() - t0;
        sm.remove_property_map(sharp);
        return t;
      };
      Surface sm = c.start;
      const double t = smooth(sm, iterations);
      angle = measure(c.start, sm, t, diagonal);
      row("CGAL angle smoothing", angle);
      // CGAL's angle smoothing gives up after its first iteration on some
      // inputs (self-intersecting ones): say so, and show ours after one.
      if(iterations > 1)
      {
        Surface once = c.start;
        smooth(once, 1);
        angle_stopped_early = point_array(once) == point_array(sm);
      }
    }
    Result conformal_once;
    if(angle_stopped_early)
    {
      conformal_once = run_ours(1.0, 1);
      row("vmo conformal, 1 iteration", conformal_once);
    }
    // Where ours takes longer, the same run given angle smoothing's time as
    // its limit: quality at equal time.
    Result conformal_timed;
    const bool timed = conformal.seconds > angle.seconds;
    if(timed)
    {
      conformal_timed = run_ours(1.0, iterations, angle.seconds);
      row("vmo conformal, angle smoothing's time", conformal_timed);
    }
    Result relaxation;
    {
      Surface sm = c.start;
      Edge_flags sharp = sharp_edges(sm);
      const double t0 = now();
      PMP::tangential_relaxation(sm, CGAL::parameters::number_of_iterations(iterations).edge_is_constrained_map(sharp));
      const double t = now() - t0;
      sm.remove_property_map(sharp);
      relaxation = measure(c.start, sm, t, diagonal);
      row("CGAL tangential relaxation", relaxation);
    }
    // The targets: at least as good worst angles as the better CGAL method,
    // no larger distance than angle smoothing, no invalid triangle, no more time.
    const double best_min = (std::max)(angle.q.min_angle, relaxation.q.min_angle);
    const double best_max = (std::min)(angle.q.max_angle, relaxation.q.max_angle);
    auto meets = [&](const Result& r) {
      return r.q.min_angle >= best_min && r.q.max_angle <= best_max && r.hausdorff <= angle.hausdorff * 1.0000001 &&
             r.flipped == 0 && r.q.degenerate == 0 && r.seconds <= angle.seconds;
    };
    const bool ok = meets(conformal), ok_timed = !ok && timed && meets(conformal_timed);
    (ok ? passed : ok_timed ? passed_timed : failed)++;
    char verdict[512];
    std::snprintf(verdict, sizeof verdict,
                  "%s: %s (conformal %.2f / %.2f vs best CGAL %.2f / %.2f; Hausdorff %.2e vs %.2e; %.3f s vs %.3f s)",
                  c.name.c_str(), ok ? "meets the targets" : "misses a target", conformal.q.min_angle,
                  conformal.q.max_angle, best_min, best_max, conformal.hausdorff, angle.hausdorff, conformal.seconds,
                  angle.seconds);
    std::string line = verdict;
    if(timed)
    {
      std::snprintf(verdict, sizeof verdict,
                    "; given angle smoothing's %.3f s as its time limit, vmo %s: %.2f / %.2f, %zu under 10°, "
                    "Hausdorff %.2e, iterations run: %zu, %.3f s",
                    angle.seconds, meets(conformal_timed) ? "meets the targets" : "misses a target",
                    conformal_timed.q.min_angle, conformal_timed.q.max_angle,
                    conformal_timed.q.triangles_with_min_angle_below_10, conformal_timed.hausdorff,
                    conformal_timed.iterations, conformal_timed.seconds);
      line += verdict;
    }
    if(angle_stopped_early)
    {
      std::snprintf(verdict, sizeof verdict,
                    "; CGAL's angle smoothing stopped after its first iteration (its 1-iteration result is the same), "
                    "vmo after 1 iteration: %.2f / %.2f, %zu under 10°, Hausdorff %.2e, %.3f s",
                    conformal_once.q.min_angle, conformal_once.q.max_angle,
                    conformal_once.q.triangles_with_min_angle_below_10, conformal_once.hausdorff, conformal_once.seconds);
      line += verdict;
    }
    verdicts += "- " + line + "\n";
    std::printf("%s\n", line.c_str());
  }
  if(!out.empty())
  {
    const std::string tmp = out + ".tmp";
    std::ofstream f(tmp);
    f << "Command: `benchmark_surface --iterations " << iterations << (threads ? " --threads " + std::to_string(threads) : "")
      << "`\n\n" << md.str() << "\n" << verdicts;
    f.close();
    if(!f || std::rename(tmp.c_str(), out.c_str()) != 0) { std::fprintf(stderr, "cannot write %s\n", out.c_str()); return 1; }
  }
  std::printf("%d surfaces meet the targets, %d more at angle smoothing's time, %d miss one\n", passed, passed_timed,
              failed);
  // Validity is not negotiable; the comparison is reported, not enforced.
  return 0;
}
