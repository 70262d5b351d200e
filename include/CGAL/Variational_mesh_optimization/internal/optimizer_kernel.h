// SPDX-License-Identifier: GPL-3.0-or-later
// The one optimization kernel shared by every front end (Algorithm 1 of
// Jiao, Wang & Zha): per-vertex Newton step on the sum of element energies
// (in the tangent plane or along the tangent for boundary vertices),
// asynchronous step-size control that keeps every element valid, a
// worst-element guard, a concurrent (Jacobi) update, projection of boundary
// vertices back onto their input geometry, and a polishing pass for the
// worst elements. doc/design.md describes one iteration step by step.
//
// The kernel sees a compact indexed mesh only: coordinates, element -> vertex
// arrays, and one motion class per vertex. `Element` supplies the energy and
// the geometric predicates of one element kind (tetrahedron, triangle), so
// the control flow below does not depend on the element kind.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_OPTIMIZER_KERNEL_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_OPTIMIZER_KERNEL_H

#include <CGAL/Variational_mesh_optimization/internal/parallel.h>
#include <CGAL/Variational_mesh_optimization/internal/vec3.h>
#include <CGAL/Mesh_optimization_return_code.h>
#include <CGAL/enum.h>

#include <algorithm>
#include <array>
#include <bitset>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {

/// What the optimizer reports after each iteration (iteration 0 is the input).
struct Iteration_report
{
  int iteration = 0;
  double energy = 0;               ///< sum over elements of (e / e_ideal)^exponent
  /// Degrees, over the elements that have a movable vertex: dihedral angles
  /// of tetrahedra, or angles of triangles.
  double min_angle = 0;
  double max_angle = 0;
  std::size_t moved_vertices = 0;  ///< vertices that moved in this iteration
  double seconds = 0;              ///< since the call began (the front end's setup included)
};

/// How a direction is chosen for each vertex.
enum class Direction_rule
{
  NEWTON,    ///< the paper's per-vertex Newton step on the energy
  LAPLACIAN  ///< move towards the mean of the incident element centroids (baseline)
};

/// What a run returns: why it stopped, and one report per iteration
/// (iteration 0, the input, first). When a run whose boundary slides ends by
/// its iteration count or by convergence, its worst elements are polished
/// once more (doc/design.md, step 8) and the last report is measured again:
/// it can be better than the one the iteration callback saw.
struct Optimization_result
{
  Mesh_optimization_return_code code = MESH_OPTIMIZATION_UNKNOWN_ERROR;
  std::vector<Iteration_report> history; ///< empty when the time limit passed in the set-up
  /// True when `maximum_running_time` passed before the iterations began
  /// (code TIME_LIMIT_REACHED): no vertex moved.
  bool time_limit_in_set_up = false;
  std::size_t working_memory_bytes = 0; ///< scratch held by the kernel during the run, beyond the mesh arrays
  /// Largest distance from a surface or curve vertex to its input geometry (0 with a fixed boundary).
  double max_distance_to_input_boundary = 0;
  /// Vertices by how they moved: free inside, sliding on a surface, along a
  /// curve, and fixed (corners, constrained vertices, and the whole boundary when it is fixed).
  std::size_t free_vertices = 0, surface_vertices = 0, curve_vertices = 0, fixed_vertices = 0;
  /// Caps (tetrahedra with two faces on the boundary) whose four vertices the
  /// sliding boundary holds to one plane of the input, so that no move opens
  /// them (doc/design.md); 0 with a fixed boundary.
  std::size_t caps_kept_flat = 0;
  /// With `remove_boundary_caps(A)`: the tetrahedra taken out of the mesh,
  /// as indices of the input's, in the order they were taken (each was a cap
  /// with an angle of at least A degrees at the edge of its two boundary
  /// faces when it was taken, which put its two other faces on the boundary).
  /// They are still positively oriented: keeping them gives a valid mesh too.
  std::vector<std::size_t> removed_caps;
  /// Volume of each subdomain (label) before and after the run.
  struct Subdomain_volume
  {
    long long label = 0;
    double before = 0, after = 0;
  };
  std::vector<Subdomain_volume> subdomain_volumes;
  /// Largest |after - before| / before over the subdomains.
  double max_relative_volume_change() const
  {
    double worst = 0;
    for(const auto& s : subdomain_volumes)
      if(s.before > 0) worst = (std::max)(worst, std::abs(s.after - s.before) / s.before);
    return worst;
  }
};

namespace internal {

struct Kernel_options
{
  double mu = 1.0;                 // 1: conformal, 0.5: isometric (the paper's choice)
  // Each element contributes (e / e_ideal)^exponent. 1 is the paper's sum;
  // 2 weighs bad elements more: on raw Mesh_3 meshes of CGAL's hand,
  // elephant and dragon (~100K tets, fixed boundary, 10 iterations) it
  // raised the worst dihedral angle of the movable tetrahedra by 0.3 to 1.2
  // degrees and cut those under 10 degrees by a third.
  double exponent = 2.0;
  int max_iterations = 10;
  // Seconds from `start`; 0 means none. A front end's options are made when
  // it is called, so its setup counts. An iteration (or the end's polish)
  // is started only if 1.25 times the last iteration's duration fits in
  // what is left (iterations slow down a little as the run goes: on CGAL's
  // dragon surface, from 18 to 26 ms), so the run returns within the limit,
  // give or take its first iteration.
  double time_limit = 0;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  // Whether the limit has passed: the front ends ask between the phases of
  // their set-up (on millions of elements the boundary geometry alone takes
  // seconds), and the run before its first measure.
  bool time_is_up() const
  {
    return time_limit > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= time_limit;
  }
  double convergence = 1e-4;       // relative decrease of energy below which the run stops
  bool worst_element_guard = true; // never lower the worst angle among movable elements
  double keep_fraction = 0.1;      // an element keeps at least this fraction of its size in a step
  // Under-relaxation of the concurrent (Jacobi) update: each vertex's Newton
  // step assumes its neighbours stay, but they move too, and full steps
  // overshoot (the energy rises after a few iterations). On raw Mesh_3 meshes
  // of CGAL's hand and elephant, 0.7 leaves about a third as many tetrahedra
  // under 10 degrees after 10 iterations as full steps do.
  double relaxation = 0.7;
  // Local steps for the movable vertices of the elements under 15 or over
  // 165 degrees, after each concurrent move (see polish_worst_elements).
  // Before the compass search and the large-angle targets were added, on raw
  // Mesh_3 meshes of CGAL's hand, elephant and dragon (~100K tets, fixed
  // boundary, 10 iterations) it raised the worst dihedral of the movable
  // tetrahedra from 5.19 / 2.99 / 3.99 to 6.82 / 3.34 / 4.29 degrees.
  bool polish_worst = true;
  // Polishing also targets large angles, retries each vertex of a stuck
  // target and falls back to a compass search where Newton's step fails.
  // Tetrahedral fronts use it (Table 1: TetGen hand / dragon 100K with the
  // surface sliding, 7.62 / 165.70 -> 10.91 / 164.11 and 8.34 / 165.66 ->
  // 9.92 / 156.06 degrees); the surface front does not (on CGAL's hand.off
  // its larger moves raised the Hausdorff distance to the input from
  // 6.02e-3 to 6.20e-3, past CGAL's angle smoothing).
  bool polish_search = true;
  Direction_rule direction = Direction_rule::NEWTON;
  std::function<bool(const Iteration_report&)> callback; // return false to stop
  // Ideal sizes of the isometric energy: by default the mean size around each
  // element's vertices; else from an edge-length field, or the mean element
  // size of the input for every element.
  std::function<double(const Vec3&)> edge_length_at;
  bool uniform_size = false;
};


// How vertices on the boundary move. A vertex with motion dimension 2 moves
// in the plane orthogonal to frames[v] (the surface normal); one with motion
// dimension 1 moves along frames[v] (the curve tangent). After each move,
// `project` brings a vertex with on_geometry[v] set (any motion dimension)
// back onto its input geometry and gives the frame there; `accept`, if set,
// is told of each projected move that survived validation and where the
// vertex went (one of the positions projected since it last moved). Both are called
// concurrently (once per vertex), so they must be thread-safe.
struct Boundary_motion
{
  std::vector<Vec3> frames;
  std::vector<std::uint8_t> on_geometry;
  std::function<Vec3(std::uint32_t vertex, const Vec3& position, Vec3& frame)> project;
  std::function<void(std::uint32_t vertex, const Vec3& position)> accept;
  // Called before each iteration but the first (optional).
  std::function<void()> before_iteration;
  // Whether the boundary accepts a concurrent step (the moves of all
  // vertices at once) whose moves it accepted one by one (optional; the
  // volume bound's cross terms). If not, the step's boundary moves are dropped.
  std::function<bool(const std::vector<Vec3>& moves)> concurrent_step_fits;
  // Elements whose shape the boundary sets (caps: two faces on the surface),
  // sorted. The guard's bound ignores them, so a stuck cap does not let
  // every other element fall to its level; each is held to its own worst
  // angles instead (or to the bound, if that is looser).
  std::vector<std::uint32_t> caps;
  // The caps (sorted, among `caps`) the boundary keeps flat: no motion it
  // allows opens them. Their energy, unbounded as they flatten, would steer
  // their vertices' directions, so the directions leave it out; and as the
  // worst of their stars they would let polishing accept a move that raises
  // them by a hair and lowers their neighbours to their level, so polishing
  // lets their neighbours fall no lower than its thresholds for them (see
  // improves_star). The guard still holds each to its own angles, the run's
  // final polish treats them like any element, and they stay in the
  // reported extremes.
  std::vector<std::uint32_t> flat_caps;
};

// The result of a run the time limit cut before its first iteration.
inline Optimization_result time_limit_in_set_up()
{
  Optimization_result result;
  result.code = TIME_LIMIT_REACHED;
  result.time_limit_in_set_up = true;
  return result;
}

template <class Element>
class Optimizer_kernel
{
public:
  static constexpr int K = Element::number_of_vertices;
  // An element's local data: its K vertices, then (triangles) the reference
  // normal its own normal must not flip against.
  static constexpr int L = Element::local_size;
  using Element_vertices = std::array<std::uint32_t, K>;

