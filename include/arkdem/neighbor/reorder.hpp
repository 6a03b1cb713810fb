// Memory order of the particles: by cell of a uniform grid, the cells in raster order with the longest axis of the
// particle cloud slowest, so that particles near in space are near in memory (a particle's partners lie within a
// layer of it) and a run of consecutive particles (a sweep block) is a slab that pushes only into the next one or
// two blocks. (A Morton order measured slower: a block's partners above it lie many blocks on, and the sweep scans
// every block between a pushing block and the one pushed into; docs/architecture.md.)
#pragma once
#include <cstdint>
#include <vector>

#include "arkdem/vec3.hpp"

namespace arkdem {

// order[k] = the particle that goes to memory position k: active particles by their cell (edge `cell`, counted from
// the lowest active position; cells in raster order, the axis of the largest extent slowest, the smallest fastest,
// equal extents z before y before x), particles of one cell in their current order; inactive particles last, in their current order. Deterministic.
void cell_order(const std::vector<Vec3>& x, const std::vector<std::uint8_t>& active, double cell,
                std::vector<std::uint32_t>& order);

// a_new[k] = a[order[k]], in place (cycle by cycle; `done` is scratch, one byte per element); an empty array (a
// quantity the scene does not use) stays empty.
template <class T>
void permute(std::vector<T>& a, const std::vector<std::uint32_t>& order, std::vector<std::uint8_t>& done) {
  if (a.empty()) return;
  done.assign(order.size(), 0);
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (done[k]) continue;
    const T first = a[k];
    std::size_t j = k;
    while (true) {  // position j takes what was at order[j]
      done[j] = 1;
      const std::size_t from = order[j];
      if (from == k) { a[j] = first; break; }
      a[j] = a[from];
      j = from;
    }
  }
}

}  // namespace arkdem
