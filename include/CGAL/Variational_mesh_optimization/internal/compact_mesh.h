// SPDX-License-Identifier: GPL-3.0-or-later
// The compact indexed mesh the kernel runs on, renumbered for locality:
// vertices in Morton (Z-curve) order of their positions, elements sorted by
// their smallest vertex. Mesh generators number vertices in insertion order,
// which scatters neighbours across memory; renumbering makes the per-vertex
// gathers of the kernel hit the cache.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_COMPACT_MESH_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_COMPACT_MESH_H

#include <CGAL/Variational_mesh_optimization/internal/vec3.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <utility>
#include <vector>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

template <int K>
struct Compact_mesh
{
  std::vector<Vec3> points;
  std::vector<std::array<std::uint32_t, K>> elements; // energy elements first
  std::size_t number_of_energy_elements = 0;
  std::vector<std::uint8_t> motion;
  std::vector<std::uint32_t> position_of; // original vertex index -> index in `points`
  std::vector<std::uint32_t> element_origin; // index in `elements` -> original element index
};

inline std::uint64_t spread_bits_by_3(std::uint64_t v)
{
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

// `elements` refer to original vertex indices; the first
// `number_of_energy_elements` carry energy.
template <int K>
Compact_mesh<K> make_compact_mesh(const std::vector<Vec3>& points,
                                  const std::vector<std::array<std::uint32_t, K>>& elements,
                                  std::size_t number_of_energy_elements, const std::vector<std::uint8_t>& motion)
{
  const std::size_t n = points.size();
  Compact_mesh<K> m;
  Vec3 lo = {1e300, 1e300, 1e300}, hi = {-1e300, -1e300, -1e300};
  for(const Vec3& p : points)
    for(int c = 0; c < 3; ++c) { lo[c] = (std::min)(lo[c], p[c]); hi[c] = (std::max)(hi[c], p[c]); }
  const double extent = (std::max)({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-300});
  const double scale = double((1 << 21) - 1) / extent;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
  for(std::size_t i = 0; i < n; ++i)
  {
    std::uint64_t key = 0;
    for(int c = 0; c < 3; ++c) key |= spread_bits_by_3(std::uint64_t((points[i][c] - lo[c]) * scale)) << c;
    keyed[i] = {key, std::uint32_t(i)};
  }
  std::sort(keyed.begin(), keyed.end());
  m.points.resize(n);
  m.motion.resize(n);
  m.position_of.resize(n);
  for(std::size_t k = 0; k < n; ++k)
  {
    const std::uint32_t old = keyed[k].second;
    m.position_of[old] = std::uint32_t(k);
    m.points[k] = points[old];
    m.motion[k] = motion[old];
  }
  // Counting sort of each group of elements by its smallest new vertex index.
  m.elements.resize(elements.size());
  m.element_origin.resize(elements.size());
  m.number_of_energy_elements = number_of_energy_elements;
  auto sort_group = [&](std::size_t begin, std::size_t end) {
    std::vector<std::uint32_t> start(n + 1, 0);
    auto smallest = [&](std::size_t e) {
      std::uint32_t s = m.position_of[elements[e][0]];
      for(int k = 1; k < K; ++k) s = (std::min)(s, m.position_of[elements[e][k]]);
      return s;
    };
    for(std::size_t e = begin; e < end; ++e) ++start[smallest(e) + 1];
    for(std::size_t v = 0; v < n; ++v) start[v + 1] += start[v];
    for(std::size_t e = begin; e < end; ++e)
    {
      std::array<std::uint32_t, K> r;
      for(int k = 0; k < K; ++k) r[k] = m.position_of[elements[e][k]];
      const std::size_t slot = begin + start[smallest(e)]++;
      m.elements[slot] = r;
      m.element_origin[slot] = std::uint32_t(e);
    }
  };
  sort_group(0, number_of_energy_elements);
  sort_group(number_of_energy_elements, elements.size());
  return m;
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