  // `elements`: the first `number_of_energy_elements` carry energy; the
  // others only have to stay valid (for example, cells of a triangulation
  // that are outside the meshed domain). `motion_dimension[v]` is 0 for a
  // vertex that must stay, 3 for a free vertex. Elements with a reference
  // direction (L > K: triangles) need one per element in `references`.
  Optimizer_kernel(std::vector<Vec3>& points, const std::vector<Element_vertices>& elements,
                   std::size_t number_of_energy_elements, const std::vector<std::uint8_t>& motion_dimension,
                   Boundary_motion* boundary = nullptr, const std::vector<Vec3>* references = nullptr)
    : x_(points), elements_(elements), n_energy_(number_of_energy_elements), motion_(motion_dimension),
      boundary_(boundary), references_(references)
  {
    if(L > K && (!references_ || references_->size() != elements_.size()))
      throw std::invalid_argument("these elements need one reference direction each");
    const bool slides = std::any_of(motion_.begin(), motion_.end(), [](std::uint8_t m) { return m == 1 || m == 2; });
    if(slides && !boundary_) throw std::invalid_argument("vertices with motion dimension 1 or 2 need frames and a projection");
    if(boundary_ && (boundary_->frames.size() != x_.size() || boundary_->on_geometry.size() != x_.size() ||
                     !boundary_->project))
      throw std::invalid_argument("boundary motion needs a frame and a geometry flag per vertex, and a projection");
    if(motion_.size() != x_.size()) throw std::invalid_argument("motion classes and points differ in number");
    if(n_energy_ > elements_.size()) throw std::invalid_argument("more energy elements than elements");
    for(const auto& e : elements_)
      for(std::uint32_t v : e)
        if(v >= x_.size())
          throw std::out_of_range("element refers to vertex " + std::to_string(v) + " of " + std::to_string(x_.size()));
    colour_chunks();
    may_stay_flat_.assign(elements_.size() - n_energy_, 0);
    for(std::size_t e = n_energy_; e < elements_.size(); ++e)
    {
      Vec3 p[L];
      gather(e, p);
      const double measure = Element::signed_measure(p);
      may_stay_flat_[e - n_energy_] = !(measure > 0) || (Element::needs_exact_check(p, measure) && !Element::is_positive_exact(p));
    }
  }

  Optimization_result run(const Kernel_options& options)
  {
    const auto start = options.start;
    auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    opt_ = options;
    Optimization_result result;
    if(opt_.time_is_up()) return time_limit_in_set_up();
    const std::size_t n = x_.size();
    direction_.assign(n, Vec3{0, 0, 0});
    hessian_.assign(n, Sym3{0, 0, 0, 0, 0, 0});
    vertex_scale_.assign(n, 1.0f);
    if(opt_.mu < 1) vertex_size_.assign(n, 0.0);
    element_scratch_.assign(elements_.size(), 1.0f);
    vertex_mark_.assign(n, 0);
    if(opt_.polish_worst && opt_.direction == Direction_rule::NEWTON) move_mark_.assign(n_energy_, unknown_mark);
    peak_star_bytes_ = 0;
    if(boundary_ && !boundary_->caps.empty())
    {
      is_cap_.assign(n_energy_, 0);
      for(std::uint32_t e : boundary_->caps)
        if(e < n_energy_) is_cap_[e] = 1;
      for(std::uint32_t e : boundary_->flat_caps)
        if(e < n_energy_ && is_cap_[e]) is_cap_[e] = 2;
      cap_cos_.assign(2 * boundary_->caps.size(), 0.0);
    }

    compute_vertex_sizes();
    Iteration_report report = measure(0);
    report.seconds = seconds();
    result.history.push_back(report);
    if(opt_.callback && !opt_.callback(report)) { result.code = BOUND_REACHED; return result; }

    const bool any_free = std::any_of(motion_.begin(), motion_.end(), [](std::uint8_t m) { return m > 0; });
    if(!any_free) { result.code = ALL_VERTICES_FROZEN; return result; }

    result.code = MAX_ITERATION_NUMBER_REACHED;
    int quiet_iterations = 0;
    double last_iteration_seconds = 0;
    // Whether a step a little longer than the last iteration would end past the limit.
    auto out_of_time = [&] { return opt_.time_limit > 0 && seconds() + 1.25 * last_iteration_seconds >= opt_.time_limit; };
    for(int it = 1; it <= opt_.max_iterations; ++it)
    {
      if(out_of_time()) { result.code = TIME_LIMIT_REACHED; break; }
      const Iteration_report previous = result.history.back();
      if(boundary_ && boundary_->before_iteration && it > 1) boundary_->before_iteration();
      compute_directions();
      control_steps();
      if(boundary_) project_boundary_moves();
      const std::size_t moved = apply_moves();
      if(opt_.polish_worst && opt_.direction == Direction_rule::NEWTON) polish_worst_elements(it);
      compute_vertex_sizes();
      report = measure(it);
      report.moved_vertices = moved;
      report.seconds = seconds();
      last_iteration_seconds = report.seconds - previous.seconds;
      result.history.push_back(report);
      if(opt_.callback && !opt_.callback(report)) { result.code = BOUND_REACHED; break; }
      if(moved == 0) { result.code = CANT_IMPROVE_ANYMORE; break; }
      const double decrease = (previous.energy - report.energy) / std::abs(previous.energy);
      const bool worst_unchanged =
        std::abs(report.min_angle - previous.min_angle) < 1e-3 &&
        std::abs(report.max_angle - previous.max_angle) < 1e-3;
      quiet_iterations = decrease < opt_.convergence && worst_unchanged ? quiet_iterations + 1 : 0;
      // Two quiet iterations in a row where polishing alternates between
      // small angles (odd iterations) and large ones (even iterations).
      if(opt_.convergence > 0 && quiet_iterations >= (opt_.polish_worst && opt_.polish_search ? 2 : 1))
      { result.code = CONVERGENCE_REACHED; break; }
    }
    // Not after zero iterations: asking for none leaves the mesh as it is.
    if((result.code == MAX_ITERATION_NUMBER_REACHED || result.code == CONVERGENCE_REACHED) && opt_.max_iterations > 0 &&
       !out_of_time() && opt_.polish_worst && opt_.polish_search && opt_.direction == Direction_rule::NEWTON && polish_extremes())
    {
      // The last iteration's report, with the polished extremes.
      Iteration_report last = measure(int(result.history.size()) - 1);
      last.moved_vertices = result.history.back().moved_vertices;
      last.seconds = seconds();
      result.history.back() = last;
    }
    result.working_memory_bytes = working_memory_bytes(opt_);
    // The run owns its scratch space only while it runs.
    std::vector<Vec3>().swap(direction_);
    std::vector<Sym3>().swap(hessian_);
    std::vector<float>().swap(vertex_scale_);
    std::vector<double>().swap(vertex_size_);
    std::vector<float>().swap(element_scratch_);
    std::vector<std::uint8_t>().swap(vertex_mark_);
    std::vector<std::uint8_t>().swap(move_mark_);
    std::vector<std::uint8_t>().swap(is_cap_);
    std::vector<double>().swap(cap_cos_);
    return result;
  }

  // Bytes of working memory held during a run, beyond the mesh arrays.
  std::size_t working_memory_bytes(const Kernel_options& o) const
  {
    return x_.size() * (sizeof(Vec3) + sizeof(Sym3) + sizeof(float) + 1 + (o.mu < 1 ? sizeof(double) : 0)) +
           elements_.size() * sizeof(float) + (chunks_by_colour_.size() + colour_offsets_.size()) * sizeof(std::uint32_t) +
           (o.polish_worst && o.direction == Direction_rule::NEWTON ? n_energy_ : 0) +
           peak_star_bytes_;
  }

private:
  // The kernel accumulates per-vertex sums element by element (each
  // element's derivatives for all its vertices at once) instead of keeping
  // lists of the elements around each vertex. Elements are cut into
  // contiguous chunks (the compact mesh sorts them for locality), and the
  // chunks coloured greedily so that two chunks of one colour share no
  // vertex: chunks of a colour run in parallel without races, colours one
  // after the other, so every sum has one order whatever the thread count.
  void colour_chunks()
  {
    const std::size_t m = elements_.size();
    // Enough chunks per colour for the threads, few enough for locality.
    chunk_size_ = (std::min)(std::size_t(4096), (std::max)(std::size_t(256), m / 256));
    const std::size_t chunks = (m + chunk_size_ - 1) / chunk_size_;
    std::vector<std::uint32_t> colour(chunks, 0);
    // 64 colours at a time, one bit each per vertex; the chunks that find
    // none of them free take the next 64 (a vertex in very many chunks).
    std::vector<std::uint64_t> used(x_.size());
    std::vector<std::uint32_t> pending(chunks);
    for(std::size_t c = 0; c < chunks; ++c) pending[c] = std::uint32_t(c);
    std::uint32_t colour_count = 0;
    for(std::uint32_t base = 0; !pending.empty(); base += 64)
    {
      std::fill(used.begin(), used.end(), 0);
      std::vector<std::uint32_t> left;
      for(std::uint32_t c : pending)
      {
        const std::size_t begin = c * chunk_size_, end = (std::min)(m, begin + chunk_size_);
        std::uint64_t taken = 0;
        for(std::size_t e = begin; e < end; ++e)
          for(std::uint32_t v : elements_[e]) taken |= used[v];
        if(~taken == 0) { left.push_back(c); continue; }
        int free_colour = 0;
        while(taken >> free_colour & 1) ++free_colour;
        colour[c] = base + std::uint32_t(free_colour);
        colour_count = (std::max)(colour_count, colour[c] + 1);
        for(std::size_t e = begin; e < end; ++e)
          for(std::uint32_t v : elements_[e]) used[v] |= std::uint64_t(1) << free_colour;
      }
      pending.swap(left);
    }
    colour_offsets_.assign(colour_count + 1, 0);
    for(std::uint32_t c : colour) ++colour_offsets_[c + 1];
    for(std::uint32_t c = 0; c < colour_count; ++c) colour_offsets_[c + 1] += colour_offsets_[c];
    chunks_by_colour_.resize(chunks);
    std::vector<std::uint32_t> fill(colour_offsets_.begin(), colour_offsets_.end() - 1);
    for(std::size_t c = 0; c < chunks; ++c) chunks_by_colour_[fill[colour[c]]++] = std::uint32_t(c);
  }

  // Calls body(e) for every element, colour by colour; body may write to the
  // data of e's vertices.
  template <class Body>
  void for_each_element_by_colour(const Body& body) const
  {
    const std::size_t m = elements_.size();
    for(std::size_t colour = 0; colour + 1 < colour_offsets_.size(); ++colour)
    {
      const std::uint32_t first = colour_offsets_[colour];
      parallel_for_each_index(colour_offsets_[colour + 1] - first, [&](std::size_t i) {
        const std::size_t begin = std::size_t(chunks_by_colour_[first + i]) * chunk_size_;
        const std::size_t end = (std::min)(m, begin + chunk_size_);
        for(std::size_t e = begin; e < end; ++e) body(e);
      }, 1);
    }
  }

  // Whether element e is valid at positions q (measure: its signed measure
  // there): positively oriented, by CGAL's exact predicate where floating
  // point is not sure. An element without energy that was flat at the start
  // (a flat part of a convex hull) only has to stay not negative.
  bool valid_at(std::size_t e, const Vec3* q, double measure) const
  {
    const bool unsure = Element::needs_exact_check(q, measure);
    if(e >= n_energy_ && may_stay_flat_[e - n_energy_])
      return unsure ? Element::exact_orientation(q) != CGAL::NEGATIVE : measure > 0;
    return measure > 0 && (!unsure || Element::is_positive_exact(q));
  }

