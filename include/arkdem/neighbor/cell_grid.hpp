// Candidate contacts within a skin: particle pairs with |xi - xj| < ri + rj + skin and particle-wall pairs with
// signed distance < r + skin. Built on a uniform cell grid (O(N), rows in parallel); a brute-force O(N^2) reference sits
// beside it for the tests. Lists are sorted lexicographically (first, second), first < second.
#pragma once
#include <cstdint>
#include <vector>

#include "arkdem/neighbor/compact.hpp"
#include "arkdem/neighbor/periodic.hpp"
#include "arkdem/scene.hpp"
#include "arkdem/state.hpp"

namespace arkdem {

struct PairList {
  std::vector<std::uint32_t> first, second;
  std::size_t size() const { return first.size(); }
  void clear() { first.clear(); second.clear(); }
};

// Buffers of a build, kept between builds by a caller that rebuilds often (DemSystem): no allocation and no page
// faults after the first build (fresh per-thread buffers cost more than the rows on two threads).
struct CellGridWork {
  std::vector<std::uint32_t> cell_of, start, items;
  // The position and radius of items[s] at s, for the vector search of the rows (AVX-512): candidates read in cell
  // order, eight of a cell range at a time. Not with `compact_memory` (32 bytes a particle while the list is built:
  // DemSystem's large systems), nor without AVX-512; the plain search then reads them through `items`.
  std::vector<PositionRadius> placed;
  bool compact_memory = false;
  std::vector<PairList> parts;  // per thread
  std::size_t last_total = 0;   // pairs found by the previous build: room is reserved for 10 % more (25 % without
                                // compact_memory)
};

// Periodic axes of `box` use minimum-image distances (positions should lie in the box; the grid wraps them anyway).
// The cell-grid build runs its rows in parallel (OpenMP); the list is the same, in the same order, for any thread count.
void build_pairs_cell_grid(const std::vector<Vec3>& x, const std::vector<double>& radius,
                           const std::vector<std::uint8_t>& active, double skin, PairList& out,
                           const PeriodicBox& box = {}, CellGridWork* work = nullptr);
void build_pairs_brute_force(const std::vector<Vec3>& x, const std::vector<double>& radius,
                             const std::vector<std::uint8_t>& active, double skin, PairList& out,
                             const PeriodicBox& box = {});
// Wall candidates: first = particle, second = wall index; every active particle nearer a wall than its radius plus
// the skin, in (particle, wall) order. The reference is the plain double loop; the fast build tests a chunk's
// particles wall by wall into bit masks (up to 64 walls; more take the reference), in parallel.
void build_wall_pairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
                      const std::vector<std::uint8_t>& active, const std::vector<PlaneWall>& walls, double skin,
                      PairList& out);
void build_wall_pairs_reference(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                const std::vector<std::uint8_t>& active, const std::vector<PlaneWall>& walls,
                                double skin, PairList& out);

// Copies history from an old sorted list to a new sorted one for the pairs present in both; others start at 0.
void transfer_history(const PairList& old_list, const std::vector<Vec3>& old_history, const PairList& new_list,
                      std::vector<Vec3>& new_history);

}  // namespace arkdem
