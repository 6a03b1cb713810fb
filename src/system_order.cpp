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
  if (n < 2 || !(rmax > 0)) return false;
  // The next build's list buffer is idle until the build that follows: released, so that the re-ordering's own
  // arrays (a 32-bit user number, a position and a sort key per particle) do not raise the peak memory.
  // (Released before the sort, whose keys are the largest of those arrays, even if the order turns out unchanged.)
  scratch_ = PairList{};
  std::vector<std::uint32_t> where;
  {
    std::vector<std::uint32_t> order;
    // cells of the list build's size: about one particle each in a packing
    cell_order(state_.x, state_.active, 2 * rmax + skin_, order);
    bool same = true;
    for (std::size_t k = 0; k < n && same; ++k) same = order[k] == k;
    if (same) return false;
    where.resize(n);
    for (std::size_t k = 0; k < n; ++k) where[order[k]] = static_cast<std::uint32_t>(k);
    permute_particles(order, where);
  }
  renumber_lists(where);
  return true;
}

std::vector<std::uint32_t> DemSystem::memory_positions() const {
  std::vector<std::uint32_t> pos(state_.size());
  for (std::size_t k = 0; k < pos.size(); ++k) pos[user_id(k)] = static_cast<std::uint32_t>(k);
  return pos;
}

void DemSystem::permute_particles(const std::vector<std::uint32_t>& order, const std::vector<std::uint32_t>& where) {
  const std::size_t n = order.size();
  std::vector<std::uint8_t> done;  // in place, cycle by cycle: no second copy of any array (peak memory)
  permute(state_.x, order, done); permute(state_.v, order, done); permute(state_.w, order, done);
  permute(state_.active, order, done);
  permute(props_.radius, order, done); permute(props_.mass, order, done); permute(props_.inv_mass, order, done);
  permute(props_.inv_inertia, order, done); permute(props_.material, order, done); permute(props_.fixed, order, done);
  permute(shift_, order, done);
  // the last evaluation's forces (a rebuild is followed by an evaluation, but forces() stays aligned meanwhile)
  permute(out_.force, order, done); permute(out_.torque, order, done);
  permute(out_.damping_force, order, done); permute(out_.damping_torque, order, done);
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
  if (identity) user_id_.clear();
  else user_id_.swap(uid);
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
    PairList& to = wall_scratch_;
    to.first.resize(nw); to.second.resize(nw);
    std::vector<Vec3>& hist = out_.wall_history;
    hist.resize(nw);
    for (std::size_t q = 0; q < nw; ++q) {
      const std::uint32_t at = start[where[wall_pairs_.first[q]]]++;
      to.first[at] = where[wall_pairs_.first[q]];
      to.second[at] = wall_pairs_.second[q];
      hist[at] = wall_hist_[q];
    }
    std::swap(wall_pairs_, to);
    std::swap(wall_hist_, hist);
  }
}

}  // namespace arkdem