  // The guard for element e at new positions q: worse than the bound (for a
  // cap, than its own angles when they are worse than the bound).
  bool violates_guard(std::size_t e, const Vec3* q) const
  {
    if(e >= n_energy_ || (!opt_.worst_element_guard && !is_kept_flat(e))) return false;
    double c_min, c_max;
    guard_bounds(e, c_min, c_max);
    return Element::violates_angle_bounds(q, c_min, c_max);
  }
  // The guard's bounds for element e, as cosines (no bound: -2 and 2). A
  // cap kept flat has no energy to hold it: without the guard, it is held
  // to its own angles.
  void guard_bounds(std::size_t e, double& c_min, double& c_max) const
  {
    c_min = 2;
    c_max = -2;
    if(e >= n_energy_) return;
    if(opt_.worst_element_guard)
    {
      c_min = worst_.guard_cos_min_angle;
      c_max = worst_.guard_cos_max_angle;
    }
    else if(!is_kept_flat(e)) return;
    if(!is_cap_.empty() && is_cap_[e])
    {
      const std::size_t i = std::size_t(std::lower_bound(boundary_->caps.begin(), boundary_->caps.end(), std::uint32_t(e)) -
                                        boundary_->caps.begin());
      c_min = opt_.worst_element_guard ? (std::max)(c_min, cap_cos_[2 * i]) : cap_cos_[2 * i];
      c_max = opt_.worst_element_guard ? (std::min)(c_max, cap_cos_[2 * i + 1]) : cap_cos_[2 * i + 1];
    }
  }

  // A cap the boundary keeps flat (Boundary_motion::flat_caps).
  bool is_kept_flat(std::size_t e) const
  {
    return !is_cap_.empty() && e < n_energy_ && is_cap_[e] == 2 && !polishing_extremes_;
  }

  bool is_movable(std::size_t e) const
  {
    for(std::uint32_t v : elements_[e])
      if(motion_[v] > 0) return true;
    return false;
  }

  void gather(std::size_t e, Vec3* p) const
  {
    for(int k = 0; k < K; ++k) p[k] = x_[elements_[e][k]];
    if constexpr(L > K) p[K] = (*references_)[e];
  }
  void gather_moved(std::size_t e, Vec3* p) const
  {
    for(int k = 0; k < K; ++k) p[k] = x_[elements_[e][k]] + direction_[elements_[e][k]];
    if constexpr(L > K) p[K] = (*references_)[e];
  }
  bool has_moving_vertex(std::size_t e) const
  {
    for(std::uint32_t v : elements_[e])
    {
      const Vec3& d = direction_[v];
      if(d[0] != 0 || d[1] != 0 || d[2] != 0) return true;
    }
    return false;
  }

  // The isometric energy's ideal size of an element: the mean size of the
  // elements around its vertices, frozen for one iteration (paper, section 5.1).
  void compute_vertex_sizes()
  {
    if(opt_.mu >= 1) return;
    if(opt_.edge_length_at)
    {
      parallel_for_each_index(x_.size(), [&](std::size_t v) {
        const double h = opt_.edge_length_at(x_[v]);
        if(!(h > 0) || !std::isfinite(h)) throw std::invalid_argument("the sizing field must be positive and finite");
        vertex_size_[v] = Element::measure_of_regular(h);
      });
      return;
    }
    if(opt_.uniform_size)
    {
      if(vertex_size_.empty() || vertex_size_[0] > 0) return; // measured once, on the input
      const double total = parallel_reduce_index(
        n_energy_, 0.0,
        [&](std::size_t e) {
          Vec3 p[L];
          gather(e, p);
          return Element::size(p);
        },
        [](double a, double b) { return a + b; });
      std::fill(vertex_size_.begin(), vertex_size_.end(), n_energy_ ? total / double(n_energy_) : 1.0);
      return;
    }
    // Sums and counts per vertex; the Hessian accumulators are free here.
    std::fill(vertex_size_.begin(), vertex_size_.end(), 0.0);
    parallel_for_each_index(x_.size(), [&](std::size_t v) { hessian_[v][0] = 0; });
    for_each_element_by_colour([&](std::size_t e) {
      if(e >= n_energy_) return;
      Vec3 p[L];
      gather(e, p);
      const double size = Element::size(p);
      for(std::uint32_t v : elements_[e])
      {
        vertex_size_[v] += size;
        hessian_[v][0] += 1;
      }
    });
    parallel_for_each_index(x_.size(), [&](std::size_t v) {
      vertex_size_[v] = hessian_[v][0] > 0 ? vertex_size_[v] / hessian_[v][0] : 0.0;
    });
  }
  double ideal_size(std::size_t e) const
  {
    if(opt_.mu >= 1) return 1.0;
    double s = 0;
    for(std::uint32_t v : elements_[e]) s += vertex_size_[v];
    return s / K;
  }

  static bool solve_spd(const Sym3& h, const Vec3& b, Vec3& out)
  {
    // Cholesky of [[h0 h3 h4] [h3 h1 h5] [h4 h5 h2]].
    const double a00 = h[0];
    if(!(a00 > 0)) return false;
    const double l00 = std::sqrt(a00), l10 = h[3] / l00, l20 = h[4] / l00;
    const double a11 = h[1] - l10 * l10;
    if(!(a11 > 0)) return false;
    const double l11 = std::sqrt(a11), l21 = (h[5] - l20 * l10) / l11;
    const double a22 = h[2] - l20 * l20 - l21 * l21;
    if(!(a22 > 0)) return false;
    const double l22 = std::sqrt(a22);
    const double y0 = b[0] / l00, y1 = (b[1] - l10 * y0) / l11, y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    out[2] = y2 / l22;
    out[1] = (y1 - l21 * out[2]) / l11;
    out[0] = (y0 - l10 * out[1] - l20 * out[2]) / l00;
    return std::isfinite(out[0]) && std::isfinite(out[1]) && std::isfinite(out[2]);
  }

  // Each energy element adds its derivatives (or, for the Laplacian, its
  // centroid) to the sums of its movable vertices; then each vertex solves
  // for its step. The gradient sums live in direction_ until the solve.
  void compute_directions()
  {
    const bool laplacian = opt_.direction == Direction_rule::LAPLACIAN;
    parallel_for_each_index(x_.size(), [&](std::size_t v) {
      direction_[v] = Vec3{0, 0, 0};
      hessian_[v] = Sym3{0, 0, 0, 0, 0, 0};
    });
    for_each_element_by_colour([&](std::size_t e) {
      if(e >= n_energy_ || !is_movable(e) || is_kept_flat(e)) return;
      const Element_vertices& vertices = elements_[e];
      Vec3 p[L];
      gather(e, p);
      if(laplacian)
      {
        Vec3 centroid{0, 0, 0};
        for(int k = 0; k < K; ++k) centroid += (1.0 / K) * p[k];
        for(std::uint32_t v : vertices)
        {
          direction_[v] += centroid;
          hessian_[v][0] += 1; // the count of elements
        }
        return;
      }
      Vec3 g[K];
      Sym3 H[K];
      Element::all_powered_vertex_derivatives(p, opt_.mu, ideal_size(e), opt_.exponent, element_scratch_[e], g, H);
      for(int k = 0; k < K; ++k)
      {
        const std::uint32_t v = vertices[k];
        if(motion_[v] == 0) continue;
        direction_[v] += g[k];
        Sym3& sum = hessian_[v];
        for(int i = 0; i < 6; ++i) sum[i] += H[k][i];
      }
    });
    parallel_for_each_index(x_.size(), [&](std::size_t v) {
      Vec3& d = direction_[v];
      if(motion_[v] == 0) { d = Vec3{0, 0, 0}; return; }
      if(laplacian)
      {
        const double count = hessian_[v][0];
        d = count > 0 ? (1.0 / count) * d - x_[v] : Vec3{0, 0, 0};
        if(motion_[v] == 2) d = d - dot(d, boundary_->frames[v]) * boundary_->frames[v];
        if(motion_[v] == 1) d = dot(d, boundary_->frames[v]) * boundary_->frames[v];
        return;
      }
      d = -opt_.relaxation * constrained_newton_step(v, d, hessian_[v]);
    });
  }

  // d = T (T^T H T)^-1 T^T g, with T the identity (free vertex), a basis of
  // the tangent plane (motion 2) or the tangent (motion 1). H is positive
  // definite, so each reduced system is too; a failed solve gives no step.
  Vec3 constrained_newton_step(std::size_t v, const Vec3& g, const Sym3& H) const
  {
    Vec3 step{0, 0, 0};
    if(motion_[v] == 3)
    {
      if(!solve_spd(H, g, step)) step = Vec3{0, 0, 0};
      return step;
    }
    const Vec3& f = boundary_->frames[v];
    if(motion_[v] == 1)
    {
      const double curvature = dot(f, multiply(H, f));
      return curvature > 0 ? (dot(f, g) / curvature) * f : step;
    }
    Vec3 t1, t2;
    tangent_basis(f, t1, t2);
    const Vec3 Ht1 = multiply(H, t1), Ht2 = multiply(H, t2);
    const double a = dot(t1, Ht1), b = dot(t1, Ht2), c = dot(t2, Ht2);
    const double det = a * c - b * b;
    if(!(a > 0 && det > 0)) return step;
    const double g1 = dot(t1, g), g2 = dot(t2, g);
    return ((c * g1 - b * g2) / det) * t1 + ((a * g2 - b * g1) / det) * t2;
  }

  static void tangent_basis(const Vec3& n, Vec3& t1, Vec3& t2)
  {
    // Any unit vector orthogonal to n, then n x t1.
    const Vec3 helper = std::abs(n[0]) < 0.6 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    t1 = cross(n, helper);
    t1 = (1.0 / std::sqrt(squared_length(t1))) * t1;
    t2 = cross(n, t1);
  }

  // Moves along a frame leave the input geometry; bring boundary vertices
  // back onto it, then check every element again: an element the projection
  // invalidates (or that breaks the guard) loses the moves of its vertices,
  // until none is left, so the mesh stays valid.
  void project_boundary_moves()
  {
    std::vector<Vec3>& frames = boundary_->frames;
    std::vector<Vec3> projected_frame(x_.size());
    parallel_for_each_index(x_.size(), [&](std::size_t v) {
      Vec3& d = direction_[v];
      projected_frame[v] = frames[v];
      if(!boundary_->on_geometry[v] || (d[0] == 0 && d[1] == 0 && d[2] == 0)) return;
      const Vec3 target = boundary_->project(std::uint32_t(v), x_[v] + d, projected_frame[v]);
      d = target - x_[v];
      vertex_mark_[v] |= stale_bit;
    });
    auto stop_refused_moves = [&] {
      for(;;)
      {
        // A refusing element has a moving vertex, which it stops.
        const std::size_t refusing = parallel_reduce_index(
          elements_.size(), std::size_t(0),
          [&](std::size_t e) -> std::size_t {
            element_scratch_[e] = 1.0f;
            if(!has_moving_vertex(e)) return 0;
            Vec3 q[L];
            gather_moved(e, q);
            const double measure = Element::signed_measure(q);
            if(valid_at(e, q, measure) && !violates_guard(e, q)) return 0;
            element_scratch_[e] = 0.0f;
            return 1;
          },
          [](std::size_t a, std::size_t b) { return a + b; });
        if(refusing == 0) break;
        for_each_element_by_colour([&](std::size_t e) {
          if(element_scratch_[e] == 0.0f)
            for(std::uint32_t v : elements_[e])
            {
              direction_[v] = Vec3{0, 0, 0};
              vertex_mark_[v] |= stale_bit;
            }
        });
      }
    };
    stop_refused_moves();
    if(boundary_->concurrent_step_fits && !boundary_->concurrent_step_fits(direction_))
    {
      parallel_for_each_index(x_.size(), [&](std::size_t v) {
        if(!boundary_->on_geometry[v]) return;
        direction_[v] = Vec3{0, 0, 0};
        vertex_mark_[v] |= stale_bit;
      });
      stop_refused_moves();
    }
    parallel_for_each_index(x_.size(), [&](std::size_t v) {
      const Vec3& d = direction_[v];
      if(!boundary_->on_geometry[v] || (d[0] == 0 && d[1] == 0 && d[2] == 0)) return;
      frames[v] = projected_frame[v];
      if(boundary_->accept) boundary_->accept(std::uint32_t(v), x_[v] + d);
    });
  }

