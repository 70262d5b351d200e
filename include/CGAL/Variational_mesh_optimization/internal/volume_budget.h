// SPDX-License-Identifier: GPL-3.0-or-later
// The volume bound of sliding boundaries: how much each subdomain's volume
// may still change, shared out among the boundary vertices that move it.
//
// Each subdomain's volume is measured exactly from its boundary faces
// (oriented out of it; an interface appears once for each side), so the
// ledger is the real volume, not a sum of estimates. The allowance is the
// range of +-tolerance * its volume around the start. Before each iteration
// the room left on each side of a subdomain's change so far is measured
// (after a loss, there is more room to gain), and three quarters of each
// side are shared out to the vertices on its boundary, by boundary area
// times a weight (the vertices of bad elements get more): each vertex may
// then lose and gain up to its shares. A vertex's move is measured with its
// neighbours where they are, which is exact for one vertex at a time;
// vertices that move together in a concurrent (Jacobi) step add cross
// terms, which the quarter kept back absorbs: `concurrent_step_fits` checks
// that it does, exactly, and the kernel drops the step's boundary moves if
// it does not. So no subdomain's volume ever changes by more than its
// allowance.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_VOLUME_BUDGET_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_VOLUME_BUDGET_H

#include <CGAL/Variational_mesh_optimization/internal/vec3.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

class Volume_budget
{
public:
  // Each share hands out this fraction of what is left; the rest is kept
  // back for the cross terms of concurrent moves. On raw ~100K Mesh_3
  // meshes of CGAL's hand, dragon, elephant and fandisk, 0.75 gave higher
  // minima than 0.5 on all four; 0.9 lowered the post-processed elephant.
  static constexpr double shared_fraction = 0.75;

  Volume_budget() = default;

  /// `faces[f]` bounds subdomain `subdomain[f]` (numbered from 0) and is
  /// oriented out of it. Each subdomain may change its volume by `tolerance`
  /// times its volume at `points`, which the budget keeps reading (the
  /// array the kernel moves), or times `reference[s]` (the volumes a run
  /// started from, when the faces have changed since: boundary caps taken
  /// out).
  Volume_budget(const std::vector<Vec3>& points, const std::vector<std::array<std::uint32_t, 3>>& faces,
                const std::vector<std::uint32_t>& subdomain, double tolerance,
                const std::vector<double>* reference = nullptr)
    : current_(&points), faces_(faces), face_subdomain_(subdomain), tolerance_(tolerance)
  {
    const std::size_t n = points.size();
    std::uint32_t subdomains = 0;
    for(std::uint32_t s : subdomain) subdomains = (std::max)(subdomains, s + 1);
    subdomains_ = subdomains;
    // A fixed origin near the faces keeps the sums of signed volumes accurate.
    origin_ = Vec3{0, 0, 0};
    for(const auto& f : faces_)
      for(std::uint32_t v : f) origin_ += (1.0 / (3.0 * double(faces_.size()))) * points[v];
    reference_ = volumes();
    if(reference && reference->size() == reference_.size()) reference_ = *reference;
    allowance_.resize(subdomains);
    for(std::uint32_t s = 0; s < subdomains; ++s) allowance_[s] = tolerance * std::abs(reference_[s]);
    left_.assign(subdomains, 0.0);

    // Slots: one per (vertex, subdomain whose boundary it is on), each with
    // its fan of faces (the two other vertices, in the face's orientation).
    std::vector<std::array<std::uint32_t, 3>> uses; // (vertex, subdomain, face)
    uses.reserve(3 * faces_.size());
    for(std::size_t f = 0; f < faces_.size(); ++f)
      for(std::uint32_t v : faces_[f]) uses.push_back({v, face_subdomain_[f], std::uint32_t(f)});
    std::sort(uses.begin(), uses.end());
    slot_offsets_.assign(n + 1, 0);
    for(std::size_t i = 0; i < uses.size(); ++i)
    {
      const bool new_slot = i == 0 || uses[i][0] != uses[i - 1][0] || uses[i][1] != uses[i - 1][1];
      if(new_slot)
      {
        ++slot_offsets_[uses[i][0] + 1];
        slot_subdomain_.push_back(uses[i][1]);
        fan_offsets_.push_back(std::uint32_t(fan_.size()));
        area_.push_back(0.0);
      }
      const auto& t = faces_[uses[i][2]];
      const int k = t[0] == uses[i][0] ? 0 : t[1] == uses[i][0] ? 1 : 2;
      fan_.push_back({t[(k + 1) % 3], t[(k + 2) % 3]});
      area_.back() += 0.5 * std::sqrt(squared_length(cross(points[t[1]] - points[t[0]], points[t[2]] - points[t[0]]))) / 3;
    }
    fan_offsets_.push_back(std::uint32_t(fan_.size()));
    for(std::size_t v = 0; v < n; ++v) slot_offsets_[v + 1] += slot_offsets_[v];
    budget_up_.assign(slot_subdomain_.size(), 0.0);
    budget_down_.assign(slot_subdomain_.size(), 0.0);
    committed_.assign(slot_subdomain_.size(), 0.0);
    pending_.assign(slot_subdomain_.size(), 0.0);
    pending_from_ = points;
    pending_to_ = points;
  }

