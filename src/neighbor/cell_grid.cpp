#include "arkdem/neighbor/cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace arkdem {

namespace {
inline bool within(const Vec3& a, const Vec3& b, double cutoff) { return norm2(a - b) < cutoff * cutoff; }
}  // namespace

void build_pairs_brute_force(const std::vector<Vec3>& x, const std::vector<double>& radius,
                             const std::vector<std::uint8_t>& active, double skin, PairList& out) {
  out.clear();
  const std::size_t n = x.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!active[i]) continue;
    for (std::size_t j = i + 1; j < n; ++j)
      if (active[j] && within(x[i], x[j], radius[i] + radius[j] + skin)) {
        out.first.push_back(static_cast<std::uint32_t>(i));
        out.second.push_back(static_cast<std::uint32_t>(j));
      }
  }
}

void build_pairs_cell_grid(const std::vector<Vec3>& x, const std::vector<double>& radius,
                           const std::vector<std::uint8_t>& active, double skin, PairList& out) {
  out.clear();
  const std::size_t n = x.size();
  Vec3 lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
  Vec3 hi = -lo;
  double rmax = 0;
  std::size_t n_active = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!active[i]) continue;
    ++n_active;
    for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], x[i][k]); hi[k] = std::max(hi[k], x[i][k]); }
    rmax = std::max(rmax, radius[i]);
  }
  if (n_active < 2) return;
  // Cell edge >= the largest possible cutoff, so only the 27 surrounding cells can hold partners.
  double cell = 2 * rmax + skin;
  long dims[3];
  auto set_dims = [&] {
    for (int k = 0; k < 3; ++k) dims[k] = std::max(1L, static_cast<long>((hi[k] - lo[k]) / cell) + 1);
  };
  set_dims();
  // A sparse cloud could ask for far more cells than particles; grow the cells until it does not.
  while (static_cast<double>(dims[0]) * dims[1] * dims[2] > 8.0 * n_active + 64) { cell *= 1.5; set_dims(); }
  const std::size_t n_cells = static_cast<std::size_t>(dims[0] * dims[1] * dims[2]);
  auto coord = [&](const Vec3& p, int k) {
    return std::min(dims[k] - 1, static_cast<long>((p[k] - lo[k]) / cell));
  };
  std::vector<std::uint32_t> cell_of(n), start(n_cells + 1, 0), items(n_active);
  for (std::size_t i = 0; i < n; ++i) {
    if (!active[i]) continue;
    const long c = coord(x[i], 0) + dims[0] * (coord(x[i], 1) + dims[1] * coord(x[i], 2));
    cell_of[i] = static_cast<std::uint32_t>(c);
    ++start[c + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) start[c + 1] += start[c];
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      if (active[i]) items[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
  }
  std::vector<std::uint32_t> row;
  for (std::size_t i = 0; i < n; ++i) {
    if (!active[i]) continue;
    row.clear();
    const long c = cell_of[i];
    const long cx = c % dims[0], cy = (c / dims[0]) % dims[1], cz = c / (dims[0] * dims[1]);
    for (long dz = -1; dz <= 1; ++dz) {
      const long z = cz + dz;
      if (z < 0 || z >= dims[2]) continue;
      for (long dy = -1; dy <= 1; ++dy) {
        const long y = cy + dy;
        if (y < 0 || y >= dims[1]) continue;
        for (long dx = -1; dx <= 1; ++dx) {
          const long xx = cx + dx;
          if (xx < 0 || xx >= dims[0]) continue;
          const long cc = xx + dims[0] * (y + dims[1] * z);
          for (std::uint32_t s = start[cc]; s < start[cc + 1]; ++s) {
            const std::uint32_t j = items[s];
            if (j > i && within(x[i], x[j], radius[i] + radius[j] + skin)) row.push_back(j);
          }
        }
      }
    }
    std::sort(row.begin(), row.end());
    for (std::uint32_t j : row) {
      out.first.push_back(static_cast<std::uint32_t>(i));
      out.second.push_back(j);
    }
  }
}

void build_wall_pairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
                      const std::vector<std::uint8_t>& active, const std::vector<PlaneWall>& walls, double skin,
                      PairList& out) {
  out.clear();
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!active[i]) continue;
    for (std::size_t w = 0; w < walls.size(); ++w)
      if (dot(x[i] - walls[w].point, walls[w].normal) < radius[i] + skin) {
        out.first.push_back(static_cast<std::uint32_t>(i));
        out.second.push_back(static_cast<std::uint32_t>(w));
      }
  }
}

void transfer_history(const PairList& old_list, const std::vector<Vec3>& old_history, const PairList& new_list,
                      std::vector<Vec3>& new_history) {
  new_history.assign(new_list.size(), Vec3{});
  std::size_t a = 0;
  for (std::size_t b = 0; b < new_list.size(); ++b) {
    const auto key = [](const PairList& l, std::size_t k) {
      return (static_cast<std::uint64_t>(l.first[k]) << 32) | l.second[k];
    };
    const std::uint64_t kb = key(new_list, b);
    while (a < old_list.size() && key(old_list, a) < kb) ++a;
    if (a < old_list.size() && key(old_list, a) == kb) new_history[b] = old_history[a];
  }
}

}  // namespace arkdem