  // Asynchronous step-size control and worst-element guard. Each round every
  // element with a moving vertex proposes a scale (1 if it accepts the move);
  // each vertex takes the smallest scale of its elements. After a bounded
  // number of rounds, vertices of elements that still refuse stop moving, so
  // the loop always ends with a valid mesh.
  void control_steps()
  {
    const int scaling_rounds = 12;
    // Round 0 looks at every element with a moving vertex, and notes what
    // polishing's selection will find there (move_mark_).
    std::fill(vertex_mark_.begin(), vertex_mark_.end(), 0);
    double polish_low = 2, polish_high = -2;
    if(!move_mark_.empty()) polish_thresholds(polish_low, polish_high);
    parallel_for_each_index(elements_.size(), [&](std::size_t e) {
      if(e < move_mark_.size()) move_mark_[e] = unknown_mark;
      element_scratch_[e] = has_moving_vertex(e) ? step_scale(e, polish_low, polish_high) : 1.0f;
    });
    for_each_element_by_colour([&](std::size_t e) {
      const float scale = element_scratch_[e];
      if(scale < 1.0f)
        for(std::uint32_t v : elements_[e]) vertex_scale_[v] = (std::min)(vertex_scale_[v], scale);
    });
    parallel_for_each_index(x_.size(), [&](std::size_t v) { vertex_mark_[v] = rescale(v, false) ? changed_bit | stale_bit : 0; });
    std::vector<std::uint32_t> changed;
    for(std::size_t v = 0; v < x_.size(); ++v)
      if(vertex_mark_[v] & changed_bit) changed.push_back(std::uint32_t(v));
    if(changed.empty()) return;
    std::fill(element_scratch_.begin(), element_scratch_.end(), 1.0f);
    // Later rounds look only at the elements around the vertices whose step
    // just changed (the others gave 1 and would give 1 again), usually a
    // handful, so a round costs what it changes rather than a pass over the
    // mesh. Each element's scale depends only on its own vertices, and each
    // vertex takes a minimum: the lists' order does not matter.
    std::vector<std::uint32_t> active, candidates;
    for(int round = 1; !changed.empty(); ++round)
    {
      const bool last = round >= scaling_rounds;
      add_stars(changed);
      // 2 marks an element already listed (no scale is above 1).
      active.clear();
      for(std::uint32_t v : changed)
        for(std::uint32_t entry : star(v))
          if(element_scratch_[entry / K] != 2.0f)
          {
            element_scratch_[entry / K] = 2.0f;
            active.push_back(entry / K);
          }
      parallel_for_each_index(active.size(), [&](std::size_t i) {
        const std::uint32_t e = active[i];
        element_scratch_[e] = has_moving_vertex(e) ? step_scale(e) : 1.0f;
      });
      candidates.clear();
      for(std::uint32_t e : active)
      {
        const float scale = element_scratch_[e];
        for(std::uint32_t v : elements_[e])
        {
          vertex_scale_[v] = (std::min)(vertex_scale_[v], scale);
          if(vertex_mark_[v] & listed_bit) continue;
          vertex_mark_[v] |= listed_bit;
          candidates.push_back(v);
        }
        element_scratch_[e] = 1.0f;
      }
      parallel_for_each_index(candidates.size(), [&](std::size_t i) {
        const std::uint32_t v = candidates[i];
        const std::uint8_t stale = vertex_mark_[v] & stale_bit;
        vertex_mark_[v] = rescale(v, last) ? changed_bit | stale_bit : stale;
      });
      changed.clear();
      for(std::uint32_t v : candidates)
        if(vertex_mark_[v] & changed_bit) changed.push_back(v);
      std::sort(changed.begin(), changed.end());
    }
    // Only stale bits are left: a vertex whose step changed is a candidate
    // of the next round, which clears its other bits (the last round changes none).
    peak_star_bytes_ = (std::max)(peak_star_bytes_, star_bytes() + sizeof(std::uint32_t) * (active.capacity() +
                                                                  candidates.capacity() + changed.capacity()));
    release_stars();
  }

  // A vertex takes the smallest scale its elements asked for (vertex_scale_,
  // reset to 1 here): its step shrinks by that factor, or, in the `last`
  // round, stops. True if its step changed.
  std::uint8_t rescale(std::size_t v, bool last)
  {
    const float scale = vertex_scale_[v];
    vertex_scale_[v] = 1.0f;
    Vec3& d = direction_[v];
    if(!(scale < 1.0f) || (d[0] == 0 && d[1] == 0 && d[2] == 0)) return 0;
    d = last ? Vec3{0, 0, 0} : double(scale) * d;
    return 1;
  }

  // The scale element e asks of its vertices' steps: 1 if the full move
  // keeps it valid (and within the guard), else a smaller factor.
  // In round 0 (thresholds given), an element that accepts the full move
  // also records polishing's mark for its moved position in move_mark_.
  float step_scale(std::size_t e, double polish_low = 2, double polish_high = -2)
  {
    Vec3 p[L], d[L];
    gather(e, p);
    for(int k = 0; k < K; ++k) d[k] = direction_[elements_[e][k]];
    for(int k = K; k < L; ++k) d[k] = Vec3{0, 0, 0};
    // An element that may stay flat has no size to keep.
    if(!(e >= n_energy_ && may_stay_flat_[e - n_energy_]))
    {
      const double t = Element::max_step(p, d, opt_.keep_fraction);
      if(t < 1) return float(0.9 * t);
    }
    Vec3 q[L];
    for(int k = 0; k < L; ++k) q[k] = p[k] + d[k];
    if(!valid_at(e, q, Element::signed_measure(q))) return 0.5f;
    if(e < move_mark_.size() && polish_low <= 1)
    {
      double c_min, c_max;
      guard_bounds(e, c_min, c_max);
      int mark = 0;
      const bool breaks_guard = Element::guard_and_polish_tests(q, c_min, c_max, polish_low, polish_high, mark);
      if(breaks_guard) return 0.5f; // (no bounds without the guard, but for caps kept flat)
      move_mark_[e] = std::uint8_t(mark);
      return 1.0f;
    }
    return violates_guard(e, q) ? 0.5f : 1.0f;
  }

  struct Star_range
  {
    const std::uint32_t *first, *last;
    const std::uint32_t* begin() const { return first; }
    const std::uint32_t* end() const { return last; }
    std::uint32_t size() const { return std::uint32_t(last - first); }
  };
  bool has_star(std::uint32_t v) const
  {
    return !star_listed_.empty() && (star_listed_[v / 64] >> (v % 64) & 1) != 0;
  }
  // The place of a listed vertex among the listed ones: the listed vertices
  // before its word, plus those before it in its word.
  std::size_t star_slot(std::uint32_t v) const
  {
    const std::uint64_t below = (std::uint64_t(1) << (v % 64)) - 1;
    return star_rank_[v / 64] + std::size_t(popcount(star_listed_[v / 64] & below));
  }
  static int popcount(std::uint64_t w) { return int(std::bitset<64>(w).count()); }
  // The star of v (empty unless build_stars() listed v).
  Star_range star(std::uint32_t v) const
  {
    if(!has_star(v)) return {nullptr, nullptr};
    const std::size_t i = star_slot(v);
    return {star_entries_.data() + star_offsets_[i], star_entries_.data() + star_offsets_[i + 1]};
  }

  // Lists the elements around each of `vertices` (sorted, no repeats) in
  // one pass over the elements: step control and polishing need the stars
  // of a few vertices only, so the kernel keeps no incidence lists for the
  // whole mesh.
  void build_stars(std::vector<std::uint32_t> vertices)
  {
    star_vertices_ = std::move(vertices);
    const std::size_t words = (x_.size() + 63) / 64;
    star_listed_.assign(words, 0);
    for(std::uint32_t v : star_vertices_) star_listed_[v / 64] |= std::uint64_t(1) << (v % 64);
    star_rank_.resize(words);
    for(std::size_t w = 0, count = 0; w < words; ++w)
    {
      star_rank_[w] = std::uint32_t(count);
      count += std::size_t(popcount(star_listed_[w]));
    }
    auto is_listed = [&](std::uint32_t v) { return has_star(v); };
    // The elements touching a listed vertex, chunk by chunk, in element order.
    const std::size_t m = elements_.size(), chunks = (m + chunk_size_ - 1) / chunk_size_;
    std::vector<std::vector<std::uint32_t>> touching(chunks);
    parallel_for_each_index(chunks, [&](std::size_t c) {
      for(std::size_t e = c * chunk_size_; e < (std::min)(m, (c + 1) * chunk_size_); ++e)
        for(std::uint32_t v : elements_[e])
          if(is_listed(v)) { touching[c].push_back(std::uint32_t(e)); break; }
    }, 1);
    auto slot = [&](std::uint32_t v) { return star_slot(v); };
    star_offsets_.assign(star_vertices_.size() + 1, 0);
    std::size_t touching_bytes = 0;
    for(const auto& list : touching)
    {
      touching_bytes += list.capacity() * sizeof(std::uint32_t);
      for(std::uint32_t e : list)
        for(std::uint32_t v : elements_[e])
          if(is_listed(v)) ++star_offsets_[slot(v) + 1];
    }
    for(std::size_t i = 0; i < star_vertices_.size(); ++i) star_offsets_[i + 1] += star_offsets_[i];
    star_entries_.resize(star_offsets_.back());
    std::vector<std::uint32_t> fill(star_offsets_.begin(), star_offsets_.end() - 1);
    for(const auto& list : touching)
      for(std::uint32_t e : list)
        for(int k = 0; k < K; ++k)
        {
          const std::uint32_t v = elements_[e][k];
          if(is_listed(v)) star_entries_[fill[slot(v)]++] = e * K + std::uint32_t(k);
        }
    peak_star_bytes_ = (std::max)(peak_star_bytes_, touching_bytes + star_bytes() + fill.capacity() * sizeof(std::uint32_t));
  }
  // Bytes the listed stars hold.
  std::size_t star_bytes() const
  {
    return sizeof(std::uint32_t) * (star_vertices_.capacity() + star_offsets_.capacity() + star_entries_.capacity() +
                                    star_rank_.capacity()) +
           sizeof(std::uint64_t) * star_listed_.capacity();
  }
  // Makes sure the stars of `vertices` (sorted) are listed, keeping those
  // listed already.
  void add_stars(const std::vector<std::uint32_t>& vertices)
  {
    if(std::includes(star_vertices_.begin(), star_vertices_.end(), vertices.begin(), vertices.end())) return;
    std::vector<std::uint32_t> all;
    std::set_union(star_vertices_.begin(), star_vertices_.end(), vertices.begin(), vertices.end(), std::back_inserter(all));
    build_stars(std::move(all));
  }
  void release_stars()
  {
    std::vector<std::uint32_t>().swap(star_vertices_);
    std::vector<std::uint32_t>().swap(star_offsets_);
    std::vector<std::uint32_t>().swap(star_entries_);
    std::vector<std::uint64_t>().swap(star_listed_);
    std::vector<std::uint32_t>().swap(star_rank_);
  }

