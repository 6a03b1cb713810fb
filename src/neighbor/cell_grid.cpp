#include "arkdem/neighbor/cell_grid.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <omp.h>

#include "../simd/lanes8.hpp"

namespace arkdem {

namespace {
// The partners of particle `self` (at xi, radius ri) among the candidates of its cell ranges, eight of a range at a
// time: the plain search's tests (j > self, (dx dx + dy dy) + dz dz < ((ri + rj) + skin)^2, the same roundings:
// no fused multiply-adds) as lane masks, the partners packed into r (room for m + 8 numbers) with a compress.
[[gnu::target("avx512f,avx512dq,avx512vl")]] std::size_t row_avx512(const PositionRadius* placed,
                                                                   const std::uint32_t* items,
                                                                   const std::uint32_t (*range)[2], int nr,
                                                                   const Vec3& xi, double ri, double skin,
                                                                   std::uint32_t self, const PeriodicBox& box,
                                                                   std::uint32_t* r) {
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i me = _mm256_set1_epi32(static_cast<int>(self));
  const lanes8::Lanes a{_mm512_set1_pd(xi.x), _mm512_set1_pd(xi.y), _mm512_set1_pd(xi.z), _mm512_set1_pd(ri)};
  const __m512d sk = _mm512_set1_pd(skin);
  std::size_t m = 0;
  for (int q = 0; q < nr; ++q) {
    const std::uint32_t s1 = range[q][1];
    for (std::uint32_t s = range[q][0]; s < s1; s += 8) {
      const std::uint32_t count = std::min<std::uint32_t>(8, s1 - s);
      const __mmask8 valid = static_cast<__mmask8>((1u << count) - 1);
      const __m256i j = _mm256_maskz_loadu_epi32(valid, items + s);
      // no partner among eight candidates up to self (j > self): in a memory order by cell, which DemSystem keeps,
      // the ranges of the cells before self's
      const __mmask8 later = _mm256_mask_cmpgt_epu32_mask(valid, j, me);
      if (later == 0) continue;
      // the lanes past the range read its last record again (their result is masked off)
      alignas(32) std::uint32_t k[8];
      _mm256_store_si256(reinterpret_cast<__m256i*>(k),
                         _mm256_min_epu32(_mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(s)), lane),
                                          _mm256_set1_epi32(static_cast<int>(s1 - 1))));
      const lanes8::Lanes b = lanes8::records(placed, k);
      const lanes8::Lanes d = lanes8::separation(a, b, box);
      const __m512d d2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(d.x, d.x), _mm512_mul_pd(d.y, d.y)), _mm512_mul_pd(d.z, d.z));
      const __m512d cut = _mm512_add_pd(_mm512_add_pd(a.r, b.r), sk);
      const __mmask8 keep = later & _mm512_cmp_pd_mask(d2, _mm512_mul_pd(cut, cut), _CMP_LT_OQ);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(r + m), _mm256_maskz_compress_epi32(keep, j));
      m += static_cast<std::size_t>(__builtin_popcount(keep));
    }
  }
  return m;
}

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
  const bool vector_rows = !ws.compact_memory && compact_vectorised();
  if (vector_rows) {
    ws.placed.resize(n_active);
    PositionRadius* __restrict pl = ws.placed.data();
#pragma omp parallel for schedule(static) if (n >= 2048)
    for (std::size_t s = 0; s < n_active; ++s) {
      const std::uint32_t j = items[s];
      pl[s] = {x[j].x, x[j].y, x[j].z, radius[j]};
    }
  } else {
    std::vector<PositionRadius>().swap(ws.placed);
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
  // Along x, the neighbouring cells of each cell coordinate as runs of consecutive coordinates.
  struct XRuns { long lo[3], hi[3]; int count = 0; };
  std::vector<XRuns> xruns(static_cast<std::size_t>(dims[0]));
  for (long c = 0; c < dims[0]; ++c) {
    long v[3];
    const int m = nbr_count[0][c];
    std::copy(&nbr[0][3 * c], &nbr[0][3 * c] + m, v);
    for (int q = 1; q < m; ++q)  // at most three: an insertion sort
      for (int k = q; k > 0 && v[k - 1] > v[k]; --k) std::swap(v[k - 1], v[k]);
    XRuns& xr = xruns[static_cast<std::size_t>(c)];
    for (int q = 0; q < m; ++q) {
      if (xr.count > 0 && xr.hi[xr.count - 1] + 1 == v[q]) { xr.hi[xr.count - 1] = v[q]; continue; }
      xr.lo[xr.count] = xr.hi[xr.count] = v[q];
      ++xr.count;
    }
  }
  const bool periodic = box.any();
  // Rows in parallel: each thread takes a contiguous range of particles and fills its own buffer; buffers are
  // joined in thread order, so the list is sorted by (first, second) whatever the thread count.
  const int max_threads = omp_get_max_threads();
  std::vector<PairList>& parts = ws.parts;
  if (parts.size() < static_cast<std::size_t>(max_threads)) parts.resize(max_threads);
  for (PairList& p : parts) p.clear();
  // Room for the expected list up front: growing by doubling would hold up to three times the list at once.
  // Grown by 10 % when less than 5 % is left (a list that grows a little at every build, as a settling bed does,
  // would otherwise be reallocated at every build); by 25 % where memory is not held tight (not `compact_memory`).
  const std::size_t part = ws.compact_memory ? 10 : 4;  // room: 1 / part
  if (ws.last_total) {
    const std::size_t expect = ws.last_total + ws.last_total / part + 64;
    if (out.first.capacity() < ws.last_total + ws.last_total / 20 + 32) {
      out.first.reserve(expect);
      out.second.reserve(expect);
    }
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
      const long c = cell_of[i];
      const long cx = c % dims[0], cy = (c / dims[0]) % dims[1], cz = c / (dims[0] * dims[1]);
      const long* nys = &nbr[1][3 * cy];
      const long* nzs = &nbr[2][3 * cz];
      const int my = nbr_count[1][cy], mz = nbr_count[2][cz];
      const XRuns& xr = xruns[static_cast<std::size_t>(cx)];
      // The surrounding cells as ranges of `items`: along x, neighbouring cells are consecutive cells of the grid
      // (one range for up to three cells; a periodic wrap makes two). Room for every particle in them (the row is
      // filled without a branch per candidate).
      std::uint32_t range[27][2];
      int nr = 0;
      std::size_t room = 0;
      for (int a = 0; a < mz; ++a)
        for (int b = 0; b < my; ++b) {
          const long base = dims[0] * (nys[b] + dims[1] * nzs[a]);
          for (int q = 0; q < xr.count; ++q) {
            const std::uint32_t s0 = start[base + xr.lo[q]], s1 = start[base + xr.hi[q] + 1];
            range[nr][0] = s0; range[nr][1] = s1; ++nr;
            room += s1 - s0;
          }
        }
      if (row.size() < room + 8) row.resize(room + room / 2 + 8);  // (+ 8: the vector search's last store)
      std::uint32_t* r = row.data();
      std::size_t m = 0;
      const Vec3 xi = x[i];
      const double ri = radius[i];
      const std::uint32_t self = static_cast<std::uint32_t>(i);
      const double* __restrict xp = &x[0].x;
      const double* __restrict rad = radius.data();
      if (vector_rows) m = row_avx512(ws.placed.data(), items.data(), range, nr, xi, ri, skin, self, box, r);
      else for (int q = 0; q < nr; ++q) {
        // Each particle of the range is stored and kept if it is a partner (whether one is, is as good as random:
        // a branch on it mispredicted). A range lists its particles by cell and ascending within a cell: in a
        // memory order by cell, which DemSystem keeps, the leading ones up to i (about half of all) are skipped
        // first. The open case in scalars: a Vec3 temporary went through the stack.
        std::uint32_t s0 = range[q][0];
        const std::uint32_t s1 = range[q][1];
        while (s0 < s1 && items[s0] <= self) ++s0;
        if (periodic) {
          for (std::uint32_t s = s0; s < s1; ++s) {
            const std::uint32_t j = items[s];
            const double cut = ri + rad[j] + skin;  // the brute-force reference's expression
            r[m] = j;
            m += (j > self) & (norm2(box.min_image(xi - x[j])) < cut * cut);
          }
        } else {
          for (std::uint32_t s = s0; s < s1; ++s) {
            const std::uint32_t j = items[s];
            const double cut = ri + rad[j] + skin;
            const double dx = xi.x - xp[3 * j], dy = xi.y - xp[3 * j + 1], dz = xi.z - xp[3 * j + 2];
            r[m] = j;
            m += (j > self) & (dx * dx + dy * dy + dz * dz < cut * cut);
          }
        }
      }
      // Sorted by partner: insertion sort (a row is short, and in a memory order by cell nearly sorted already).
      for (std::size_t q = 1; q < m; ++q) {
        const std::uint32_t v = r[q];
        std::size_t k = q;
        for (; k > 0 && r[k - 1] > v; --k) r[k] = r[k - 1];
        r[k] = v;
      }
      // (one pair at a time: inserting the row at once grew the lists differently, 8 MB more at the peak of 1e6)
      for (std::size_t q = 0; q < m; ++q) {
        mine.first.push_back(self);
        mine.second.push_back(r[q]);
      }
    }
  }
  std::size_t total = out.size();
  for (int t = 1; t < max_threads; ++t) total += parts[t].size();
  if (out.first.capacity() < total) {  // (with the same room: an exact fit would be outgrown at the next build)
    out.first.reserve(total + total / part);
    out.second.reserve(total + total / part);
  }
  for (int t = 1; t < max_threads; ++t) {
    out.first.insert(out.first.end(), parts[t].first.begin(), parts[t].first.end());
    out.second.insert(out.second.end(), parts[t].second.begin(), parts[t].second.end());
  }
  // A list far below its capacity (the first build, or a loosening packing) gives the memory back.
  if (out.first.capacity() > total + total / (part == 4 ? 2 : 4) + 1024) {
    out.first.shrink_to_fit();
    out.second.shrink_to_fit();
  }
  ws.last_total = total;
}