  bool empty() const { return faces_.empty(); }
  double tolerance() const { return tolerance_; }
  const std::vector<double>& reference() const { return reference_; }
  const std::vector<double>& allowance() const { return allowance_; }
  std::size_t number_of_subdomains() const { return subdomains_; }

  /// Each subdomain's volume now, measured from its faces.
  std::vector<double> volumes() const
  {
    std::vector<double> v(subdomains_, 0.0);
    const std::vector<Vec3>& p = *current_;
    for(std::size_t f = 0; f < faces_.size(); ++f)
    {
      const auto& t = faces_[f];
      v[face_subdomain_[f]] += dot(p[t[0]] - origin_, cross(p[t[1]] - origin_, p[t[2]] - origin_)) / 6;
    }
    return v;
  }

  /// Shares out `shared_fraction` of the room left on each side of each
  /// subdomain's allowance, to its boundary vertices by area times `weight`
  /// (per vertex; empty: 1).
  void share(const std::vector<float>& weight)
  {
    if(empty()) return;
    const std::vector<double> now = volumes();
    std::vector<double> total(reference_.size(), 0.0);
    auto slot_weight = [&](std::size_t v, std::size_t i) { return area_[i] * (weight.empty() ? 1.0 : double(weight[v])); };
    for(std::size_t v = 0; v + 1 < slot_offsets_.size(); ++v)
      for(std::uint32_t i = slot_offsets_[v]; i < slot_offsets_[v + 1]; ++i) total[slot_subdomain_[i]] += slot_weight(v, i);
    // The allowance is a range, [-allowance, allowance] around the
    // reference: a subdomain that has lost volume has more room to gain it
    // back than to lose more, and each direction is shared out on its own.
    std::vector<double> room_up(reference_.size()), room_down(reference_.size());
    for(std::size_t s = 0; s < reference_.size(); ++s)
    {
      const double change = now[s] - reference_[s];
      room_up[s] = (std::max)(0.0, allowance_[s] - change);
      room_down[s] = (std::max)(0.0, allowance_[s] + change);
      left_[s] = (std::min)(room_up[s], room_down[s]);
    }
    for(std::size_t v = 0; v + 1 < slot_offsets_.size(); ++v)
      for(std::uint32_t i = slot_offsets_[v]; i < slot_offsets_[v + 1]; ++i)
      {
        const std::uint32_t s = slot_subdomain_[i];
        const double part = total[s] > 0 ? shared_fraction * slot_weight(v, i) / total[s] : 0.0;
        budget_up_[i] = part * room_up[s];
        budget_down_[i] = part * room_down[s];
        committed_[i] = 0;
      }
  }

  /// The largest fraction (in [0, 1]) of v's move from x to y that its
  /// budget allows, its neighbours staying where they are.
  double allowed_fraction(std::uint32_t v, const Vec3& x, const Vec3& y) const
  {
    double fraction = 1;
    for(std::uint32_t i = slot_offsets_[v]; i < slot_offsets_[v + 1]; ++i)
    {
      const double change = slot_change(i, x, y), spent = committed_[i];
      if(fits(i, spent + change)) continue;
      const double s = change > 0 ? (budget_up_[i] - spent) / change : (-budget_down_[i] - spent) / change;
      fraction = (std::min)(fraction, (std::max)(0.0, s));
    }
    return fraction;
  }

