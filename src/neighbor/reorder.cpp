#include "arkdem/neighbor/reorder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace arkdem {

void cell_order(const std::vector<Vec3>& x, const std::vector<std::uint8_t>& active, double cell,
                std::vector<std::uint32_t>& order) {
  if (!(cell > 0)) throw std::invalid_argument("cell_order: the cell edge must be > 0");
  const std::size_t n = x.size();
  constexpr double kBig = std::numeric_limits<double>::max();
  Vec3 lo{kBig, kBig, kBig}, hi{-kBig, -kBig, -kBig};
  for (std::size_t i = 0; i < n; ++i)
    if (active[i])
      for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], x[i][k]); hi[k] = std::max(hi[k], x[i][k]); }
  // Axes from the longest extent (slowest) to the shortest (fastest): the thinnest layers. Equal extents keep z
  // slowest and x fastest (the order of a lattice generator).
  std::array<int, 3> axis{2, 1, 0};
  std::stable_sort(axis.begin(), axis.end(), [&](int a, int b) { return hi[a] - lo[a] > hi[b] - lo[b]; });
  // Cells per axis; a cloud too sparse for a 32-bit cell number gets coarser cells.
  std::array<std::uint64_t, 3> dims{1, 1, 1};
  auto set_dims = [&] {
    for (int k = 0; k < 3; ++k) {
      const double d = std::floor((hi[k] - lo[k]) / cell) + 1;
      dims[k] = d < 1 ? 1 : static_cast<std::uint64_t>(std::min(d, 4.0e9));
    }
  };
  if (n) set_dims();
  while (static_cast<double>(dims[0]) * static_cast<double>(dims[1]) * static_cast<double>(dims[2]) >= 4294967295.0) {
    cell *= 2;
    set_dims();
  }
  // cell number << 32 | index: the index breaks ties, so the order is total and one sort of 8-byte keys gives it
  std::vector<std::uint64_t> keyed(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t c = 0xffffffffu;  // inactive: after every active particle
    if (active[i]) {
      c = 0;
      for (int a : axis) {
        const double q = std::floor((x[i][a] - lo[a]) / cell);  // NaN goes to cell 0
        c = c * dims[a] + (q >= 0 ? std::min(static_cast<std::uint64_t>(std::min(q, 4.0e9)), dims[a] - 1) : 0);
      }
    }
    keyed[i] = c << 32 | i;
  }
  std::sort(keyed.begin(), keyed.end());
  order.resize(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = static_cast<std::uint32_t>(keyed[k] & 0xffffffffu);
}

}  // namespace arkdem