void build_wall_pairs_reference(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                const std::vector<std::uint8_t>& active, const std::vector<PlaneWall>& walls, double skin,
                                PairList& out) {
  out.clear();
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t w = 0; w < walls.size(); ++w)
      if (active[i] && dot(x[i] - walls[w].point, walls[w].normal) < radius[i] + skin) {
        out.first.push_back(static_cast<std::uint32_t>(i));
        out.second.push_back(static_cast<std::uint32_t>(w));
      }
}

namespace {
// Bit w of mask[k] set where particle i0 + k is active and nearer wall w than its radius plus the skin (the
// reference's test: its operations in its order), for up to 64 walls. The walls' loop outside the particles', so
// that a wall's numbers stay in registers (the test per particle and wall, reading the walls each time, was 13 % of
// the 1e4 lattice's rebuilds on one thread).
[[gnu::always_inline]] inline void wall_masks_body(const Vec3* x, const double* radius, const std::uint8_t* active,
                                                  const PlaneWall* walls, std::size_t nw, double skin, std::size_t i0,
                                                  std::size_t i1, std::uint64_t* mask) {
  for (std::size_t i = i0; i < i1; ++i) mask[i - i0] = 0;
  for (std::size_t w = 0; w < nw; ++w) {
    const Vec3 p = walls[w].point, nrm = walls[w].normal;
    const std::uint64_t bit = std::uint64_t{1} << w;
    for (std::size_t i = i0; i < i1; ++i)
      mask[i - i0] |= dot(x[i] - p, nrm) < radius[i] + skin ? bit : 0;
  }
  for (std::size_t i = i0; i < i1; ++i)
    if (!active[i]) mask[i - i0] = 0;
}
// The same, vectorised eight particles at a time where the processor has AVX-512 (no fused multiply-adds: the
// library is built with -ffp-contract=off, so the tests are the reference's roundings).
[[gnu::target("avx512f,avx512dq,avx512vl")]] void wall_masks_avx512(const Vec3* x, const double* radius,
                                                                   const std::uint8_t* active, const PlaneWall* walls,
                                                                   std::size_t nw, double skin, std::size_t i0,
                                                                   std::size_t i1, std::uint64_t* mask) {
  wall_masks_body(x, radius, active, walls, nw, skin, i0, i1, mask);
}
void wall_masks(const Vec3* x, const double* radius, const std::uint8_t* active, const PlaneWall* walls,
                std::size_t nw, double skin, std::size_t i0, std::size_t i1, std::uint64_t* mask) {
  if (compact_vectorised()) wall_masks_avx512(x, radius, active, walls, nw, skin, i0, i1, mask);
  else wall_masks_body(x, radius, active, walls, nw, skin, i0, i1, mask);
}
}  // namespace