  // Polishing's targets: elements under 15 degrees or over 165, or within 3
  // degrees of the worst one when the whole mesh is better than that
  // (surfaces often are); as cosines.
  void polish_thresholds(double& cos_low, double& cos_high) const
  {
    const double pi = 3.14159265358979323846, degree = pi / 180;
    const double worst_min = std::acos((std::min)(1.0, (std::max)(-1.0, worst_.cos_min_angle)));
    const double worst_max = std::acos((std::min)(1.0, (std::max)(-1.0, worst_.cos_max_angle)));
    cos_low = std::cos((std::max)(15.0 * degree, worst_min + 3.0 * degree));
    cos_high = std::cos((std::min)(165.0 * degree, worst_max - 3.0 * degree));
  }

  // 1: the element's smallest angle is below the bound (cosine above
  // cos_low), 2: its largest above (cosine below cos_high), 3: both, 0: neither.
  static int angle_mark(const Vec3* p, double cos_low, double cos_high)
  {
    if(!Element::violates_angle_bounds(p, cos_low, cos_high)) return 0;
    double c_min, c_max;
    Element::angle_cosine_extremes(p, c_min, c_max);
    return (c_min > cos_low ? 1 : 0) + (c_max < cos_high ? 2 : 0);
  }

  // The sum of element energies trades a few bad elements for many good ones.
  // After each concurrent move, the movable vertices of the worst elements
  // take a few Newton steps on a steep local energy (exponent 8, close to the
  // worst element of their star), or compass-search steps where Newton's
  // fail, accepted only when the star gets better: its smallest angle for
  // the vertices of elements with a small angle, its largest angle for those
  // of elements with a large one. The chosen vertices share no element, so
  // they move in parallel and the result does not depend on the thread count.
  void polish_worst_elements(int iteration)
  {
    double cos_low, cos_high;
    polish_thresholds(cos_low, cos_high);
    // The scratch floats are free here: 1 marks a small angle, 2 a large one,
    // 3 both. Step control found most marks already (move_mark_) where no
    // vertex's step changed after its first round; the division-free test
    // passes most of the others.
    parallel_for_each_index(n_energy_, [&](std::size_t e) {
      element_scratch_[e] = 0.0f;
      if(!is_movable(e)) return;
      if(move_mark_[e] != unknown_mark)
      {
        bool stale = false;
        for(std::uint32_t v : elements_[e]) stale = stale || (vertex_mark_[v] & stale_bit);
        if(!stale)
        {
          element_scratch_[e] = float(move_mark_[e]);
          return;
        }
      }
      Vec3 p[L];
      gather(e, p);
      element_scratch_[e] = float(angle_mark(p, cos_low, cos_high));
    });
    // (cosine, element), worst first: small angles, then large ones.
    std::vector<std::pair<double, std::uint32_t>> small, large;
    for(std::size_t e = 0; e < n_energy_; ++e)
    {
      const int mark = int(element_scratch_[e]);
      if(mark == 0) continue;
      Vec3 p[L];
      gather(e, p);
      double c_min, c_max;
      Element::angle_cosine_extremes(p, c_min, c_max);
      // Keys in float precision, as the scratch held them before (ties then
      // fall to the element order).
      if(mark & 1) small.push_back({-double(float(c_min)), std::uint32_t(e)});
      if(mark & 2) large.push_back({double(float(c_max)), std::uint32_t(e)});
    }
    auto by_badness = [](const auto& a, const auto& b) { return a.first < b.first || (a.first == b.first && a.second < b.second); };
    std::sort(small.begin(), small.end(), by_badness);
    std::sort(large.begin(), large.end(), by_badness);
    // Small angles come first on odd iterations, large ones on even.
    std::vector<std::pair<std::uint32_t, bool>> targets; // (element, polish its largest angle)
    for(int pass = 0; pass < 2; ++pass)
    {
      const bool largest = opt_.polish_search && (pass == 0) == (iteration % 2 == 0);
      if(!opt_.polish_search && pass == 1) break;
      for(const auto& entry : largest ? large : small) targets.push_back({entry.second, largest});
    }
    // Each round, every target not yet improved tries its first movable
    // vertex not tried yet that shares no element with a vertex chosen
    // before in the round (`tried` holds one bit per vertex of the target):
    // a target's vertices cannot move together (they share it), and the
    // first one is often one that cannot help.
    if(targets.empty()) return;
    std::size_t second_kind = targets.size(); // index of the first target of the second kind
    for(std::size_t t = 1; t < targets.size(); ++t)
      if(targets[t].second != targets[0].second) { second_kind = t; break; }
    {
      std::vector<std::uint32_t> vertices;
      for(const auto& target : targets)
        for(std::uint32_t v : elements_[target.first])
          if(motion_[v] > 0) vertices.push_back(v);
      std::sort(vertices.begin(), vertices.end());
      vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
      build_stars(std::move(vertices));
    }
    std::vector<std::uint8_t> blocked(x_.size(), 0), improved(targets.size(), 0), tried(targets.size(), 0), success;
    peak_star_bytes_ = (std::max)(peak_star_bytes_, star_bytes() + blocked.capacity() + 2 * targets.capacity() +
                                                        sizeof(targets[0]) * targets.capacity());
    std::vector<std::uint32_t> chosen, owner;
    for(int round = 0; round < (opt_.polish_search ? K : 1); ++round)
    {
      std::fill(blocked.begin(), blocked.end(), 0);
      chosen.clear();
      owner.clear();
      for(std::size_t t = 0; t < targets.size(); ++t)
      {
        if(improved[t]) continue;
        for(int k = 0; k < K; ++k)
        {
          const std::uint32_t v = elements_[targets[t].first][k];
          if(motion_[v] == 0 || blocked[v] || (tried[t] >> k & 1)) continue;
          tried[t] = std::uint8_t(tried[t] | 1 << k);
          chosen.push_back(v);
          owner.push_back(std::uint32_t(t));
          for(std::uint32_t entry : star(v))
            for(std::uint32_t w : elements_[entry / K]) blocked[w] = 1;
          break;
        }
      }
      if(chosen.empty()) break;
      success.assign(chosen.size(), 0);
      // A vertex's polish costs hundreds of element evaluations: small grains.
      parallel_for_each_index(chosen.size(), [&](std::size_t i) {
        success[i] = polish_vertex(chosen[i], targets[owner[i]].second);
      }, 4);
      for(std::size_t i = 0; i < chosen.size(); ++i)
        if(success[i]) improved[owner[i]] = 1;
    }
    if(!opt_.polish_search) { release_stars(); return; }
    // A target no single vertex could improve: the two ends of its edge with
    // the largest angle move together (a cap folded along a surface edge, or
    // a sliver's diagonal on the surface, needs both ends slid at once), when
    // both can move. (Trying the opposite edge too was measured: no better.)
    std::fill(blocked.begin(), blocked.end(), 0);
    std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
    owner.clear();
    for(std::size_t t = 0; t < targets.size(); ++t)
    {
      if(improved[t]) continue;
      const auto& element = elements_[targets[t].first];
      Vec3 p[L];
      gather(targets[t].first, p);
      int i = 0, j = 1;
      Element::largest_angle_edge(p, i, j);
      const std::uint32_t a = element[i], b = element[j];
      if(motion_[a] == 0 || motion_[b] == 0 || blocked[a] || blocked[b]) continue;
      edges.push_back({a, b});
      owner.push_back(std::uint32_t(t));
      for(std::uint32_t v : {a, b})
        for(std::uint32_t entry : star(v))
          for(std::uint32_t w : elements_[entry / K]) blocked[w] = 1;
    }
    parallel_for_each_index(edges.size(), [&](std::size_t i) {
      const std::size_t t = owner[i], rank = t < second_kind ? t : t - second_kind;
      polish_edge(edges[i].first, edges[i].second, targets[t].second, rank < random_search_targets);
    }, 1);
    release_stars();
  }

  // Whether the star of v, with v at y, is better than its current worst
  // angles (c_min, c_max), for the smallest angle or (`largest`) the largest:
  // that angle strictly better; for a small-angle target the largest angle
  // no worse than the star's or the mesh's worst, whichever is worse; for a
  // large-angle target the smallest angle no worse than the star's own (a
  // cap's repair must not open a new sliver); every element valid and
  // within the guard. On success, (c_min, c_max) become the star's new worst angles.
  // Caps kept flat are apart: only guarded, they do not count in (c_min,
  // c_max). With `flat` (their worst angles, from star_quality), a move may
  // instead improve them, if the other elements stay within polishing's
  // thresholds or, where worse, no worse than they are: a flat cap, the
  // worst of its star, would otherwise let its neighbours fall to its level.
  bool improves_star(std::uint32_t v, const Vec3& y, bool largest, double& c_min, double& c_max,
                     std::uint32_t* failed = nullptr, double* flat = nullptr) const
  {
    double beat_min = largest ? std::nextafter(c_min, 2.0) : c_min;
    double keep_max = largest ? std::nextafter(c_max, 2.0) : (std::min)(c_max, worst_.cos_max_angle);
    const bool has_flat = flat && flat[0] > -1;
    if(has_flat)
    {
      double cos_low, cos_high;
      polish_thresholds(cos_low, cos_high);
      beat_min = std::nextafter((std::max)(c_min, cos_low), 2.0);
      keep_max = (std::min)(largest ? c_max : keep_max, cos_high);
    }
    double a, b, new_flat[2];
    if(!star_quality(v, y, a, b, true, beat_min, keep_max, failed, has_flat ? new_flat : nullptr)) return false;
    const bool others_better = largest ? a <= c_min && b > c_max : a < c_min && b >= (std::min)(c_max, worst_.cos_max_angle);
    const bool flat_better = has_flat && (largest ? new_flat[1] > flat[1] : new_flat[0] < flat[0]);
    if(!others_better && !flat_better) return false;
    c_min = a;
    c_max = b;
    if(has_flat)
    {
      flat[0] = new_flat[0];
      flat[1] = new_flat[1];
    }
    return true;
  }

