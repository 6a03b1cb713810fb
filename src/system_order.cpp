// DemSystem's memory order: particles re-ordered by cell at neighbour rebuilds (neighbor/reorder.hpp), with
// everything that refers to a particle by position carried along.
#include <algorithm>

#include "arkdem/neighbor/reorder.hpp"
#include "arkdem/rhs.hpp"

namespace arkdem {

bool DemSystem::reorder_particles() {
  const std::size_t n = state_.size();
  double rmax = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (state_.active[i]) rmax = std::max(rmax, props_.radius[i]);
  std::vector<std::uint32_t> order;
  // cells of the list build's size: about one particle each in a packing, and a block of them is compact
  cell_order(state_.x, state_.active, 2 * rmax + skin_, order);
  bool same = true;
  for (std::size_t k = 0; k < n && same; ++k) same = order[k] == k;
  if (same) return false;
  std::vector<std::uint32_t> where(n);
  for (std::size_t k = 0; k < n; ++k) where[order[k]] = static_cast<std::uint32_t>(k);
  permute_particles(order);
  renumber_lists(where);
  return true;
}

void DemSystem::permute_particles(const std::vector<std::uint32_t>& order) {
  const std::size_t n = order.size();
  std::vector<std::uint32_t> where(n);
  for (std::size_t k = 0; k < n; ++k) where[order[k]] = static_cast<std::uint32_t>(k);
  permute(state_.x, order); permute(state_.v, order); permute(state_.w, order); permute(state_.active, order);
  permute(props_.radius, order); permute(props_.mass, order); permute(props_.inv_mass, order);
  permute(props_.inv_inertia, order); permute(props_.material, order); permute(props_.fixed, order);
  permute(shift_, order);
  // the last evaluation's forces (a rebuild is followed by an evaluation, but forces() stays aligned meanwhile)
  permute(out_.force, order); permute(out_.torque, order);
  permute(out_.damping_force, order); permute(out_.damping_torque, order);
  // applied loads: ascending positions
  {
    std::vector<std::pair<std::uint32_t, Vec3>> loads;
    for (std::size_t q = 0; q < loaded_.size(); ++q) loads.push_back({where[loaded_[q]], loaded_force_[q]});
    std::sort(loads.begin(), loads.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (std::size_t q = 0; q < loads.size(); ++q) { loaded_[q] = loads[q].first; loaded_force_[q] = loads[q].second; }
  }
  for (BondEnds& e : bond_ends_) { e.i = where[e.i]; e.j = where[e.j]; }
  // user numbers: position k now holds the particle that was at order[k]
  std::vector<std::uint32_t> uid(n);
  for (std::size_t k = 0; k < n; ++k) uid[k] = static_cast<std::uint32_t>(user_id(order[k]));
  bool identity = true;
  for (std::size_t k = 0; k < n && identity; ++k) identity = uid[k] == k;
  if (identity) { user_id_.clear(); index_of_.clear(); return; }
  user_id_.swap(uid);
  index_of_.resize(n);
  for (std::size_t k = 0; k < n; ++k) index_of_[user_id_[k]] = static_cast<std::uint32_t>(k);
}

void DemSystem::renumber_lists(const std::vector<std::uint32_t>& where) {
  // Without tangential history the rebuild that follows starts every list afresh: nothing to carry.
  if (!history_) return;
  const std::size_t n = where.size();
  std::vector<std::uint32_t> start(n + 1);
  // Particle pairs: counting sort by the new first particle into scratch_ (its histories into the output's history
  // buffer, which the next evaluation overwrites), then each row sorted by the second.
  {
    const std::size_t np = pairs_.size();
    std::fill(start.begin(), start.end(), 0);
    for (std::size_t p = 0; p < np; ++p) ++start[std::min(where[pairs_.first[p]], where[pairs_.second[p]]) + 1];
    for (std::size_t k = 0; k < n; ++k) start[k + 1] += start[k];
    scratch_.first.resize(np); scratch_.second.resize(np);
    std::vector<Vec3>& hist = out_.pair_history;
    hist.resize(np);
    for (std::size_t p = 0; p < np; ++p) {
      const std::uint32_t a = where[pairs_.first[p]], b = where[pairs_.second[p]];
      const std::uint32_t at = start[std::min(a, b)]++;
      scratch_.first[at] = std::min(a, b);
      scratch_.second[at] = std::max(a, b);
      hist[at] = a < b ? pair_hist_[p] : -pair_hist_[p];
    }
    // start[k] is now the end of row k; rows are short: insertion sort
    for (std::size_t k = 0, r0 = 0; k < n; r0 = start[k], ++k)
      for (std::size_t p = r0 + 1; p < start[k]; ++p)
        for (std::size_t q = p; q > r0 && scratch_.second[q - 1] > scratch_.second[q]; --q) {
          std::swap(scratch_.second[q - 1], scratch_.second[q]);
          std::swap(hist[q - 1], hist[q]);
        }
    std::swap(pairs_, scratch_);
    std::swap(pair_hist_, hist);
  }
  // Wall pairs: a particle's row moves whole (its walls stay in order), history unchanged.
  {
    const std::size_t nw = wall_pairs_.size();
    std::fill(start.begin(), start.end(), 0);
    for (std::size_t q = 0; q < nw; ++q) ++start[where[wall_pairs_.first[q]] + 1];
    for (std::size_t k = 0; k < n; ++k) start[k + 1] += start[k];
    scratch_.first.resize(nw); scratch_.second.resize(nw);
    std::vector<Vec3>& hist = out_.wall_history;
    hist.resize(nw);
    for (std::size_t q = 0; q < nw; ++q) {
      const std::uint32_t at = start[where[wall_pairs_.first[q]]]++;
      scratch_.first[at] = where[wall_pairs_.first[q]];
      scratch_.second[at] = wall_pairs_.second[q];
      hist[at] = wall_hist_[q];
    }
    std::swap(wall_pairs_, scratch_);
    std::swap(wall_hist_, hist);
  }
}

}  // namespace arkdem