void build_wall_pairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
                      const std::vector<std::uint8_t>& active, const std::vector<PlaneWall>& walls, double skin,
                      PairList& out) {
  const std::size_t n = x.size(), nw = walls.size();
  if (nw > 64) { build_wall_pairs_reference(x, radius, active, walls, skin, out); return; }
  // Chunks of particles in parallel: each chunk's masks (on the stack) counted, then formed again and written at the
  // chunk's offset in (particle, wall) order: the reference's list.
  constexpr std::size_t kChunk = 1024;
  const std::size_t nc = (n + kChunk - 1) / kChunk;
  std::vector<std::size_t> at(nc + 1, 0);
#pragma omp parallel for schedule(static) if (n >= 2 * kChunk)
  for (std::size_t c = 0; c < nc; ++c) {
    std::uint64_t mask[kChunk];
    const std::size_t i0 = c * kChunk, i1 = std::min(n, i0 + kChunk);
    wall_masks(x.data(), radius.data(), active.data(), walls.data(), nw, skin, i0, i1, mask);
    std::size_t m = 0;
    for (std::size_t k = 0; k < i1 - i0; ++k) m += static_cast<std::size_t>(std::popcount(mask[k]));
    at[c + 1] = m;
  }
  for (std::size_t c = 0; c < nc; ++c) at[c + 1] += at[c];
  out.first.resize(at[nc]);
  out.second.resize(at[nc]);
#pragma omp parallel for schedule(static) if (n >= 2 * kChunk)
  for (std::size_t c = 0; c < nc; ++c) {
    if (at[c + 1] == at[c]) continue;
    std::uint64_t mask[kChunk];
    const std::size_t i0 = c * kChunk, i1 = std::min(n, i0 + kChunk);
    wall_masks(x.data(), radius.data(), active.data(), walls.data(), nw, skin, i0, i1, mask);
    std::size_t q = at[c];
    for (std::size_t k = 0; k < i1 - i0; ++k)
      for (std::uint64_t bits = mask[k]; bits; bits &= bits - 1) {
        out.first[q] = static_cast<std::uint32_t>(i0 + k);
        out.second[q] = static_cast<std::uint32_t>(std::countr_zero(bits));
        ++q;
      }
  }
}