  // Worst angles of the star of v (as cosines), with v at position y; false
  // if an element of the star is not valid there (or, with `guard`, breaks
  // the worst-element guard), or as soon as one has a smallest angle no
  // better than `must_beat_min` or a largest angle worse than
  // `must_keep_max` (cosines): most trial positions fail early. With
  // `failed`, the star's element at that position is checked first and the
  // position of a failing element is kept there: successive trials of one
  // search mostly fail on the same element. The answer does not depend on
  // the order.
  bool star_quality(std::uint32_t v, const Vec3& y, double& c_min, double& c_max, bool guard = false,
                    double must_beat_min = 2, double must_keep_max = -2, std::uint32_t* failed = nullptr,
                    double* flat = nullptr) const
  {
    c_min = -1;
    c_max = 1;
    if(flat)
    {
      flat[0] = -1;
      flat[1] = 1;
    }
    const Star_range around = star(v);
    const std::uint32_t size = around.size();
    const std::uint32_t first = failed && *failed < size ? *failed : 0;
    for(std::uint32_t k = 0; k < size; ++k)
    {
      const std::uint32_t slot = first + k < size ? first + k : first + k - size;
      const std::uint32_t entry = around.begin()[slot];
      const std::size_t e = entry / K;
      Vec3 p[L];
      gather(e, p);
      p[entry % K] = y;
      if(!element_passes(e, p, c_min, c_max, guard, must_beat_min, must_keep_max, flat))
      {
        if(failed) *failed = slot;
        return false;
      }
    }
    return true;
  }

  // One element of a star at trial positions p, for star_quality and
  // pair_quality: valid, within the guard and the bounds, its worst angles
  // folded into (c_min, c_max).
  bool element_passes(std::size_t e, const Vec3* p, double& c_min, double& c_max, bool guard,
                      double must_beat_min, double must_keep_max, double* flat = nullptr) const
  {
    if(!valid_at(e, p, Element::signed_measure(p))) return false;
    if(e >= n_energy_) return true;
    double a, b;
    Element::angle_cosine_extremes(p, a, b);
    const bool kept_flat = is_kept_flat(e);
    if(!kept_flat && (!(a < must_beat_min) || b < must_keep_max)) return false;
    if(guard || kept_flat)
    {
      // The guard on the angles just computed (violates_guard would compute them again).
      double bound_min, bound_max;
      guard_bounds(e, bound_min, bound_max);
      if(a > bound_min || b < bound_max) return false;
    }
    if(kept_flat)
    {
      if(flat)
      {
        flat[0] = (std::max)(flat[0], a);
        flat[1] = (std::min)(flat[1], b);
      }
      return true;
    }
    c_min = (std::max)(c_min, a);
    c_max = (std::min)(c_max, b);
    return true;
  }

  // Worst angles (as cosines) of the union of the stars of a and b at the
  // current positions; the same contract as star_quality.
  bool pair_quality(std::uint32_t a, std::uint32_t b, double& c_min, double& c_max, bool guard,
                    double must_beat_min, double must_keep_max) const
  {
    c_min = -1;
    c_max = 1;
    for(std::uint32_t v : {a, b})
      for(std::uint32_t entry : star(v))
      {
        const std::size_t e = entry / K;
        if(v == b && std::find(elements_[e].begin(), elements_[e].end(), a) != elements_[e].end()) continue;
        Vec3 p[L];
        gather(e, p);
        if(!element_passes(e, p, c_min, c_max, guard, must_beat_min, must_keep_max)) return false;
      }
    return true;
  }

  // A compass search for a and b moved by the same displacement, in the
  // motion space of the more constrained one (both then go back onto their
  // geometry), accepted on the union of their stars as improves_star
  // accepts a single move. When that fails, both slide on the boundary and
  // `may_search` (one of the worst targets), a search with independent
  // random directions for the two ends (polish_edge_randomly). True if they moved.
  bool polish_edge(std::uint32_t a, std::uint32_t b, bool largest, bool may_search)
  {
    double c_min, c_max;
    if(!pair_quality(a, b, c_min, c_max, false, 2, -2)) return false;
    if(motion_[b] < motion_[a]) std::swap(a, b);
    // The tangent plane of the mean normal when both slide on a surface.
    Vec3 frame = boundary_ ? boundary_->frames[a] : Vec3{0, 0, 0};
    if(motion_[a] == 2)
    {
      if(motion_[b] == 2)
      {
        const Vec3& m = boundary_->frames[b];
        frame = dot(frame, m) >= 0 ? frame + m : frame - m;
      }
      const double length = std::sqrt(squared_length(frame));
      if(!(length > 0)) return false;
      frame = (1 / length) * frame;
    }
    Vec3 directions[14];
    const int nd = compass_directions(motion_[a], frame, directions);
    const std::uint32_t ends[2] = {a, b};
    bool on_geometry[2];
    for(int k = 0; k < 2; ++k) on_geometry[k] = boundary_ && boundary_->on_geometry[ends[k]];
    bool moved = false;
    double radius = 0.5 * std::sqrt(squared_length(x_[b] - x_[a]));
    const double smallest = radius / 32;
    for(int round = 0; round < 16 && radius >= smallest; ++round)
    {
      // The first improving direction is taken at once.
      bool found = false;
      for(int d = 0; d < nd && !found; ++d)
      {
        Vec3 from[2], y[2], frame[2];
        // Positions are tried in place (no other task reads these two
        // stars), b projected after a has moved, so that b's volume change
        // is measured with a where it goes.
        for(int k = 0; k < 2; ++k)
        {
          const std::uint32_t v = ends[k];
          from[k] = x_[v];
          y[k] = from[k] + radius * constrained_direction(v, directions[d]);
          frame[k] = on_geometry[k] ? boundary_->frames[v] : Vec3{0, 0, 0};
          if(on_geometry[k]) y[k] = boundary_->project(v, y[k], frame[k]);
          x_[v] = y[k];
        }
        found = keep_pair_move(ends, from, y, frame, on_geometry, largest, c_min, c_max);
      }
      if(!found) radius *= 0.5;
      moved = moved || found;
    }
    // A failed compass left the pair and its worst angles (c_min, c_max) as they were.
    if(!moved && may_search && on_geometry[0] && on_geometry[1]) moved = polish_edge_randomly(a, b, largest, c_min, c_max);
    return moved;
  }

  // The two ends of an edge were moved from `from` to `y` (in place): keeps
  // the move if the union of their stars accepts it by improves_star's rule
  // (c_min, c_max, the pair's worst angles, are then updated, and the new
  // frames of the ends on their geometry recorded), else puts them back.
  bool keep_pair_move(const std::uint32_t* ends, const Vec3* from, const Vec3* y, const Vec3* frame,
                      const bool* on_geometry, bool largest, double& c_min, double& c_max)
  {
    const std::uint32_t a = ends[0], b = ends[1];
    double lo = 0, hi = 0;
    const bool found = !(y[0] == from[0] && y[1] == from[1]) &&
                       (largest ? pair_quality(a, b, lo, hi, true, std::nextafter(c_min, 2.0), std::nextafter(c_max, 2.0)) && hi > c_max
                                : pair_quality(a, b, lo, hi, true, c_min, (std::min)(c_max, worst_.cos_max_angle)));
    if(!found)
    {
      x_[a] = from[0];
      x_[b] = from[1];
      return false;
    }
    c_min = lo;
    c_max = hi;
    for(int k = 0; k < 2; ++k)
      if(on_geometry[k])
      {
        boundary_->frames[ends[k]] = frame[k];
        if(boundary_->accept) boundary_->accept(ends[k], y[k]);
      }
    return true;
  }

  // When the run ends (with the boundary sliding or fixed), the worst
  // element of each kind gets polishing's single-vertex moves and the random
  // pair search (polish_edge_randomly) on every edge whose two ends can move
  // (on the boundary, both sliding), and where those fail the moves along
  // active gradients and the random single-vertex search, over and over
  // while that improves it, within a bounded number of random trials; the
  // next worst of its kind takes over when it is no longer the worst. The
  // large angles' candidates are chosen after the small angles are done
  // (those may raise large angles elsewhere). Nothing moves after this, so
  // what it gains stays. (Table 1's hand-100K, whose one cap holds both
  // extremes: isometric 11.25 / 163.88 -> 11.85 / 162.20 degrees; raw
  // Mesh_3 elephant at ~100K, boundary fixed, over the tetrahedra with a
  // free vertex: 4.61 / 173.17 -> 6.41 / 165.89.) True if a vertex moved.
  bool polish_extremes()
  {
    polishing_extremes_ = true;
    bool moved = false;
    for(int kind = 0; kind < 2; ++kind)
    {
      const bool largest = kind == 1;
      // Candidates: the elements within 2 degrees of the worst of the kind,
      // as they are now (polishing the small angles may raise large ones
      // elsewhere, up to the worst large angle).
      const std::vector<std::uint32_t> candidates = extreme_candidates(largest);
      std::vector<std::uint32_t> vertices;
      for(std::uint32_t e : candidates)
        for(std::uint32_t v : elements_[e])
          if(motion_[v] > 0) vertices.push_back(v);
      // No candidate of a kind when its worst element cannot move at all.
      if(vertices.empty()) continue;
      std::sort(vertices.begin(), vertices.end());
      vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
      add_stars(vertices);
      long budget = extreme_search_trials;
      // No candidate of a kind when its worst element cannot move at all.
      for(int round = 0; round < 64 && budget > 0; ++round)
      {
        // The worst candidate of the kind, now.
        std::uint32_t worst = 0;
        double worst_key = -3;
        for(std::uint32_t e : candidates)
        {
          Vec3 p[L];
          gather(e, p);
          double c_min, c_max;
          Element::angle_cosine_extremes(p, c_min, c_max);
          const double key = largest ? -c_max : c_min;
          if(key > worst_key) { worst_key = key; worst = e; }
        }
        bool improved = false;
        for(std::uint32_t v : elements_[worst])
          if(motion_[v] > 0) improved = polish_vertex(v, largest) || improved;
        for(int i = 0; i < K; ++i)
          for(int j = i + 1; j < K; ++j)
          {
            const std::uint32_t a = elements_[worst][i], b = elements_[worst][j];
            if(motion_[a] == 0 || motion_[b] == 0) continue;
            if(boundary_ && (!boundary_->on_geometry[a] || !boundary_->on_geometry[b])) continue;
            double c_min, c_max;
            if(pair_quality(a, b, c_min, c_max, false, 2, -2))
              improved = polish_edge_randomly(a, b, largest, c_min, c_max, &budget) || improved;
          }
        // Where those find nothing (they come first: from where they stop,
        // the pair search did better on Table 1's meshes), single-vertex
        // moves into the narrow cone where the extremes of a star compete:
        // along the active angles' gradients, then at random.
        if(!improved)
          for(std::uint32_t v : elements_[worst])
            if(motion_[v] > 0) improved = polish_vertex_along_active_gradients(v, largest) || improved;
        if(!improved)
          for(std::uint32_t v : elements_[worst])
            if(motion_[v] > 0) improved = polish_vertex_randomly(v, largest, &budget) || improved;
        if(!improved) break;
        moved = true;
      }
    }
    release_stars();
    polishing_extremes_ = false;
    return moved;
  }