  /// Whether v's move from x to y fits its budget; if it does, it is
  /// recorded as v's pending change (`accept` commits it). Thread-safe for
  /// distinct vertices.
  bool record(std::uint32_t v, const Vec3& x, const Vec3& y)
  {
    for(std::uint32_t i = slot_offsets_[v]; i < slot_offsets_[v + 1]; ++i)
      if(!fits(i, committed_[i] + slot_change(i, x, y))) return false;
    for(std::uint32_t i = slot_offsets_[v]; i < slot_offsets_[v + 1]; ++i) pending_[i] = slot_change(i, x, y);
    if(slot_offsets_[v] < slot_offsets_[v + 1])
    {
      pending_from_[v] = x;
      pending_to_[v] = y;
    }
    return true;
  }

  /// Commits v's move to y: a position recorded for v since its last
  /// commit, from the same start (a search may record several trials and
  /// take any of them). If y is not the last one recorded, its change is
  /// measured again, with v's neighbours where they are (where they were
  /// then, when they have not moved since).
  void accept(std::uint32_t v, const Vec3& y)
  {
    const std::uint32_t first = slot_offsets_[v], last = slot_offsets_[v + 1];
    if(first == last) return;
    if(!(y == pending_to_[v]))
      for(std::uint32_t i = first; i < last; ++i) pending_[i] = slot_change(i, pending_from_[v], y);
    for(std::uint32_t i = first; i < last; ++i) committed_[i] += pending_[i];
  }

  /// For a concurrent step (`moves[v]` added to every vertex at once, each
  /// move recorded alone): whether the cross terms between moving
  /// neighbours, measured exactly, fit in what the last share kept back.
  bool concurrent_step_fits(const std::vector<Vec3>& moves) const
  {
    if(empty()) return true;
    const std::vector<Vec3>& p = *current_;
    auto moving = [&](std::uint32_t v) { return moves[v][0] != 0 || moves[v][1] != 0 || moves[v][2] != 0; };
    std::vector<double> cross_terms(reference_.size(), 0.0);
    for(std::size_t f = 0; f < faces_.size(); ++f)
    {
      const auto& t = faces_[f];
      if(!moving(t[0]) && !moving(t[1]) && !moving(t[2])) continue;
      const Vec3 a = p[t[0]] - origin_, b = p[t[1]] - origin_, c = p[t[2]] - origin_;
      const Vec3 a2 = a + moves[t[0]], b2 = b + moves[t[1]], c2 = c + moves[t[2]];
      cross_terms[face_subdomain_[f]] += (dot(a2, cross(b2, c2)) - dot(a, cross(b, c))) / 6;
    }
    for(std::size_t v = 0; v < moves.size() && v + 1 < slot_offsets_.size(); ++v)
      if(moving(std::uint32_t(v)))
        for(std::uint32_t i = slot_offsets_[v]; i < slot_offsets_[v + 1]; ++i) cross_terms[slot_subdomain_[i]] -= pending_[i];
    for(std::size_t s = 0; s < reference_.size(); ++s)
      if(std::abs(cross_terms[s]) > (1 - shared_fraction) * left_[s]) return false;
    return true;
  }

private:
  bool fits(std::uint32_t i, double change) const { return change <= budget_up_[i] && change >= -budget_down_[i]; }

  // Change of the slot's subdomain volume when its vertex moves from x to
  // y, its neighbours staying (exact: the volume is linear in one vertex).
  double slot_change(std::uint32_t i, const Vec3& x, const Vec3& y) const
  {
    const std::vector<Vec3>& p = *current_;
    Vec3 a{0, 0, 0};
    for(std::uint32_t j = fan_offsets_[i]; j < fan_offsets_[i + 1]; ++j) a += cross(p[fan_[j][0]] - x, p[fan_[j][1]] - x);
    return dot(y - x, a) / 6;
  }

  const std::vector<Vec3>* current_ = nullptr;
  std::vector<std::array<std::uint32_t, 3>> faces_;
  std::vector<std::uint32_t> face_subdomain_;
  std::size_t subdomains_ = 0;
  Vec3 origin_{0, 0, 0};
  std::vector<double> reference_, allowance_, left_; // per subdomain
  double tolerance_ = 0;
  std::vector<std::uint32_t> slot_offsets_;           // per vertex, into the slots
  std::vector<std::uint32_t> slot_subdomain_, fan_offsets_;
  std::vector<std::array<std::uint32_t, 2>> fan_;
  std::vector<double> area_, budget_up_, budget_down_, committed_, pending_; // per slot
  std::vector<Vec3> pending_from_, pending_to_;                               // per vertex: the last recorded move
};

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
