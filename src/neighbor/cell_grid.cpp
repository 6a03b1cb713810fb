#include "arkdem/neighbor/cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <omp.h>

namespace arkdem {

namespace {
inline bool within(const Vec3& a, const Vec3& b, double cutoff, const PeriodicBox& box) {
  return norm2(box.min_image(a - b)) < cutoff * cutoff;
}
}  // namespace

void build_pairs_brute_force(const std::vector<Vec3>& x, const std::vector<double>& radius,
                             const std::vector<std::uint8_t>& active, double skin, PairList& out,
                             const PeriodicBox& box) {
  out.clear();
  const std::size_t n = x.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!active[i]) continue;
    for (std::size_t j = i + 1; j < n; ++j)
      if (active[j] && within(x[i], x[j], radius[i] + radius[j] + skin, box)) {
        out.first.push_back(static_cast<std::uint32_t>(i));
        out.second.push_back(static_cast<std::uint32_t>(j));
      }
  }
}

void build_pairs_cell_grid(const std::vector<Vec3>& x, const std::vector<double>& radius,
                           const std::vector<std::uint8_t>& active, double skin, PairList& out,
                           const PeriodicBox& box, CellGridWork* work) {
  out.clear();
  CellGridWork local;
  CellGridWork& ws = work ? *work : local;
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
  for (int k = 0; k < 3; ++k)
    if (box.periodic[k]) { lo[k] = box.lo[k]; hi[k] = box.lo[k] + box.length[k]; }
  // Cell edge >= the largest possible cutoff, so only the 27 surrounding cells can hold partners.
  double cell = 2 * rmax + skin;
  long dims[3];
  double edge[3];
  auto set_dims = [&] {
    for (int k = 0; k < 3; ++k) {
      // A periodic axis is divided into whole cells of at least `cell`; an open axis spans the particles.
      dims[k] = box.periodic[k] ? std::max(1L, static_cast<long>(box.length[k] / cell))
                                : std::max(1L, static_cast<long>((hi[k] - lo[k]) / cell) + 1);
      edge[k] = box.periodic[k] ? box.length[k] / dims[k] : cell;
    }
  };
  set_dims();
  // A sparse cloud could ask for far more cells than particles; grow the cells until it does not.
  while (static_cast<double>(dims[0]) * dims[1] * dims[2] > 8.0 * n_active + 64) { cell *= 1.5; set_dims(); }
  const std::size_t n_cells = static_cast<std::size_t>(dims[0] * dims[1] * dims[2]);
  auto coord = [&](const Vec3& p, int k) {
    long c = static_cast<long>(std::floor((p[k] - lo[k]) / edge[k]));
    if (box.periodic[k]) { c %= dims[k]; if (c < 0) c += dims[k]; }
    return std::clamp(c, 0L, dims[k] - 1);
  };
  std::vector<std::uint32_t>& cell_of = ws.cell_of;
  std::vector<std::uint32_t>& start = ws.start;
  std::vector<std::uint32_t>& items = ws.items;
  cell_of.resize(n);
  start.assign(n_cells + 1, 0);
  items.resize(n_active);
  // Cell of each particle in parallel (the divisions are the cost), then a serial counting sort.
#pragma omp parallel for schedule(static) if (n >= 2048)
  for (std::size_t i = 0; i < n; ++i)
    cell_of[i] = active[i] ? static_cast<std::uint32_t>(coord(x[i], 0) + dims[0] * (coord(x[i], 1) + dims[1] * coord(x[i], 2)))
                           : 0;
  for (std::size_t i = 0; i < n; ++i)
    if (active[i]) ++start[cell_of[i] + 1];
  for (std::size_t c = 0; c < n_cells; ++c) start[c + 1] += start[c];
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      if (active[i]) items[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
  }
  // Neighbouring cell coordinates along one axis: wrapped on a periodic axis (each cell once even when the axis
  // has fewer than 3 cells), clipped on an open one.
  auto neighbours = [&](int k, long c, long* out_c) {
    int m = 0;
    for (long d = -1; d <= 1; ++d) {
      long v = c + d;
      if (box.periodic[k]) {
        v = ((v % dims[k]) + dims[k]) % dims[k];
        bool seen = false;
        for (int q = 0; q < m; ++q) seen |= out_c[q] == v;
        if (seen) continue;
      } else if (v < 0 || v >= dims[k]) {
        continue;
      }
      out_c[m++] = v;
    }
    return m;
  };
  // Neighbouring coordinates of every cell coordinate along each axis, once per build (not per particle).
  std::vector<long> nbr[3];
  std::vector<int> nbr_count[3];
  for (int k = 0; k < 3; ++k) {
    nbr[k].resize(3 * static_cast<std::size_t>(dims[k]));
    nbr_count[k].resize(static_cast<std::size_t>(dims[k]));
    for (long c = 0; c < dims[k]; ++c) nbr_count[k][c] = neighbours(k, c, &nbr[k][3 * c]);
  }
  const bool periodic = box.any();
  // Rows in parallel: each thread takes a contiguous range of particles and fills its own buffer; buffers are
  // joined in thread order, so the list is sorted by (first, second) whatever the thread count.
  const int max_threads = omp_get_max_threads();
  std::vector<PairList>& parts = ws.parts;
  if (parts.size() < static_cast<std::size_t>(max_threads)) parts.resize(max_threads);
  for (PairList& p : parts) p.clear();
  // Room for the expected list up front: growing by doubling would hold up to three times the list at once.
  if (ws.last_total) {
    const std::size_t expect = ws.last_total + ws.last_total / 10 + 64;
    out.first.reserve(expect);
    out.second.reserve(expect);
    for (int t = 1; t < max_threads; ++t) {
      parts[t].first.reserve(expect / max_threads);
      parts[t].second.reserve(expect / max_threads);
    }
  }
#pragma omp parallel if (n >= 2048)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const std::size_t i0 = n * t / nt, i1 = n * (t + 1) / nt;
    PairList& mine = t == 0 ? out : parts[t];  // thread 0 writes the output directly (no copy, less memory)
    std::vector<std::uint32_t> row;
    for (std::size_t i = i0; i < i1; ++i) {
      if (!active[i]) continue;
      row.clear();
      const long c = cell_of[i];
      const long cx = c % dims[0], cy = (c / dims[0]) % dims[1], cz = c / (dims[0] * dims[1]);
      const long* nxs = &nbr[0][3 * cx];
      const long* nys = &nbr[1][3 * cy];
      const long* nzs = &nbr[2][3 * cz];
      const int mx = nbr_count[0][cx], my = nbr_count[1][cy], mz = nbr_count[2][cz];
      const Vec3 xi = x[i];
      const double ri = radius[i];
      for (int a = 0; a < mz; ++a)
        for (int b = 0; b < my; ++b) {
          const long base = dims[0] * (nys[b] + dims[1] * nzs[a]);
          for (int d = 0; d < mx; ++d) {
            const long cc = nxs[d] + base;
            for (std::uint32_t s = start[cc]; s < start[cc + 1]; ++s) {
              const std::uint32_t j = items[s];
              if (j <= i) continue;
              const double cut = ri + radius[j] + skin;  // the brute-force reference's expression
              const Vec3 dij = periodic ? box.min_image(xi - x[j]) : xi - x[j];
              if (norm2(dij) < cut * cut) row.push_back(j);
            }
          }
        }
      std::sort(row.begin(), row.end());
      for (std::uint32_t j : row) {
        mine.first.push_back(static_cast<std::uint32_t>(i));
        mine.second.push_back(j);
      }
    }
  }
  std::size_t total = out.size();
  for (int t = 1; t < max_threads; ++t) total += parts[t].size();
  out.first.reserve(total);
  out.second.reserve(total);
  for (int t = 1; t < max_threads; ++t) {
    out.first.insert(out.first.end(), parts[t].first.begin(), parts[t].first.end());
    out.second.insert(out.second.end(), parts[t].second.begin(), parts[t].second.end());
  }
  // A list far below its capacity (the first build, or a loosening packing) gives the memory back.
  if (out.first.capacity() > total + total / 4 + 1024) {
    out.first.shrink_to_fit();
    out.second.shrink_to_fit();
  }
  ws.last_total = total;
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