  // The movable elements within 2 degrees of the worst of a kind (smallest
  // or largest angle): one pass leaves each element's extreme cosine in
  // element_scratch_ (a float: the band is 2 degrees wide) and finds the
  // worst, a scan of those floats picks the band.
  std::vector<std::uint32_t> extreme_candidates(bool largest)
  {
    const double worst_key = parallel_reduce_index(
      n_energy_, -3.0,
      [&](std::size_t e) {
        element_scratch_[e] = 3.0f; // not movable: no key
        if(!is_movable(e)) return -3.0;
        Vec3 p[L];
        gather(e, p);
        double c_min, c_max;
        Element::angle_cosine_extremes(p, c_min, c_max);
        element_scratch_[e] = float(largest ? -c_max : c_min);
        return largest ? -c_max : c_min;
      },
      [](double a, double b) { return (std::max)(a, b); });
    std::vector<std::uint32_t> candidates;
    if(worst_key < -2) return candidates;
    const double degree = 3.14159265358979323846 / 180;
    const double worst_angle = std::acos((std::min)(1.0, (std::max)(-1.0, largest ? -worst_key : worst_key)));
    // Keys are cosines of the smallest angle, minus cosines of the largest.
    const double bound = largest ? -std::cos(worst_angle - 2 * degree) : std::cos(worst_angle + 2 * degree);
    for(std::size_t e = 0; e < n_energy_; ++e)
      if(element_scratch_[e] < 2.5f && double(element_scratch_[e]) > bound) candidates.push_back(std::uint32_t(e));
    return candidates;
  }
  // The trials polish_extremes gives each kind.
  static constexpr long extreme_search_trials = 16000;

  // The worst targets of each kind whose edge may get the random search.
  static constexpr std::size_t random_search_targets = 4;

  // Uniform numbers in [0, 1) from a seeded xorshift generator: the random
  // searches are seeded by what they work on, so results do not depend on
  // the threads.
  struct Xorshift
  {
    std::uint64_t state;
    explicit Xorshift(std::uint64_t seed) : state(seed) {}
    double operator()()
    {
      state ^= state << 13;
      state ^= state >> 7;
      state ^= state << 17;
      return double(state >> 11) * (1.0 / 9007199254740992.0);
    }
  };

  // A uniform direction in the motion space of v (t1, t2: its tangent
  // basis when it slides on a surface).
  Vec3 random_motion_direction(std::uint32_t v, const Vec3& t1, const Vec3& t2, Xorshift& uniform) const
  {
    const double angle = 6.283185307179586 * uniform();
    if(motion_[v] == 1) return (angle < 3.141592653589793 ? 1.0 : -1.0) * boundary_->frames[v]; // along a curve
    if(motion_[v] == 2) return std::cos(angle) * t1 + std::sin(angle) * t2;
    const double z = 2 * uniform() - 1, r = std::sqrt(1 - z * z);
    return Vec3{r * std::cos(angle), r * std::sin(angle), z};
  }

  // Where a star's worst angle and the angles it must not worsen compete
  // (a sliver and a cap sharing a free vertex between fixed boundary
  // faces), the directions that improve the first without worsening the
  // others form a narrow cone that fixed or random directions rarely hit
  // (on a raw Mesh_3 dragon, 0.05-0.3% of random trial positions). This
  // finds it from the gradients of those angles with respect to v (central
  // differences; elements within half a degree of the bounds count): the
  // least-norm point m of their convex hull gives the direction -m along
  // which all of them improve at first order, then a step along it is
  // halved until improves_star accepts it. True if v moved.
  bool polish_vertex_along_active_gradients(std::uint32_t v, bool largest)
  {
    double c_min, c_max;
    if(!star_quality(v, x_[v], c_min, c_max)) return false;
    const bool on_geometry = boundary_ && boundary_->on_geometry[v];
    const double length = mean_star_edge_length(v);
    if(length == 0) return false;
    const double h = 1e-6 * length, tolerance = 0.5 * 3.14159265358979323846 / 180;
    auto angle = [](double c) { return std::acos((std::min)(1.0, (std::max)(-1.0, c))); };
    bool moved = false;
    for(int step = 0; step < 16; ++step)
    {
      // The angles to improve: the star's worst of the kind; the angles
      // not to worsen: its other extreme (largest) or the worst large angle
      // allowed (smallest). Gradients of "badness" (a large angle, minus a
      // small one) in v's motion space.
      const double worst_small = angle(c_min), worst_large = angle(c_max);
      const double allowed_large = angle((std::min)(c_max, worst_.cos_max_angle));
      constexpr int most = 8;
      Vec3 g[most];
      int n = 0;
      for(std::uint32_t entry : star(v))
      {
        const std::size_t e = entry / K;
        if(e >= n_energy_ || n == most) continue;
        Vec3 p[L];
        gather(e, p);
        double a, b;
        Element::angle_cosine_extremes(p, a, b);
        const bool small_active = angle(a) < worst_small + tolerance;
        const bool large_active = angle(b) > (largest ? worst_large : allowed_large) - tolerance;
        if(!small_active && !large_active) continue;
        Vec3 grad_small{0, 0, 0}, grad_large{0, 0, 0};
        const Vec3 at = p[entry % K];
        for(int i = 0; i < 3; ++i)
        {
          double a_plus, b_plus, a_minus, b_minus;
          p[entry % K][i] = at[i] + h;
          Element::angle_cosine_extremes(p, a_plus, b_plus);
          p[entry % K][i] = at[i] - h;
          Element::angle_cosine_extremes(p, a_minus, b_minus);
          p[entry % K][i] = at[i];
          grad_small[i] = (angle(a_minus) - angle(a_plus)) / (2 * h); // minus the small angle's gradient
          grad_large[i] = (angle(b_plus) - angle(b_minus)) / (2 * h);
        }
        if(small_active && n < most) g[n++] = constrained_direction(v, grad_small);
        if(large_active && n < most) g[n++] = constrained_direction(v, grad_large);
      }
      const Vec3 m = min_norm_point_of_hull(g, n);
      const double norm = std::sqrt(squared_length(m));
      if(!(norm > 0)) break;
      const Vec3 d = (-1.0 / norm) * m;
      bool improved = false;
      for(double t = 0.25 * length; t > length / 4096 && !improved; t *= 0.5)
      {
        Vec3 y = x_[v] + t * d;
        Vec3 frame = on_geometry ? boundary_->frames[v] : Vec3{0, 0, 0};
        if(on_geometry) y = boundary_->project(v, y, frame);
        if(y == x_[v] || !improves_star(v, y, largest, c_min, c_max)) continue;
        x_[v] = y;
        if(on_geometry)
        {
          boundary_->frames[v] = frame;
          if(boundary_->accept) boundary_->accept(v, x_[v]);
        }
        improved = moved = true;
      }
      if(!improved) break;
    }
    return moved;
  }

  // The random search of polish_edge_randomly for one vertex: up to 64
  // pseudo-random directions per radius, the first that improves v's star
  // by improves_star's rule is taken, the radius halves when none does
  // (from half the star's mean edge length to 1/256 of it). Where both
  // extremes of the star compete (a sliver and a cap sharing a free vertex
  // between fixed boundary faces), the improving directions form a narrow
  // cone that the compass search's 14 directions miss: on a raw Mesh_3
  // elephant the worst star's max angle could drop from 173.2 to 165.3
  // degrees with its min kept (random sampling), while the compass stopped.
  bool polish_vertex_randomly(std::uint32_t v, bool largest, long* budget)
  {
    double c_min, c_max;
    if(!star_quality(v, x_[v], c_min, c_max)) return false;
    const bool on_geometry = boundary_ && boundary_->on_geometry[v];
    Vec3 t1{0, 0, 0}, t2{0, 0, 0};
    if(motion_[v] == 2) tangent_basis(boundary_->frames[v], t1, t2);
    Xorshift uniform(std::uint64_t(v) * 0x9E3779B97F4A7C15ULL + 3);
    double radius = 0.5 * mean_star_edge_length(v);
    const double smallest = radius / 256;
    bool moved = false;
    std::uint32_t failed = 0;
    while(radius > 0 && radius >= smallest)
    {
      bool found = false;
      for(int trial = 0; trial < 64 && !found; ++trial)
      {
        if((*budget)-- <= 0) return moved;
        Vec3 y = x_[v] + radius * random_motion_direction(v, t1, t2, uniform);
        Vec3 frame = on_geometry ? boundary_->frames[v] : Vec3{0, 0, 0};
        if(on_geometry) y = boundary_->project(v, y, frame);
        if(y == x_[v] || !improves_star(v, y, largest, c_min, c_max, &failed)) continue;
        x_[v] = y;
        if(on_geometry)
        {
          boundary_->frames[v] = frame;
          if(motion_[v] == 2) tangent_basis(frame, t1, t2);
          if(boundary_->accept) boundary_->accept(v, x_[v]);
        }
        found = moved = true;
      }
      if(!found) radius *= 0.5;
    }
    return moved;
  }

  // Both ends of the edge (a, b) slide on the boundary, each in a direction
  // of its own: up to 64 pseudo-random pairs of directions per radius,
  // the first that improves is taken, the radius halves when none does
  // (from half the edge's length to 1/256 of it). The worst element of a
  // mesh often is a sliver or cap lying across the surface whose max angle is
  // a kink of the pair's objective: no single-vertex move and no compass
  // direction shared by both ends lowers it, while pairs of directions do
  // (Table 1's hand-100K: 164.4 -> 162.2 degrees). The generator is seeded
  // by the edge, so the result does not depend on the threads.
  // (c_min, c_max): the pair's current worst angles.
  bool polish_edge_randomly(std::uint32_t a, std::uint32_t b, bool largest, double c_min, double c_max,
                            long* budget = nullptr)
  {
    const std::uint32_t ends[2] = {a, b};
    Vec3 t1[2], t2[2];
    bool on_geometry[2];
    for(int k = 0; k < 2; ++k)
    {
      if(motion_[ends[k]] == 2) tangent_basis(boundary_->frames[ends[k]], t1[k], t2[k]);
      on_geometry[k] = boundary_ && boundary_->on_geometry[ends[k]];
    }
    Xorshift uniform(((std::uint64_t(a) << 32) | b) * 0x9E3779B97F4A7C15ULL + 1);
    bool moved = false;
    double radius = 0.5 * std::sqrt(squared_length(x_[b] - x_[a]));
    const double smallest = radius / 256;
    for(int round = 0; round < 400 && radius >= smallest; ++round)
    {
      bool found = false;
      for(int trial = 0; trial < 64 && !found; ++trial)
      {
        if(budget && (*budget)-- <= 0) return moved;
        Vec3 from[2], y[2], frame[2];
        for(int k = 0; k < 2; ++k)
        {
          const std::uint32_t v = ends[k];
          // A uniform direction in the vertex's motion space.
          from[k] = x_[v];
          y[k] = from[k] + radius * random_motion_direction(v, t1[k], t2[k], uniform);
          if(on_geometry[k])
          {
            frame[k] = boundary_->frames[v];
            y[k] = boundary_->project(v, y[k], frame[k]);
          }
          x_[v] = y[k];
        }
        found = keep_pair_move(ends, from, y, frame, on_geometry, largest, c_min, c_max);
      }
      if(!found) radius *= 0.5;
      moved = moved || found;
    }
    return moved;
  }

