#include "arkdem/neighbor/reorder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

namespace arkdem {

void cell_order(const std::vector<Vec3>& x, const std::vector<std::uint8_t>& active, double cell,
                std::vector<std::uint32_t>& order) {
  const std::size_t n = x.size();
  constexpr double kBig = std::numeric_limits<double>::max();
  Vec3 lo{kBig, kBig, kBig}, hi{-kBig, -kBig, -kBig};
  for (std::size_t i = 0; i < n; ++i)
    if (active[i])
      for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], x[i][k]); hi[k] = std::max(hi[k], x[i][k]); }
  // Axes from the longest extent (slowest) to the shortest (fastest): the thinnest layers.
  std::array<int, 3> axis{0, 1, 2};
  std::stable_sort(axis.begin(), axis.end(), [&](int a, int b) { return hi[a] - lo[a] > hi[b] - lo[b]; });
  constexpr double kMaxCell = (1u << 21) - 1;  // 21 bits per axis in the key
  // (key, index): the index breaks ties, so the order is total and the sort has one answer
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t key = std::numeric_limits<std::uint64_t>::max();  // inactive: after every active particle
    if (active[i]) {
      key = 0;
      for (int a : axis) {
        const double q = std::floor((x[i][a] - lo[a]) / cell);
        key = key << 21 | (q >= 0 ? static_cast<std::uint64_t>(std::min(q, kMaxCell)) : 0);  // NaN goes to 0
      }
    }
    keyed[i] = {key, static_cast<std::uint32_t>(i)};
  }
  std::sort(keyed.begin(), keyed.end());
  order.resize(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = keyed[k].second;
}

}  // namespace arkdem