void transfer_history(const PairList& old_list, const std::vector<Vec3>& old_history, const PairList& new_list,
                      std::vector<Vec3>& new_history) {
  const std::size_t nn = new_list.size(), no = old_list.size();
  new_history.resize(nn);
  const auto key = [](const PairList& l, std::size_t k) {
    return (static_cast<std::uint64_t>(l.first[k]) << 32) | l.second[k];
  };
  // Both lists are sorted: each chunk of the new list merges against the old list from the first old key not
  // below its own first key (a binary search), so chunks run in parallel and give the serial merge's result.
  constexpr std::size_t kChunk = 4096;
  const std::size_t nc = (nn + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(static) if (nn >= 4 * kChunk)
  for (std::size_t c = 0; c < nc; ++c) {
    const std::size_t b0 = c * kChunk, b1 = std::min(nn, b0 + kChunk);
    std::size_t lo = 0, hi = no;
    const std::uint64_t k0 = key(new_list, b0);
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (key(old_list, mid) < k0) lo = mid + 1; else hi = mid;
    }
    std::size_t a = lo;
    for (std::size_t b = b0; b < b1; ++b) {
      const std::uint64_t kb = key(new_list, b);
      while (a < no && key(old_list, a) < kb) ++a;
      new_history[b] = a < no && key(old_list, a) == kb ? old_history[a] : Vec3{};
    }
  }
}

}  // namespace arkdem