  // The compass search's directions for a vertex of motion dimension
  // `motion` (3: the 6 axes and 8 diagonals; 2: 8 in the plane orthogonal to
  // `frame`; 1: both ways along `frame`); returns their number.
  static int compass_directions(int motion, const Vec3& frame, Vec3* directions)
  {
    int nd = 0;
    if(motion == 3)
    {
      for(int c = 0; c < 3; ++c)
        for(double sign : {-1.0, 1.0})
        {
          Vec3 u{0, 0, 0};
          u[c] = sign;
          directions[nd++] = u;
        }
      const double r = 1 / std::sqrt(3.0);
      for(int k = 0; k < 8; ++k) directions[nd++] = Vec3{k & 1 ? r : -r, k & 2 ? r : -r, k & 4 ? r : -r};
    }
    else if(motion == 2)
    {
      Vec3 t1, t2;
      tangent_basis(frame, t1, t2);
      const double r = std::sqrt(0.5);
      const double c[8][2] = {{1, 0}, {r, r}, {0, 1}, {-r, r}, {-1, 0}, {-r, -r}, {0, -1}, {r, -r}};
      for(const auto& w : c) directions[nd++] = w[0] * t1 + w[1] * t2;
    }
    else
    {
      directions[nd++] = frame;
      directions[nd++] = -1.0 * frame;
    }
    return nd;
  }

  // The part of direction d in the motion space of vertex v.
  Vec3 constrained_direction(std::uint32_t v, const Vec3& d) const
  {
    if(motion_[v] == 3) return d;
    const Vec3& f = boundary_->frames[v];
    if(motion_[v] == 2) return d - dot(d, f) * f;
    return dot(d, f) * f;
  }

  // The mean length of the edges from v to the other vertices of its star's
  // elements (each counted once per element); 0 for an empty star.
  double mean_star_edge_length(std::uint32_t v) const
  {
    double length = 0;
    int count = 0;
    for(std::uint32_t entry : star(v))
      for(std::uint32_t w : elements_[entry / K])
        if(w != v)
        {
          length += std::sqrt(squared_length(x_[w] - x_[v]));
          ++count;
        }
    return count == 0 ? 0 : length / count;
  }

  // True if v moved.
  bool polish_vertex(std::uint32_t v, bool largest)
  {
    double c_min, c_max, flat[2];
    if(!star_quality(v, x_[v], c_min, c_max, false, 2, -2, nullptr, flat)) return false;
    const bool on_geometry = boundary_ && boundary_->on_geometry[v];
    std::uint32_t failed = 0; // where the last trial failed in v's star
    // Moves v to y (a boundary vertex goes back onto its geometry first) if
    // that improves its star.
    auto try_move = [&](Vec3 y) {
      Vec3 frame = on_geometry ? boundary_->frames[v] : Vec3{0, 0, 0};
      if(on_geometry) y = boundary_->project(v, y, frame);
      if(y == x_[v] || !improves_star(v, y, largest, c_min, c_max, &failed, flat)) return false;
      x_[v] = y;
      if(on_geometry)
      {
        boundary_->frames[v] = frame;
        if(boundary_->accept) boundary_->accept(v, x_[v]);
      }
      return true;
    };
    bool newton_moved = false;
    for(int step = 0; step < 3; ++step)
    {
      Vec3 g{0, 0, 0};
      Sym3 H{0, 0, 0, 0, 0, 0};
      for(std::uint32_t entry : star(v))
      {
        const std::size_t e = entry / K;
        if(e >= n_energy_ || is_kept_flat(e)) continue;
        Vec3 p[L];
        gather(e, p);
        Element::add_powered_vertex_derivatives(p, int(entry % K), opt_.mu, ideal_size(e), 8.0,
                                                Element::shape_scale(p), g, H);
      }
      const Vec3 d = constrained_newton_step(v, g, H);
      if(d[0] == 0 && d[1] == 0 && d[2] == 0) break;
      bool improved = false;
      for(double t = 1; t > 1.0 / 64 && !improved; t *= 0.5) improved = try_move(x_[v] - t * d);
      if(!improved) break;
      newton_moved = true;
    }
    if(newton_moved || !opt_.polish_search) return newton_moved;
    // Where Newton's direction makes the star worse at once (typically a cap
    // whose two faces lie on the curved surface), a compass search in the
    // vertex's motion space: fixed directions at half its mean edge
    // length, the best improving one taken, the radius halved when none
    // improves.
    Vec3 directions[14];
    const int nd = compass_directions(motion_[v], motion_[v] < 3 ? boundary_->frames[v] : Vec3{0, 0, 0}, directions);
    const double length = mean_star_edge_length(v);
    if(length == 0) return false;
    bool moved = false;
    double radius = 0.5 * length;
    const double smallest = radius / 32;
    for(int round = 0; round < 16 && radius >= smallest; ++round)
    {
      // Each trial must beat the best one so far (improves_star tightens c_min, c_max).
      const Vec3 from = x_[v];
      const Vec3 from_frame = on_geometry ? boundary_->frames[v] : Vec3{0, 0, 0};
      Vec3 best = from, best_frame = from_frame;
      for(int k = 0; k < nd; ++k)
      {
        Vec3 y = from + radius * directions[k], frame = from_frame;
        if(on_geometry) y = boundary_->project(v, y, frame);
        if(y == from || !improves_star(v, y, largest, c_min, c_max, &failed, flat)) continue;
        best = y;
        best_frame = frame;
      }
      if(best == from) { radius *= 0.5; continue; }
      moved = true;
      x_[v] = best;
      if(on_geometry)
      {
        boundary_->frames[v] = best_frame;
        if(boundary_->accept) boundary_->accept(v, x_[v]);
      }
    }
    return moved;
  }

  std::size_t apply_moves()
  {
    return parallel_reduce_index(
      x_.size(), std::size_t(0),
      [&](std::size_t v) -> std::size_t {
        const Vec3& d = direction_[v];
        if(d[0] == 0 && d[1] == 0 && d[2] == 0) return 0;
        x_[v] += d;
        return 1;
      },
      [](std::size_t a, std::size_t b) { return a + b; });
  }

  struct Stats
  {
    double energy = 0;
    double cos_min_angle = -2; // the largest cosine: worst small angle
    double cos_max_angle = 2;  // the smallest cosine: worst large angle
    double guard_cos_min_angle = -2, guard_cos_max_angle = 2; // the same without the caps
  };

  Iteration_report measure(int iteration)
  {
    const Stats s = parallel_reduce_index(
      n_energy_, Stats(),
      [&](std::size_t e) {
        Stats r;
        Vec3 p[L];
        gather(e, p);
        const bool movable = is_movable(e);
        double scale, key_min = -2, key_max = 2;
        Element::measure_element(p, opt_.mu, ideal_size(e), opt_.exponent, movable, scale, r.energy, key_min, key_max);
        element_scratch_[e] = float(scale);
        // The reduction runs on the element's angle keys (monotone in the
        // cosines), turned into cosines once at the end.
        if(movable)
        {
          r.cos_min_angle = key_min;
          r.cos_max_angle = key_max;
          if(is_cap_.empty() || !is_cap_[e])
          {
            r.guard_cos_min_angle = r.cos_min_angle;
            r.guard_cos_max_angle = r.cos_max_angle;
          }
        }
        return r;
      },
      [](const Stats& a, const Stats& b) {
        Stats r;
        r.energy = a.energy + b.energy;
        r.cos_min_angle = (std::max)(a.cos_min_angle, b.cos_min_angle);
        r.cos_max_angle = (std::min)(a.cos_max_angle, b.cos_max_angle);
        r.guard_cos_min_angle = (std::max)(a.guard_cos_min_angle, b.guard_cos_min_angle);
        r.guard_cos_max_angle = (std::min)(a.guard_cos_max_angle, b.guard_cos_max_angle);
        return r;
      });
    // Keys back to cosines; -2 and 2 (no movable element) stay.
    auto cosine = [](double key) { return key < -1.5 || key > 1.5 ? key : Element::cosine_of_key(key); };
    worst_.energy = s.energy;
    worst_.cos_min_angle = cosine(s.cos_min_angle);
    worst_.cos_max_angle = cosine(s.cos_max_angle);
    worst_.guard_cos_min_angle = cosine(s.guard_cos_min_angle);
    worst_.guard_cos_max_angle = cosine(s.guard_cos_max_angle);
    if(!is_cap_.empty())
      parallel_for_each_index(boundary_->caps.size(), [&](std::size_t i) {
        Vec3 p[L];
        gather(boundary_->caps[i], p);
        Element::angle_cosine_extremes(p, cap_cos_[2 * i], cap_cos_[2 * i + 1]);
      });
    Iteration_report report;
    report.iteration = iteration;
    report.energy = worst_.energy;
    const double rad = 180.0 / 3.14159265358979323846;
    report.min_angle = worst_.cos_min_angle < -1.5 ? 0 : std::acos((std::min)(1.0, worst_.cos_min_angle)) * rad;
    report.max_angle = worst_.cos_max_angle > 1.5 ? 180 : std::acos((std::max)(-1.0, worst_.cos_max_angle)) * rad;
    return report;
  }

  std::vector<Vec3>& x_;
  const std::vector<Element_vertices>& elements_;
  std::size_t n_energy_;
  std::vector<std::uint8_t> may_stay_flat_; // per element without energy: not positive at the start
  const std::vector<std::uint8_t>& motion_;
  Boundary_motion* boundary_;
  const std::vector<Vec3>* references_;
  std::size_t chunk_size_ = 1;
  std::vector<std::uint32_t> chunks_by_colour_, colour_offsets_; // chunk indices, colour by colour
  Kernel_options opt_;
  Stats worst_;
  std::vector<Vec3> direction_;   // per vertex: its move (the gradient sum while directions are computed)
  std::vector<Sym3> hessian_;     // per vertex: the Hessian sum (other sums when that is free)
  std::vector<float> vertex_scale_; // per vertex: the smallest scale its elements ask, in step control
  std::vector<double> vertex_size_;
  // One float per element, used by phases in turn: measure() leaves each
  // element's shape scale 1/V^(2/3) there for compute_directions(),
  // control_steps() the scale each element proposes, project_boundary_moves()
  // and polish_worst_elements() marks.
  std::vector<float> element_scratch_;
  // Per vertex, from step control to polishing: its step changed in this
  // round, it is listed for rescaling, its step changed after round 0 or was
  // projected (so move_mark_ is stale around it).
  std::vector<std::uint8_t> vertex_mark_;
  static constexpr std::uint8_t changed_bit = 1, listed_bit = 2, stale_bit = 4;
  // Per energy element, when polishing runs: its polishing mark at the
  // position step control's round 0 tried (unknown_mark if none).
  std::vector<std::uint8_t> move_mark_;
  static constexpr std::uint8_t unknown_mark = 4;
  // The elements around the vertices polishing works on, as element * K +
  // local index in element order, alive during polish_worst_elements() only.
  std::vector<std::uint32_t> star_vertices_, star_offsets_, star_entries_;
  std::vector<std::uint64_t> star_listed_; // one bit per vertex: has a star
  std::vector<std::uint32_t> star_rank_;   // listed vertices before each 64-bit word
  std::size_t peak_star_bytes_ = 0; // their largest footprint in this run, for working_memory_bytes()
  // While the run's end polishes the worst elements, caps kept flat are
  // elements like any other: one of them may be the worst, and moving a
  // vertex in its plane towards the opposite edge raises its smallest angle.
  bool polishing_extremes_ = false;
  std::vector<std::uint8_t> is_cap_;       // per energy element, when the boundary has caps
  std::vector<double> cap_cos_;            // each cap's own (cos of min angle, cos of max angle)

};

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
