// SPDX-License-Identifier: GPL-3.0-or-later
// Parallel loops: TBB when CGAL is linked with it, a plain loop otherwise.
// Every loop body writes only to its own index, so results do not depend on
// the number of threads; reductions use a deterministic partition.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_PARALLEL_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_INTERNAL_PARALLEL_H

#include <cstddef>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/partitioner.h>
#endif

namespace CGAL {
namespace Variational_mesh_optimization {
namespace internal {

constexpr std::size_t parallel_grain = 2048;

// `grain`: indices per task; smaller for expensive bodies on short ranges.
template <class Body>
void parallel_for_each_index(std::size_t n, const Body& body, std::size_t grain = parallel_grain)
{
#ifdef CGAL_LINKED_WITH_TBB
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for(std::size_t i = r.begin(); i != r.end(); ++i) body(i);
                    });
#else
  (void)grain;
  for(std::size_t i = 0; i < n; ++i) body(i);
#endif
}

// Reduces body(i) over [0, n) with join(a, b). The split points are fixed
// (simple partitioner, fixed grain), so floating-point sums are reproducible
// whatever the number of threads.
template <class T, class Body, class Join>
T parallel_reduce_index(std::size_t n, const T& identity, const Body& body, const Join& join)
{
  auto chunk = [&](std::size_t b, std::size_t e, T acc) {
    for(std::size_t i = b; i != e; ++i) acc = join(acc, body(i));
    return acc;
  };
#ifdef CGAL_LINKED_WITH_TBB
  return tbb::parallel_deterministic_reduce(
    tbb::blocked_range<std::size_t>(0, n, parallel_grain), identity,
    [&](const tbb::blocked_range<std::size_t>& r, T acc) { return chunk(r.begin(), r.end(), acc); },
    join, tbb::simple_partitioner());
#else
  // Same association as the TBB version: sum per grain-sized block, then
  // combine blocks by recursive halving.
  struct Rec
  {
    static T run(std::size_t b, std::size_t e, const T& id, const decltype(chunk)& c, const Join& j)
    {
      if(e - b <= parallel_grain) return c(b, e, id);
      const std::size_t m = b + (e - b) / 2;
      return j(run(b, m, id, c, j), run(m, e, id, c, j));
    }
  };
  return Rec::run(0, n, identity, chunk, join);
#endif
}

} // namespace internal
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
