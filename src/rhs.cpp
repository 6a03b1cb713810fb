#include "arkdem/rhs.hpp"

#include <stdexcept>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <limits>
#include <numbers>

#include <malloc.h>
#include <omp.h>

#include "arkdem/contact/contact.hpp"
#include "arkdem/neighbor/compact.hpp"
#include "simd/lanes8.hpp"

namespace arkdem {

namespace {
// Room for n entries before a per-pair array is resized to n, as the pair list gets it (cell_grid.cpp): 1 / part
// more once less than 5 % is left (part 10 for a large system, whose peak memory is held; 4 below
// release_list_min_). std::vector's own growth kept the first build's exact size, so the first later list a few pairs
// longer reallocated each history array and faulted in its new pages (1e5 bed: 25 ms for one array, 1.3 % of a
// 300-step run on one thread). With 10 % the 1e4 lattice, whose lists grow by a third as it collapses, still
// reallocated twice, each time about 3 ms of page faults at a rebuild that otherwise takes 1-1.5 ms.
template <class T>
void reserve_room(std::vector<T>& v, std::size_t n, std::size_t part) {
  if (v.capacity() < n + n / 20 + 32) v.reserve(n + n / part + 64);
}
}  // namespace

DemSystem::DemSystem(Scene scene_in) : scene_(std::move(scene_in)), table_(build_pair_table(scene_)) {
  const Scene& scene = scene_;
  const std::size_t n = scene.particles.size();
  block_ = sweep_block_size(n);
  props_.radius.resize(n); props_.mass.resize(n); props_.inv_mass.resize(n); props_.inv_inertia.resize(n);
  props_.material.resize(n);
  rotation_ = table_.any_tangential() || table_.any_rolling() || !scene.bonds.empty();
  history_ = table_.any_tangential();
  mixed_models_ = table_.any_model(ContactModel::Linear) && table_.any_model(ContactModel::HertzMindlin);
  state_.x.resize(n); state_.v.resize(n); state_.active.assign(n, 1);
  if (rotation_) state_.w.resize(n);
  double rmin = std::numeric_limits<double>::max();
  for (std::size_t i = 0; i < n; ++i) {
    const Particle& p = scene.particles[i];
    const double rho = scene.materials[p.material].density;
    const double m = 4.0 / 3.0 * std::numbers::pi * p.radius * p.radius * p.radius * rho;
    props_.radius[i] = p.radius;
    props_.mass[i] = m;
    total_mass_ += m;
    props_.inv_mass[i] = p.fixed ? 0.0 : 1.0 / m;  // a fixed particle never accelerates
    props_.inv_inertia[i] = p.fixed || scene.simulator.lock_rotation ? 0.0 : 1.0 / (0.4 * m * p.radius * p.radius);
    if (norm2(p.force) > 0) { loaded_.push_back(static_cast<std::uint32_t>(i)); loaded_force_.push_back(p.force); }
    props_.fixed.push_back(p.fixed ? 1 : 0);
    props_.material[i] = p.material;
    state_.x[i] = p.position;
    state_.v[i] = p.velocity;
    if (rotation_) state_.w[i] = p.angular_velocity;
    rmin = std::min(rmin, p.radius);
  }
  // The particle list has been moved into state and props: freed before the lists are built (peak memory).
  scene_.particles.clear();
  scene_.particles.shrink_to_fit();
  skin_ = scene.simulator.neighbor_skin ? *scene.simulator.neighbor_skin : (n ? 0.5 * rmin : 0.0);
  if (scene.simulator.domain) {
    const Domain& d = *scene.simulator.domain;
    for (int k = 0; k < 3; ++k) box_.periodic[k] = d.periodic[k];
    box_.lo = d.min;
    box_.length = d.max - d.min;
  }
  if (box_.any()) shift_.assign(n, Vec3{});  // only periodic axes wrap
  out_.force.assign(n, Vec3{});
  if (rotation_) out_.torque.assign(n, Vec3{});
  out_.damping_force.assign(n, Vec3{});
  if (rotation_) out_.damping_torque.assign(n, Vec3{});
  // Bonds: constants from the bond material and the initial geometry (docs/physics.md "Solid bonds").
  for (const Bond& b : scene.bonds) {
    const Material& m = scene.materials[b.material];
    BondParams bp;
    bp.length0 = norm(state_.x[b.j] - state_.x[b.i]);
    bp.diameter = b.diameter;
    bp.area = std::numbers::pi * b.diameter * b.diameter / 4;
    bp.inertia = std::numbers::pi * std::pow(b.diameter, 4) / 64;
    bp.polar = 2 * bp.inertia;
    const double g = m.youngs_modulus / (2 * (1 + m.poisson_ratio));
    bp.k_n = m.youngs_modulus * bp.area / bp.length0;
    bp.k_t = g * bp.area / bp.length0;
    bp.k_tw = g * bp.polar / bp.length0;
    bp.k_b = m.youngs_modulus * bp.inertia / bp.length0;
    const double mi = props_.mass[b.i], mj = props_.mass[b.j];
    const double ii = props_.inertia(b.i), ij = props_.inertia(b.j);
    const double m_eff = mi * mj / (mi + mj), i_eff = ii * ij / (ii + ij);
    const double z2 = 2 * b.damping_ratio;
    bp.c_n = z2 * std::sqrt(m_eff * bp.k_n);
    bp.c_t = z2 * std::sqrt(m_eff * bp.k_t);
    bp.c_tw = z2 * std::sqrt(i_eff * bp.k_tw);
    bp.c_b = z2 * std::sqrt(i_eff * bp.k_b);
    bp.tensile_strength = b.tensile_strength;
    bp.shear_strength = b.shear_strength;
    bond_params_.push_back(bp);
    bond_ends_.push_back({b.i, b.j});
  }
  const std::size_t nbond = scene.bonds.size();
  bond_state_.assign(nbond, BondState{});
  bond_status_.assign(nbond, BondStatus::Intact);
  out_.bond_state.assign(nbond, BondState{});
  out_.bond_rate.assign(nbond, BondState{});
  out_.bond_force.assign(nbond, Vec3{});
  out_.bond_moment.assign(nbond, Vec3{});
  out_.bond_overloaded.assign(nbond, 0);
  bond_results_.resize(nbond);
  need_contact_forces_ = scene.simulator.save_collisions;
  // The walls' points and normals as the wall compaction reads them (neighbor/compact.hpp).
  for (const PlaneWall& wall : scene.walls) {
    wall_records_.push_back({wall.point.x, wall.point.y, wall.point.z, 0.0});
    wall_records_.push_back({wall.normal.x, wall.normal.y, wall.normal.z, 0.0});
  }
  reorder_every_ = scene.simulator.reorder_every ? *scene.simulator.reorder_every
                                                 : (n >= kReorderMinParticles ? kReorderEveryDefault : 0);
  update_neighbors(true);
  compute_forces(0.0);
  commit_history();
  initial_energy_ = energies().mechanical();
}

void DemSystem::update_neighbors(bool force_rebuild) {
  double max_d2 = std::numeric_limits<double>::infinity();
  // (the measure of KickSums::max_d2; its centre 0 unless an integrator books its drift)
  if (!force_rebuild) max_d2 = displacement_measure(drift_centre());
  update_neighbors_with(max_d2);
}

double DemSystem::displacement_measure(const Vec3& u) const {
  const std::size_t n = state_.size();
  double m = 0;
#pragma omp parallel for reduction(max : m) schedule(static) if (n >= kParallelMin)
  for (std::size_t i = 0; i < n; ++i)
    if (state_.active[i]) m = std::max(m, norm2((state_.x[i] - x_at_build_[i]) - u));
  return m;
}

void DemSystem::update_neighbors_with(double max_d2, const Vec3& mass_dx) {
  const std::size_t n = state_.size();
  // what the true displacements may use, rounding of x_build allowed for (displacement2_limit())
  if (max_d2 <= displacement2_limit()) {
    if (!drift_plain_) drift_sum_ += mass_dx;
    return;
  }
  // The centred test failed. Where the particles do not move together (parts of the packing drifting in opposite
  // directions), |e - u| can exceed |e| (up to 2 max|e|), so the plain test, 2 max|e| within the room, may still
  // pass: asked then (a pass over the positions, once per build interval), it keeps the lists wherever the plain
  // test would, so the centre never costs rebuilds. Where it does keep them, the centre is 0 until the next build
  // (drift_plain_): the kicks then measure the plain test itself, without a pass at every step.
  const double room = skin_ - build_slack_;
  if (std::isfinite(max_d2) && room > 0 && norm2(drift_centre()) > 0 &&
      4.0 * displacement_measure(Vec3{}) <= room * room) {
    drift_plain_ = true;
    drift_sum_ = Vec3{};
    return;
  }
  ++rebuilds_;
  drift_sum_ = Vec3{};  // (the displacements start again from the new build's positions)
  drift_plain_ = false;
  // Peak memory at a rebuild of a large system, where the old and the new list are both held: the sweep's position
  // records (refilled by every sweep) are released for it, and the old list is not kept for the next build (below).
  if (n >= release_list_min_) std::vector<PositionRadius>().swap(position_radius_);
  if (box_.any())
    for (std::size_t i = 0; i < n; ++i)
      if (state_.active[i]) shift_[i] += box_.wrap(state_.x[i]);
  // Memory order by cell, at the first build and every reorder_every_ rebuilds (counted by rebuilds_, which a
  // checkpoint keeps: a continued run re-orders at the same steps).
  if (reorder_every_ > 0 && (rebuilds_ - 1) % static_cast<std::size_t>(reorder_every_) == 0 && reorder_particles())
    ++reorders_;
  x_at_build_.resize(n);
  double x_max = 0;
  // in parallel, so that no one thread pulls every particle's position into its cache (a maximum: in any order)
#pragma omp parallel for reduction(max : x_max) schedule(static) if (n >= kParallelMin)
  for (std::size_t i = 0; i < n; ++i) {
    x_at_build_[i] = to_float(state_.x[i]);
    x_max = std::max({x_max, std::fabs(state_.x[i].x), std::fabs(state_.x[i].y), std::fabs(state_.x[i].z)});
  }
  // |x - float(x)| <= |x| 2^-24 per component; twice that bound in the norm (both ends of 2 max|dx|), with margin
  build_slack_ = 4.0 * std::sqrt(3.0) * x_max * std::ldexp(1.0, -24);
  // The large buffers' addresses, to see whether the rebuild reallocated one (below).
  auto buffers = [this] {
    std::array<const void*, 8> b{pairs_.first.data(), pairs_.second.data(), scratch_.first.data(), scratch_.second.data(),
                                 pair_hist_.data(), out_.pair_history.data(), out_.pair_touch.data(), first_offsets_.data()};
    std::sort(b.begin(), b.end());
    return b;
  };
  const auto buffers_before = buffers();
  // Particle pairs: history follows the pair across the rebuild.
  grid_work_.compact_memory = n >= release_list_min_;  // (no cell-ordered copy of the positions either: see above)
  build_pairs_cell_grid(state_.x, props_.radius, state_.active, skin_, scratch_, box_, &grid_work_);
  // The output's history buffer (rewritten by every evaluation) serves as the new list's committed history.
  if (history_) {
    reserve_room(out_.pair_history, scratch_.size(), room_part());
    transfer_history(pairs_, pair_hist_, scratch_, out_.pair_history);
    std::swap(pair_hist_, out_.pair_history);
  }
  std::swap(pairs_, scratch_);
  // From release_list_min_ particles (kReleaseListMin) the old list goes (its pages back at the trim below) instead
  // of serving the next build: with it kept, the records of the next sweep came on top of two lists (1e6 lattice,
  // two threads: 502 MB, over the 500 bytes a particle; without: 481 MB). A smaller system keeps both: no page
  // faults at its frequent rebuilds.
  if (n >= release_list_min_) scratch_ = PairList{};
  // Wall pairs through their own scratch list: through scratch_ the wall list would keep the capacity (and resident
  // pages) of a particle-pair list, a third one.
  build_wall_pairs(state_.x, props_.radius, state_.active, scene_.walls, skin_, wall_scratch_);
  if (history_) {
    reserve_room(out_.wall_history, wall_scratch_.size(), room_part());
    transfer_history(wall_pairs_, wall_hist_, wall_scratch_, out_.wall_history);
    std::swap(wall_hist_, out_.wall_history);
  }
  std::swap(wall_pairs_, wall_scratch_);
  if (!history_) {
    reserve_room(pair_hist_, pairs_.size(), room_part());
    reserve_room(wall_hist_, wall_pairs_.size(), room_part());
    pair_hist_.assign(pairs_.size(), Vec3{}); wall_hist_.assign(wall_pairs_.size(), Vec3{});
  }

  after_build();
  // Lists that grew were reallocated; the blocks they left are free but stay resident inside the heap (glibc gives
  // back only its top), so each growth raised the peak memory by a list: the free pages go back to the system. Only
  // then, and only for a large system (release_list_min_, with the other memory measures above): a trim at every
  // rebuild cost up to 20 % of the 1e4 lattice run, and even at reallocations only it cost 5 % on two threads (its
  // own time, and the pages it gives back are faulted in again; the heap reuses them anyway).
  if (n >= release_list_min_ && buffers() != buffers_before) malloc_trim(0);
}

void DemSystem::after_build() {
  const std::size_t n = state_.size();
  // Rows of `first` and of walls are contiguous (the lists are sorted): per-particle offsets into both.
  // off[k] = the first entry whose key is not below k, set in parallel where the key changes (each slot once).
  auto offsets_of = [n](const std::vector<std::uint32_t>& keys, std::vector<std::uint32_t>& off) {
    off.resize(n + 1);
    const std::size_t m = keys.size();
    const std::uint32_t* key = keys.data();
    std::uint32_t* o = off.data();
    const std::size_t lead = m ? key[0] : n;
    for (std::size_t k = 0; k <= lead; ++k) o[k] = 0;
#pragma omp parallel for schedule(static) if (m >= 16384)
    for (std::size_t p = 1; p < m; ++p)
      for (std::size_t k = key[p - 1] + 1; k <= key[p]; ++k) o[k] = static_cast<std::uint32_t>(p);
    if (m)
      for (std::size_t k = key[m - 1] + 1; k <= n; ++k) o[k] = static_cast<std::uint32_t>(m);
  };
  offsets_of(pairs_.first, first_offsets_);
  offsets_of(wall_pairs_.first, wall_offsets_);
  const std::size_t np = pairs_.size(), nw = wall_pairs_.size();
  reserve_room(out_.pair_touch, np, room_part()); reserve_room(out_.wall_touch, nw, room_part());
  // A flag set wherever a history may be non-zero (the lists' histories carried over): an evaluation that updates
  // the histories in place zeroes those whose candidates do not touch (CompactOutput::in_place). Else all 0.
  // (by the bits: a -0 is zeroed to the +0 that an evaluation writing a new buffer would write; in parallel over
  // the candidates: after_build, serial in these two loops, was 5.6 of the 28.4 ms of the 1e4 lattice's rebuilds on
  // two threads, twenty-first session)
  auto flag = [](const std::vector<Vec3>& hist, std::vector<std::uint8_t>& touch) {
    touch.resize(hist.size());
    const Vec3* const h = hist.data();
    std::uint8_t* const f = touch.data();
    const std::size_t m = hist.size();
#pragma omp parallel for schedule(static) if (m >= 16384)
    for (std::size_t p = 0; p < m; ++p)
      f[p] = (std::bit_cast<std::uint64_t>(h[p].x) | std::bit_cast<std::uint64_t>(h[p].y) |
              std::bit_cast<std::uint64_t>(h[p].z)) != 0;
  };
  if (history_ && pair_hist_.size() == np) flag(pair_hist_, out_.pair_touch); else out_.pair_touch.assign(np, 0);
  if (history_ && wall_hist_.size() == nw) flag(wall_hist_, out_.wall_touch); else out_.wall_touch.assign(nw, 0);
  reserve_room(out_.pair_history, np, room_part()); reserve_room(out_.wall_history, nw, room_part());
  out_.pair_history.resize(np); out_.wall_history.resize(nw);
  if (history_ && need_rate_) {
    reserve_room(out_.pair_rate, np, room_part()); reserve_room(out_.wall_rate, nw, room_part());
    out_.pair_rate.resize(np); out_.wall_rate.resize(nw);
  }
  if (need_contact_forces_) {
    reserve_room(out_.pair_fn, np, room_part()); reserve_room(out_.pair_ft, np, room_part());
    reserve_room(out_.wall_fn, nw, room_part()); reserve_room(out_.wall_ft, nw, room_part());
    out_.pair_fn.resize(np); out_.pair_ft.resize(np); out_.wall_fn.resize(nw); out_.wall_ft.resize(nw);
  }
  mark_bonded_pairs();
  // The compaction's room: every candidate of the largest block touching.
  const std::size_t nb = (n + block_ - 1) / block_;
  if (blocks_.size() < nb) blocks_.resize(nb);
  contact_room_ = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    const std::size_t k0 = b * block_, k1 = std::min(n, k0 + block_);
    contact_room_ = std::max<std::size_t>(contact_room_, first_offsets_[k1] - first_offsets_[k0]);
  }
  // The blocks each block's rows reach, as a bit mask per block (`words` 64-bit words each), filled in parallel
  // block by block (the block size is a power of two: a shift, not a division per pair; the divisions were most of
  // this function's time); then each block's last target is its highest bit, and each block's first source the
  // earliest block with its bit (the numbers of a serial scan writing the sources directly, which this replaced:
  // with the flags above, the 1e4 lattice ran 0.244 -> 0.242 s on two threads).
  const int shift = std::countr_zero(block_);
  const std::size_t words = (nb + 63) / 64;
  block_reach_.assign(nb * words, 0);
  std::uint64_t* const reach = block_reach_.data();
  const std::uint32_t* second = pairs_.second.data();
#pragma omp parallel for schedule(static) if (np >= 16384)
  for (std::size_t bi = 0; bi < nb; ++bi) {
    const std::size_t k0 = bi * block_, k1 = std::min(n, k0 + block_);
    std::uint64_t* const mask = reach + bi * words;
    for (std::uint32_t p = first_offsets_[k0], p1 = first_offsets_[k1]; p < p1; ++p) {
      const std::size_t to = second[p] >> shift;
      mask[to >> 6] |= std::uint64_t{1} << (to & 63);
    }
    std::size_t last = bi;
    for (std::size_t wd = words; wd-- > 0;)
      if (mask[wd]) { last = std::max(last, 64 * wd + 63 - static_cast<std::size_t>(std::countl_zero(mask[wd]))); break; }
    blocks_[bi].last_target = last;
  }
  for (std::size_t to = 0; to < nb; ++to) {
    blocks_[to].first_source = to;
    for (std::size_t bi = 0; bi < to; ++bi)
      if (reach[bi * words + (to >> 6)] >> (to & 63) & 1) { blocks_[to].first_source = bi; break; }
  }
}

void DemSystem::restore_checkpoint(const SystemCheckpoint& c) {
  const std::size_t n = state_.size();
  auto need = [](bool ok, const char* what) {
    if (!ok) throw std::runtime_error(std::string("checkpoint does not fit the scene: ") + what);
  };
  need(c.state.size() == n && c.state.v.size() == n && c.state.active.size() == n, "particle count");
  need(c.state.has_rotation() == rotation_, "rotation");
  need(c.shift.size() == (box_.any() ? n : 0) && c.x_at_build.size() == n && c.force.size() == n && c.damping_force.size() == n,
       "per-particle arrays");
  need(!rotation_ || (c.torque.size() == n && c.damping_torque.size() == n), "torques");
  need(c.pair_history.size() == c.pairs.size() && c.wall_history.size() == c.wall_pairs.size(), "histories");
  need(!(history_ && need_rate_) || (c.pair_rate.size() == c.pairs.size() && c.wall_rate.size() == c.wall_pairs.size()), "rates");
  need(c.bond_rate.size() == bond_params_.size(), "bond rates");
  need(c.bond_state.size() == bond_params_.size() && c.bond_status.size() == bond_params_.size() &&
       c.bond_energy.size() == bond_params_.size(), "bonds");
  for (std::size_t p = 0; p < c.pairs.size(); ++p)
    need(c.pairs.first[p] < c.pairs.second[p] && c.pairs.second[p] < n, "pair list");
  for (std::size_t q = 0; q < c.wall_pairs.size(); ++q)
    need(c.wall_pairs.first[q] < n && c.wall_pairs.second[q] < scene_.walls.size(), "wall list");
  // The checkpoint's memory order: this system was built (and re-ordered) on its own, so its props, loads and bond
  // ends move to the saved order first.
  if (!c.order.empty()) {
    need(c.order.size() == n, "memory order");
    std::vector<std::uint8_t> seen(n, 0);
    for (std::uint32_t u : c.order) { need(u < n && !seen[u], "memory order"); seen[u] = 1; }
  }
  {
    const std::vector<std::uint32_t> pos = memory_positions();
    std::vector<std::uint32_t> to(n), where(n);
    bool same = true;
    for (std::size_t k = 0; k < n; ++k) {
      to[k] = pos[c.order.empty() ? k : c.order[k]];
      where[to[k]] = static_cast<std::uint32_t>(k);
      same = same && to[k] == k;
    }
    if (!same) permute_particles(to, where);
  }
  state_ = c.state;
  shift_ = c.shift;
  x_at_build_ = c.x_at_build;
  build_slack_ = c.build_slack;
  drift_sum_ = c.drift_sum;
  drift_plain_ = c.drift_plain;
  pairs_ = c.pairs;
  wall_pairs_ = c.wall_pairs;
  pair_hist_ = c.pair_history;
  wall_hist_ = c.wall_history;
  bond_state_ = c.bond_state;
  for (std::size_t b = 0; b < bond_status_.size(); ++b) {
    need(c.bond_status[b] <= 2, "bond status");
    bond_status_[b] = static_cast<BondStatus>(c.bond_status[b]);
    bond_results_[b].energy = c.bond_energy[b];
  }
  rebuilds_ = c.rebuilds;
  after_build();
  out_.force = c.force;
  out_.torque = c.torque;
  out_.damping_force = c.damping_force;
  out_.damping_torque = c.damping_torque;
  if (history_ && need_rate_) { out_.pair_rate = c.pair_rate; out_.wall_rate = c.wall_rate; }
  out_.bond_rate = c.bond_rate;
  out_.elastic = c.elastic;
  out_.elastic_bond = c.elastic_bond;
  out_.pair_history = pair_hist_;  // the committed ones (an RK integrator reads the output of its own evaluations)
  out_.wall_history = wall_hist_;
  out_.bond_state = bond_state_;
  dissipated_ = c.dissipated;
  external_work_ = c.external_work;
  removed_ = c.removed;
  released_ = c.released;
  initial_energy_ = c.initial_energy;
}

namespace {
// The vectorised contact kernel: columns of gathered contacts in, columns of results out (one contact per column
// entry), a pack of lanes_of<P> contacts per law evaluation. kChunk contacts per call.
constexpr int kChunk = 64;
enum Column { DX = 0, RI = 3, RJ, MI, MJ, VI, VJ = 10, WI = 13, WJ = 16, XI = 19, NCOL = 22 };
enum Result { F = 0, TI = 3, TJ = 6, HI = 9, FN = 12, EN, FD, TDI = 17, TDJ = 20, SL = 23, SP, SH, NN, OV = 29, VT,
              NRES = 33 };
using Columns = double[NCOL][kChunk];
using Results = double[NRES][kChunk];

// A block's contact totals, the same in every path (the reference loop, kernels of 2, 4 and 8 lanes): contact c of
// the block (in compaction order) goes to lane c mod 8 of each sum, and the lanes are added up in one fixed order at
// the end; the largest overlap / smaller radius is kept per lane with its first contact, and the block's is the
// largest of the lanes, the first contact on a tie: that of the plain running maximum.
struct ContactTotals {
  alignas(64) double elastic[8] = {}, slip[8] = {}, slip_power[8] = {}, ratio[8] = {};
  alignas(32) std::uint32_t at[8] = {};  // the contact of ratio[l]
  std::size_t shortened = 0;
  void add(std::uint32_t c, double energy, double slip_loss, double slip_pw, bool short_, double overlap, double r_i,
           double r_j) {
    const std::uint32_t l = c & 7;
    elastic[l] += energy; slip[l] += slip_loss; slip_power[l] += slip_pw;
    shortened += short_;
    const double ratio_c = overlap / std::min(r_i, r_j);
    if (ratio_c > ratio[l]) { ratio[l] = ratio_c; at[l] = c; }
  }
  static double sum(const double (&a)[8]) { return ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7])); }
  // the largest ratio and its contact (0 and -1 without contacts)
  std::pair<double, std::int64_t> largest() const {
    double best = 0;
    std::int64_t c = -1;
    for (int l = 0; l < 8; ++l)
      if (ratio[l] > best || (ratio[l] == best && ratio[l] > 0 && at[l] < c)) { best = ratio[l]; c = at[l]; }
    return {best, c};
  }
};

// add() for contacts c0 .. c0 + m - 1 (c0 a multiple of 8) from a chunk's result and gather columns, eight at a time
// (Energy = false: the energies' rows were not written; their sums stay 0; `rows` false: the slip power's row was
// not written, its sum stays 0).
template <bool Energy>
[[gnu::target("avx512f,avx512dq,avx512vl")]] void add_totals8(ContactTotals& t, std::uint32_t c0, int m,
                                                            const Results& res, const Columns& col, bool rows) {
  __m512d e = _mm512_load_pd(t.elastic), sl = _mm512_load_pd(t.slip), sp = _mm512_load_pd(t.slip_power);
  __m512d best = _mm512_load_pd(t.ratio);
  __m256i at = _mm256_load_si256(reinterpret_cast<const __m256i*>(t.at));
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  std::size_t shortened = 0;
  for (int g = 0; g < m; g += 8) {
    const __mmask8 in = m - g >= 8 ? 0xFF : static_cast<__mmask8>((1u << (m - g)) - 1);
    if constexpr (Energy) {
      e = _mm512_mask_add_pd(e, in, e, _mm512_load_pd(&res[EN][g]));
      sl = _mm512_mask_add_pd(sl, in, sl, _mm512_load_pd(&res[SL][g]));
      if (rows) sp = _mm512_mask_add_pd(sp, in, sp, _mm512_load_pd(&res[SP][g]));
    }
    shortened += static_cast<std::size_t>(
        __builtin_popcount(_mm512_mask_cmp_pd_mask(in, _mm512_load_pd(&res[SH][g]), _mm512_setzero_pd(), _CMP_NEQ_UQ)));
    // std::min(r_i, r_j): r_j < r_i ? r_j : r_i
    const __m512d ri = _mm512_load_pd(&col[RI][g]), rj = _mm512_load_pd(&col[RJ][g]);
    const __m512d rmin = _mm512_mask_blend_pd(_mm512_cmp_pd_mask(rj, ri, _CMP_LT_OQ), ri, rj);
    const __m512d ratio = _mm512_div_pd(_mm512_load_pd(&res[OV][g]), rmin);
    const __mmask8 up = _mm512_mask_cmp_pd_mask(in, ratio, best, _CMP_GT_OQ);
    best = _mm512_mask_mov_pd(best, up, ratio);
    at = _mm256_mask_mov_epi32(at, up, _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(c0 + g)), lane));
  }
  _mm512_store_pd(t.elastic, e); _mm512_store_pd(t.slip, sl); _mm512_store_pd(t.slip_power, sp);
  _mm512_store_pd(t.ratio, best);
  _mm256_store_si256(reinterpret_cast<__m256i*>(t.at), at);
  t.shortened += shortened;
}

// Wall = true: wall contacts through the same kernels, columns DX (the wall's normal), RI (the centre's distance
// from the plane), RJ (radius), MI (mass), VI, WI, XI; TI and TDI are the torques on the particle.
// Energy = false (a scene without the energy balance): the rows of the damping forces and torques and of the
// energies (FD, TDI, TDJ, EN, SL, SP) are not written, and what only they need is not computed (the law is inlined:
// its unused results are dead code); the forces, torques and histories are the same numbers.
// Rows = false: the rows only the per-contact outputs read (FN, NN, VT: the history's rate for ARKODE, the saved
// collision forces) are not written (7 of the 21 rows a contact without the energy balance; 1e4 bed on one thread
// 2 % faster), nor the slip power's (SP: only ARKODE's dissipation rate reads it, and only where the contacts have
// a tangential history, which is where `rows` is set; 1e4 bed with the balance on one thread 0.2-0.9 % faster,
// within the noise). Rows is a template argument: as a run-time flag its values (f_normal, n, v_t, the slip power)
// stayed live to the end of every evaluation; compiled out, the 1e4 bed on one thread ran 0.7 % faster with the
// balance and 1.3 % without it (twenty-first session).
template <class Law, bool Rot, PackType P, bool Wall, bool Energy, bool Rows>
ARKDEM_INLINE void evaluate_columns_as(const PairParams& pp, const Columns& col, Results& res, int count, double h) {
  for (int q = 0; q < count; q += lanes_of<P>) {
    auto in = [&col, q](int k) { P a; std::memcpy(&a, &col[k][q], sizeof a); return a; };
    auto in3 = [&in](int k) { return Vec3T<P>{in(k), in(k + 1), in(k + 2)}; };
    const Vec3T<P> wi = Rot ? in3(WI) : Vec3T<P>{};
    auto geometry = [&]() {
      if constexpr (Wall) return wall_geometry<Rot>(in3(DX), in(RI), in(RJ), in(MI), in3(VI), wi);
      else return pair_geometry<Rot>(in3(DX), in(RI), in(RJ), in(MI), in(MJ), in3(VI), in3(VJ), wi, Rot ? in3(WJ) : Vec3T<P>{});
    };
    const ContactGeometryT<P> g = geometry();
    const ContactResultT<P> r = evaluate_contact<Law, Rot>(pp, g, in3(XI), h);
    auto out = [&res, q](int k, const P& a) { std::memcpy(&res[k][q], &a, sizeof a); };
    auto out3 = [&out](int k, const Vec3T<P>& a) { out(k, a.x); out(k + 1, a.y); out(k + 2, a.z); };
    out3(F, r.force); out3(HI, r.history); out(SH, select(r.shortened, splat<P>(1.0), P{}));
    if constexpr (Energy) { out(EN, r.energy); out3(FD, r.damping_force); out(SL, r.slip_loss); }
    if constexpr (Rows) { out(FN, r.f_normal); out3(NN, g.n); out3(VT, g.v_t); if constexpr (Energy) out(SP, r.slip_power); }
    out(OV, g.overlap);
    if constexpr (Rot) {
      out3(TI, r.torque_i);
      if constexpr (Energy) out3(TDI, r.damping_torque_i);
      if constexpr (!Wall) { out3(TJ, r.torque_j); if constexpr (Energy) out3(TDJ, r.damping_torque_j); }
    }
  }
}

template <class Law, bool Rot, PackType P, bool Wall, bool Energy>
ARKDEM_INLINE void evaluate_columns(const PairParams& pp, const Columns& col, Results& res, int count, double h,
                                    bool rows) {
  if (rows) evaluate_columns_as<Law, Rot, P, Wall, Energy, true>(pp, col, res, count, h);
  else evaluate_columns_as<Law, Rot, P, Wall, Energy, false>(pp, col, res, count, h);
}

// The build's own width (SSE2 pairs on a portable build), and four lanes in an AVX2 function that a portable build
// calls when the processor has AVX2 (the same results: lanes compute what the scalar code computes).
template <class Law, bool Rot, bool Wall, bool Energy>
void columns_native(const PairParams& pp, const Columns& col, Results& res, int count, double h, bool rows) {
  evaluate_columns<Law, Rot, NativePack, Wall, Energy>(pp, col, res, count, h, rows);
}
// `flatten` inlines every call into it, so that no pack crosses a call between this AVX2 function and the
// default-target code of the law templates: a 32-byte vector argument is passed differently with and without AVX
// (an -O2 sanitizer build, which left pair_geometry and tangential_force out of line, computed garbage).
template <class Law, bool Rot, bool Wall, bool Energy>
[[gnu::target("avx2"), gnu::flatten]] void columns_avx2(const PairParams& pp, const Columns& col, Results& res,
                                                         int count, double h, bool rows) {
  evaluate_columns<Law, Rot, Pack4, Wall, Energy>(pp, col, res, count, h, rows);
}
// Eight lanes in one AVX-512 register (and 32 registers instead of 16: the 4-lane kernel spills). With DQ and VL: a
// comparison's mask register becomes a vector of lanes (vpmovm2q) in one instruction; with AVX-512F alone GCC
// compared lane by lane in scalar code.
template <class Law, bool Rot, bool Wall, bool Energy>
[[gnu::target("avx512f,avx512dq,avx512vl"), gnu::flatten]] void columns_avx512(const PairParams& pp, const Columns& col, Results& res,
                                                             int count, double h, bool rows) {
  evaluate_columns<Law, Rot, Pack8, Wall, Energy>(pp, col, res, count, h, rows);
}
// Whether this build can dispatch to the 4-lane AVX2 or 8-lane AVX-512 kernel on this processor: only where it is
// wider than the build's own width, and not without optimisation (no inlining at -O0, so `flatten` could not keep
// the packs inside the target functions).
// Whether AVX2 code may run here (the same -O0 restriction): also the block finiteness check's.
bool avx2_dispatch() {
#if defined(__OPTIMIZE__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return avx2;
#else
  return false;
#endif
}
bool can_dispatch(int lanes) {
#if defined(__OPTIMIZE__)
  const bool avx2 = avx2_dispatch();
  static const bool avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                             __builtin_cpu_supports("avx512vl");
  return lanes > lanes_of<NativePack> && (lanes == 4 ? avx2 : lanes == 8 && avx512);
#else
  (void)lanes;
  return false;
#endif
}
// The kernel width under a lane limit (0: none): the widest this build runs here within it, at least its own.
int lanes_within(int limit) {
  int lanes = lanes_of<NativePack>;
  for (int w : {4, 8})
    if (can_dispatch(w) && (limit <= 0 || w <= limit)) lanes = w;
  return lanes;
}
template <class Law, bool Rot, bool Wall, bool Energy>
auto columns_with(int lanes) {
  if (lanes == lanes_of<NativePack>) return &columns_native<Law, Rot, Wall, Energy>;
  return lanes == 8 ? &columns_avx512<Law, Rot, Wall, Energy> : &columns_avx2<Law, Rot, Wall, Energy>;
}
template <class Law, bool Rot, bool Wall = false>
auto columns_for(int lanes, bool energy) {
  return energy ? columns_with<Law, Rot, Wall, true>(lanes) : columns_with<Law, Rot, Wall, false>(lanes);
}

// What the columns of a chunk of contacts are gathered from.
struct GatherSource {
  const std::uint32_t* first;
  const std::uint32_t* second;
  const PositionRadius* records;  // the sweep's positions and radii (neighbor/compact.hpp)
  const Vec3* v;
  const Vec3* w;                  // null without rotation
  const Vec3* history;            // the committed tangential histories, per candidate
  const double* mass;
  PeriodicBox box;
};
// The contacts' particles j are read first here in a step (their records in the compaction), from up to a cell layer
// beyond the block, and each history of the step once: beyond the caches (N = 1e5) these loads waited on memory, the
// gather's time per contact 3.5 times the 1e4 bed's. Requesting them kGatherAhead contacts early: dense 1e5 bed, 300
// steps on one thread, 5.2 -> 4.5 s (median of 5, alternated; distances 16, 32, 64 within noise of each other, 8
// contacts within the chunk only 10 % less); no change at 1e4.
constexpr int kGatherAhead = 32;
inline void prefetch_contact(const GatherSource& g, std::uint32_t p) {
  const std::uint32_t j = g.second[p];
  __builtin_prefetch(&g.v[j]);
  if (g.w) __builtin_prefetch(&g.w[j]);
  if (g.history) __builtin_prefetch(&g.history[p]);
}
// The columns of contacts ct[0 .. m), padded to mp (a multiple of 8) with copies of the last one, eight contacts at a
// time: each particle's position and radius one record, its velocities and the history one 3-vector each, transposed
// into lanes (simd/lanes8.hpp) and stored a column row at a time. The same numbers as the sweep's plain gather (the
// separation with the same subtraction and minimum image; a touching contact's particles are active, so their
// records hold their radii). Contacts ct[m .. ahead) follow (the block's next chunks): prefetched.
template <bool Rot>
[[gnu::target("avx512f,avx512dq,avx512vl"), gnu::flatten]] void gather_avx512(Columns& col, int m, int mp,
                                                                            const std::uint32_t* ct,
                                                                            const GatherSource& g, int ahead) {
  for (int c = 0; c < mp; c += 8) {
    alignas(32) std::uint32_t p[8], i[8], j[8];
    for (int l = 0; l < 8; ++l) {
      p[l] = ct[std::min(c + l, m - 1)];
      i[l] = g.first[p[l]];
      j[l] = g.second[p[l]];
    }
    for (int l = 0; l < 8; ++l) prefetch_contact(g, ct[std::min(c + kGatherAhead + l, ahead - 1)]);
    const lanes8::Lanes a = lanes8::records(g.records, i), b = lanes8::records(g.records, j);
    const lanes8::Lanes d = lanes8::separation(a, b, g.box);
    lanes8::store3(&col[DX][c], &col[DX + 1][c], &col[DX + 2][c], d);
    _mm512_store_pd(&col[RI][c], a.r); _mm512_store_pd(&col[RJ][c], b.r);
    const __m256i ii = _mm256_load_si256(reinterpret_cast<const __m256i*>(i));
    const __m256i jj = _mm256_load_si256(reinterpret_cast<const __m256i*>(j));
    _mm512_store_pd(&col[MI][c], _mm512_mask_i32gather_pd(_mm512_setzero_pd(), 0xFF, ii, g.mass, 8));
    _mm512_store_pd(&col[MJ][c], _mm512_mask_i32gather_pd(_mm512_setzero_pd(), 0xFF, jj, g.mass, 8));
#define ARKDEM_PUT3(k, q) lanes8::store3(&col[k][c], &col[(k) + 1][c], &col[(k) + 2][c], q)
    ARKDEM_PUT3(VI, lanes8::vectors(g.v, i));
    ARKDEM_PUT3(VJ, lanes8::vectors(g.v, j));
    if constexpr (Rot) { ARKDEM_PUT3(WI, lanes8::vectors(g.w, i)); ARKDEM_PUT3(WJ, lanes8::vectors(g.w, j)); }
    ARKDEM_PUT3(XI, lanes8::vectors(g.history, p));
#undef ARKDEM_PUT3
  }
}

// The wall contacts' columns (the kernel's Wall = true layout: DX the wall's normal, RI the centre's distance from
// the plane, RJ the radius, MI the mass, VI, WI, XI), eight contacts wc[0 .. m) at a time, padded to mp with copies of
// the last one: the particle's record and the wall's two records (point, normal) transposed into lanes, the distance
// with the plain gather's operations in its order ((dx nx + dy ny) + dz nz, no fused multiply-adds), so the same
// numbers as the plain gather (a touching wall contact's particle is active: its record holds its radius).
template <bool Rot>
[[gnu::target("avx512f,avx512dq,avx512vl"), gnu::flatten]] void gather_walls_avx512(
    Columns& col, int m, int mp, const std::uint32_t* wc, const std::uint32_t* particle, const std::uint32_t* wall,
    const PositionRadius* records, const PositionRadius* wall_records, const double* mass, const Vec3* v,
    const Vec3* w, const Vec3* history) {
  for (int c = 0; c < mp; c += 8) {
    alignas(32) std::uint32_t q[8], i[8], pk[8], nk[8];
    for (int l = 0; l < 8; ++l) {
      q[l] = wc[std::min(c + l, m - 1)];
      i[l] = particle[q[l]];
      pk[l] = 2 * wall[q[l]];
      nk[l] = pk[l] + 1;
    }
    const lanes8::Lanes a = lanes8::records(records, i);
    const lanes8::Lanes p = lanes8::records(wall_records, pk), n = lanes8::records(wall_records, nk);
    lanes8::store3(&col[DX][c], &col[DX + 1][c], &col[DX + 2][c], n);
    const __m512d dist = lanes8::plane_distance(a, p, n);
    _mm512_store_pd(&col[RI][c], dist);
    _mm512_store_pd(&col[RJ][c], a.r);
    const __m256i ii = _mm256_load_si256(reinterpret_cast<const __m256i*>(i));
    _mm512_store_pd(&col[MI][c], _mm512_mask_i32gather_pd(_mm512_setzero_pd(), 0xFF, ii, mass, 8));
    lanes8::store3(&col[VI][c], &col[VI + 1][c], &col[VI + 2][c], lanes8::vectors(v, i));
    if constexpr (Rot) lanes8::store3(&col[WI][c], &col[WI + 1][c], &col[WI + 2][c], lanes8::vectors(w, i));
    lanes8::store3(&col[XI][c], &col[XI + 1][c], &col[XI + 2][c], lanes8::vectors(history, q));
  }
}

// What contact c of the result columns pushes on particle i and on particle j (Energy = false: no damping parts,
// their rows were not written).
template <bool Rot, bool Energy = true>
inline Push push_on_i(const Results& res, int c) {
  auto R3 = [&res, c](int k) { return Vec3{res[k][c], res[k + 1][c], res[k + 2][c]}; };
  const Vec3 fd = Energy ? R3(FD) : Vec3{};
  if constexpr (Rot) return {R3(F), fd, R3(TI), Energy ? R3(TDI) : Vec3{}};
  else return {R3(F), fd, {}, {}};
}
template <bool Rot, bool Energy = true>
inline Push push_on_j(const Results& res, int c) {
  auto R3 = [&res, c](int k) { return Vec3{res[k][c], res[k + 1][c], res[k + 2][c]}; };
  const Vec3 fd = Energy ? -R3(FD) : Vec3{};
  if constexpr (Rot) return {-R3(F), fd, R3(TJ), Energy ? R3(TDJ) : Vec3{}};
  else return {-R3(F), fd, {}, {}};
}
// The same from one contact's result (the reference loop, walls).
inline Push push_on_i(const ContactResult& r) { return {r.force, r.damping_force, r.torque_i, r.damping_torque_i}; }
inline Push push_on_j(const ContactResult& r) { return {-r.force, -r.damping_force, r.torque_j, r.damping_torque_j}; }
// A push in the packed layout of push_stride() at q: written (Add = false: a queued push) or added (a block sum,
// component by component as Push's own additions); what the layout leaves out is not read. And a 3-vector of it.
template <bool Add>
inline void to_packed(double* q, const Push& c, bool rot, bool energy) {
  auto put = [q](std::size_t at, const Vec3& a) {
    if constexpr (Add) { q[at] += a.x; q[at + 1] += a.y; q[at + 2] += a.z; }
    else { q[at] = a.x; q[at + 1] = a.y; q[at + 2] = a.z; }
  };
  put(0, c.f);
  if (energy) put(3, c.fd);
  if (rot) { put(push_torque_at(energy), c.t); if (energy) put(9, c.td); }
}
inline Vec3 packed_at(const double* q, std::size_t off) { return {q[off], q[off + 1], q[off + 2]}; }
// Where the pushes of a chunk of contacts go: particle i's to its block sum; particle j's to its block sum, or to the
// block's queue where j is in a later block.
struct PushTargets {
  const std::uint32_t* contacts;  // the chunk's candidate indices
  const std::uint32_t* first;
  const std::uint32_t* second;
  double* sums;                   // the block's sums, packed: particle k's at push_stride() (k - k0)
  std::uint32_t k0, k1;
  double* queue;                  // room for every contact of the chunk beyond `queued` (push_stride() each)
  std::uint32_t* queue_to;
  Vec3* history;                  // the new tangential histories, per candidate
  std::uint32_t candidates_end;   // the block's last candidate + 1; 0 where the compaction zeroed no histories (none
                                  // kept, or the histories updated in place: the next slot may hold a committed one)
};
// Contacts [c0, m) of the result columns, in contact order; returns the queue's new length.
template <bool Rot, bool Energy>
std::size_t push_plain(const Results& res, int c0, int m, const PushTargets& t, std::size_t queued) {
  constexpr std::size_t S = push_stride(Rot, Energy);
  for (int c = c0; c < m; ++c) {
    const std::uint32_t p = t.contacts[c];
    t.history[p] = {res[HI][c], res[HI + 1][c], res[HI + 2][c]};
    to_packed<true>(t.sums + S * (t.first[p] - t.k0), push_on_i<Rot, Energy>(res, c), Rot, Energy);
    const std::uint32_t j = t.second[p];
    if (j < t.k1) to_packed<true>(t.sums + S * (j - t.k0), push_on_j<Rot, Energy>(res, c), Rot, Energy);
    else {
      to_packed<false>(t.queue + S * queued, push_on_j<Rot, Energy>(res, c), Rot, Energy);
      t.queue_to[queued++] = j;
    }
  }
  return queued;
}
// The same, four contacts at a time in AVX2: the result rows of four contacts transposed into one packed push per
// contact (push_stride(): with the energy balance three 4-lane registers f fd.x | fd.y fd.z t.x t.y | t.z td,
// without it f 0 | t 0, two), each added to its sum with one vector addition a register instead of three scalar
// ones. A sum is 32-byte aligned, so no register crosses a cache line (an 8-lane version over 96-byte sums was no
// faster than the scalar loop, its time on the loads of the sums: probably a load from a just-made line-crossing
// store, the next contact of the same particle, is not forwarded). Every number is added as in push_plain (the
// same IEEE additions, element by element, in contact order; negation is exact), so the sums are bitwise its sums;
// the padding lanes add zeros and are never read.
ARKDEM_INLINE Pack4 load4(const double* p) { Pack4 a; std::memcpy(&a, p, sizeof a); return a; }
ARKDEM_INLINE void store4(double* p, const Pack4& a) { std::memcpy(p, &a, sizeof a); }
// rows r[0..3] of four columns each -> r[l] = column l
ARKDEM_INLINE void transpose4x4(Pack4 (&r)[4]) {
  const Pack4 t0 = __builtin_shufflevector(r[0], r[1], 0, 4, 2, 6), t1 = __builtin_shufflevector(r[0], r[1], 1, 5, 3, 7);
  const Pack4 t2 = __builtin_shufflevector(r[2], r[3], 0, 4, 2, 6), t3 = __builtin_shufflevector(r[2], r[3], 1, 5, 3, 7);
  r[0] = __builtin_shufflevector(t0, t2, 0, 1, 4, 5); r[2] = __builtin_shufflevector(t0, t2, 2, 3, 6, 7);
  r[1] = __builtin_shufflevector(t1, t3, 0, 1, 4, 5); r[3] = __builtin_shufflevector(t1, t3, 2, 3, 6, 7);
}
template <bool Rot, bool Energy>
ARKDEM_INLINE std::size_t push_rows(const Results& res, int m, const PushTargets& t, std::size_t queued) {
  const std::uint32_t* __restrict ct = t.contacts;
  const std::uint32_t* __restrict first = t.first;
  const std::uint32_t* __restrict second = t.second;
  double* __restrict sums = t.sums;
  double* __restrict queue = t.queue;
  std::uint32_t* __restrict queue_to = t.queue_to;
  double* __restrict history = reinterpret_cast<double*>(t.history);
  const std::uint32_t k0 = t.k0, k1 = t.k1, p_end = t.candidates_end;
  constexpr std::size_t S = push_stride(Rot, Energy);
  int c = 0;
  for (; c + 4 <= m; c += 4) {
    auto row = [&res, c](int k) { return load4(&res[k][c]); };
    const Pack4 zero{};
    // The packed push's registers (push_stride()): with the balance f fd.x | fd.y fd.z t.x t.y | t.z td, on j -f -fd
    // t_j td_j; without it f 0 | t 0 (the transposes' fourth rows zeros).
    Pack4 i0[4] = {row(F), row(F + 1), row(F + 2), Energy ? row(FD) : zero};
    Pack4 i1[4] = {}, j1[4] = {}, i2[4] = {}, j2[4] = {};
    if constexpr (Energy) {
      i1[0] = row(FD + 1); i1[1] = row(FD + 2); i1[2] = Rot ? row(TI) : zero; i1[3] = Rot ? row(TI + 1) : zero;
      j1[0] = -i1[0]; j1[1] = -i1[1]; j1[2] = Rot ? row(TJ) : zero; j1[3] = Rot ? row(TJ + 1) : zero;
      transpose4x4(i1); transpose4x4(j1);
      if constexpr (Rot) {
        i2[0] = row(TI + 2); i2[1] = row(TDI); i2[2] = row(TDI + 1); i2[3] = row(TDI + 2);
        j2[0] = row(TJ + 2); j2[1] = row(TDJ); j2[2] = row(TDJ + 1); j2[3] = row(TDJ + 2);
        transpose4x4(i2); transpose4x4(j2);
      }
    } else if constexpr (Rot) {
      i1[0] = row(TI); i1[1] = row(TI + 1); i1[2] = row(TI + 2); i1[3] = zero;
      j1[0] = row(TJ); j1[1] = row(TJ + 1); j1[2] = row(TJ + 2); j1[3] = zero;
      transpose4x4(i1); transpose4x4(j1);
    }
    Pack4 hist[4] = {row(HI), row(HI + 1), row(HI + 2), zero};
    transpose4x4(i0); transpose4x4(hist);
    constexpr bool second_row = Energy || Rot, third_row = Energy && Rot;
#pragma GCC unroll 4
    for (int l = 0; l < 4; ++l) {
      const std::uint32_t p = ct[c + l];
      // The history: four numbers stored, the fourth (a zero) on the next candidate's first, which is zero already
      // (it does not touch: the compaction zeroed it) or is written later (a later contact); not past the block's
      // candidates (the next one may be another thread's).
      if (p + 1 < p_end) store4(history + 3 * static_cast<std::size_t>(p), hist[l]);
      else for (int k = 0; k < 3; ++k) history[3 * static_cast<std::size_t>(p) + k] = hist[l][k];
      double* si = sums + S * (first[p] - k0);
      store4(si, load4(si) + i0[l]);
      if constexpr (second_row) store4(si + 4, load4(si + 4) + i1[l]);
      if constexpr (third_row) store4(si + 8, load4(si + 8) + i2[l]);
      const std::uint32_t j = second[p];
      if (j < k1) {
        double* sj = sums + S * (j - k0);
        store4(sj, load4(sj) - i0[l]);  // x + (-y) and x - y are the same IEEE result
        if constexpr (second_row) store4(sj + 4, load4(sj + 4) + j1[l]);
        if constexpr (third_row) store4(sj + 8, load4(sj + 8) + j2[l]);
      } else {
        double* q = queue + S * queued;
        store4(q, -i0[l]);
        if constexpr (second_row) store4(q + 4, j1[l]);
        if constexpr (third_row) store4(q + 8, j2[l]);
        queue_to[queued++] = j;
      }
    }
  }
  return push_plain<Rot, Energy>(res, c, m, t, queued);
}
template <bool Rot, bool Energy>
[[gnu::target("avx2"), gnu::flatten]] std::size_t push_avx2(const Results& res, int m, const PushTargets& t,
                                                          std::size_t queued) {
  return push_rows<Rot, Energy>(res, m, t, queued);
}
// The same 4-lane code with AVX-512VL's 32 vector registers (the AVX2 copy spills to the stack: its 16 hold fewer
// than the transposed rows of four contacts), where the 8-lane kernel runs; the same operations, so the same sums.
template <bool Rot, bool Energy>
[[gnu::target("avx512f,avx512dq,avx512vl"), gnu::flatten]] std::size_t push_avx512vl(const Results& res, int m,
                                                                                    const PushTargets& t,
                                                                                    std::size_t queued) {
  return push_rows<Rot, Energy>(res, m, t, queued);
}
// The pushes' loop for a kernel width: the AVX2 one wherever the kernel runs a dispatched width (4 or 8 lanes;
// with 8, its AVX-512VL copy), else the plain one.
template <bool Rot, bool Energy>
std::size_t push_all(const Results& res, int m, const PushTargets& t, std::size_t queued) {
  return push_plain<Rot, Energy>(res, 0, m, t, queued);
}
template <bool Rot, bool Energy>
auto pushes_with(int lanes) {
  if (lanes == 8 && can_dispatch(8)) return &push_avx512vl<Rot, Energy>;
  return lanes >= 4 && can_dispatch(lanes) ? &push_avx2<Rot, Energy> : &push_all<Rot, Energy>;
}
template <bool Rot>
auto pushes_for(int lanes, bool energy) { return energy ? pushes_with<Rot, true>(lanes) : pushes_with<Rot, false>(lanes); }

// The sweep's passes over a block's particles in AVX2 (the same numbers as their plain loops: copies, and the
// field's force m g with the same multiplications): a packed sum is one to three aligned 4-lane rows (push_stride():
// f.x f.y f.z fd.x | fd.y fd.z t.x t.y | t.z td.x td.y td.z with the energy balance, f.x f.y f.z 0 | t.x t.y t.z 0
// without), a 3-vector of a particle is stored as four numbers whose last one is the next particle's first,
// written again by its own store (the block's last particle: three numbers, since the next one is another
// block's). Per particle 3 stores where the plain loops made 7 (the start) and 8 (the flush): on the 1e4 lattice
// these two passes and the records' fill were 17 % of a one-thread run; the start and the fill got faster (1e4
// lattice 0.837 -> 0.785 s), the flush did not (its stores miss the caches: the force arrays of 1e4 particles do
// not stay in L2 from one step to the next).
// The sums at the start: m g on each active particle, zero elsewhere (`stride` doubles a particle).
// (The stride a constant: with a run-time one GCC made the zeros' stores a memset call a particle, and the
// two-thread 1e4 lattice 4 % slower.)
template <std::size_t S>
[[gnu::target("avx2")]] void start_sums_avx2(double* sums, const double* mass, const std::uint8_t* act, const Vec3& g,
                                            std::size_t m) {
  const Pack4 g4{g.x, g.y, g.z, 0.0}, zero{};
  double* __restrict s = sums;
  for (std::size_t k = 0; k < m; ++k) {
    const Pack4 a = act[k] ? splat<Pack4>(mass[k]) * g4 : zero;  // (m 0 = +0 for the positive finite mass)
    store4(s + S * k, a);
    if constexpr (S >= 8) store4(s + S * k + 4, zero);
    if constexpr (S >= 12) store4(s + S * k + 8, zero);
  }
}
void start_sums_avx2(double* sums, std::size_t stride, const double* mass, const std::uint8_t* act, const Vec3& g,
                     std::size_t m) {
  if (stride == 4) start_sums_avx2<4>(sums, mass, act, g, m);
  else if (stride == 8) start_sums_avx2<8>(sums, mass, act, g, m);
  else start_sums_avx2<12>(sums, mass, act, g, m);
}
// Packed sum s's parts into the force arrays at k (t, td null without rotation; fd, td null without the energy
// balance), one particle at a time.
inline void flush_one(const double* s, bool energy, std::size_t k, Vec3* f, Vec3* fd, Vec3* t, Vec3* td) {
  f[k] = packed_at(s, 0);
  if (fd) fd[k] = packed_at(s, 3);
  if (t) { t[k] = packed_at(s, push_torque_at(energy)); if (td) td[k] = packed_at(s, 9); }
}
// The sums of m particles into the force arrays (as flush_one).
[[gnu::target("avx2")]] void flush_sums_avx2(const double* sums, bool energy, bool rot, std::size_t m, Vec3* f,
                                            Vec3* fd, Vec3* t, Vec3* td) {
  if (m == 0) return;
  const std::size_t S = push_stride(rot, energy);
  const double* __restrict s = sums;
  double* __restrict pf = &f[0].x; double* __restrict pfd = fd ? &fd[0].x : nullptr;
  double* __restrict pt = t ? &t[0].x : nullptr; double* __restrict ptd = td ? &td[0].x : nullptr;
  for (std::size_t k = 0; k + 1 < m; ++k) {
    const Pack4 a = load4(s + S * k);
    store4(pf + 3 * k, a);
    if (energy) {
      const Pack4 b = load4(s + S * k + 4);
      if (pfd) store4(pfd + 3 * k, __builtin_shufflevector(a, b, 3, 4, 5, 6));
      if (pt) {
        const Pack4 c = load4(s + S * k + 8);
        store4(pt + 3 * k, __builtin_shufflevector(b, c, 2, 3, 4, 5));
        if (ptd) store4(ptd + 3 * k, __builtin_shufflevector(c, c, 1, 2, 3, 3));
      }
    } else if (pt) {
      store4(pt + 3 * k, load4(s + S * k + 4));
    }
  }
  flush_one(s + S * (m - 1), energy, m - 1, f, fd, t, td);
}
// The position records of particles [k0, k1): x and the radius, NaN for an inactive particle.
[[gnu::target("avx2")]] void fill_records_avx2(PositionRadius* xr, const Vec3* x, const double* rad,
                                              const std::uint8_t* act, std::size_t k0, std::size_t k1) {
  if (k0 >= k1) return;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double* __restrict out = &xr[0].x;
  const double* __restrict px = &x[0].x;
  for (std::size_t k = k0; k + 1 < k1; ++k) {
    const Pack4 p = load4(px + 3 * k), r = splat<Pack4>(act[k] ? rad[k] : nan);
    store4(out + 4 * k, __builtin_shufflevector(p, r, 0, 1, 2, 7));
  }
  const std::size_t k = k1 - 1;
  xr[k] = {x[k].x, x[k].y, x[k].z, act[k] ? rad[k] : nan};
}

inline bool finite3(const Vec3& a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

// Whether the first n doubles of each of the arrays a[0 .. na) are all finite, eight at a time in AVX2: u - u is +0
// for a finite u and NaN otherwise, and a sum of +0s stays +0 while a NaN stays NaN (no fast-math: the subtraction
// is not folded). A block's check runs this and looks for the offending particle only where it fails: the loop per
// particle (its own test, the reference) was 7.5 % of the 1e4 lattice's run on one thread.
[[gnu::target("avx2")]] bool finite_avx2(const double* const* a, int na, std::size_t n) {
  __m256d acc0 = _mm256_setzero_pd(), acc1 = _mm256_setzero_pd();
  double tail = 0;
  for (int k = 0; k < na; ++k) {
    const double* p = a[k];
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8) {
      const __m256d u = _mm256_loadu_pd(p + i), w = _mm256_loadu_pd(p + i + 4);
      acc0 = _mm256_add_pd(acc0, _mm256_sub_pd(u, u));
      acc1 = _mm256_add_pd(acc1, _mm256_sub_pd(w, w));
    }
    for (; i < n; ++i) tail += p[i] - p[i];
  }
  alignas(32) double lanes[4];
  _mm256_store_pd(lanes, _mm256_add_pd(acc0, acc1));
  return ((lanes[0] + lanes[1]) + (lanes[2] + lanes[3])) + tail == 0;
}
}  // namespace

// How much less work the busiest thread of a new split must have for thread_blocks() to leave the previous one.
constexpr double kSplitKeep = 0.05;

// Contiguous block ranges for `nt` threads with about equal work each. A block's cost is its sweep's measured time
// (smoothed over sweeps); before its first sweep, an estimate in nanoseconds on this processor (one thread, 1e4
// lattice and bed): 3 per candidate pair (the compaction), 30 per touching contact, 8 per particle. In a settling
// bed the contacts gather in the bottom blocks, and equal block counts left one thread most of the work; the estimate
// alone, tried first, erred the other way (at the end of the 1e4 lattice run the thread with the gas blocks swept a
// third longer than the one with the bed). Which thread sweeps a block changes nothing in the results (the blocks
// and their order of sums are fixed), only the time.
const std::vector<std::size_t>& DemSystem::thread_blocks(int nt) {
  const std::size_t n = state_.size();
  const std::size_t nb = (n + block_ - 1) / block_;
  const std::size_t threads = static_cast<std::size_t>(std::max(1, nt));
  if (split_override_.size() == threads + 1 && split_override_.front() == 0 && split_override_.back() == nb &&
      std::is_sorted(split_override_.begin(), split_override_.end())) {
    thread_split_ = split_override_;
    return thread_split_;
  }
  previous_split_.swap(thread_split_);
  thread_split_.assign(threads + 1, nb);
  thread_split_[0] = 0;
  double total = 0;
  block_cost_.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const std::size_t k0 = b * block_, k1 = std::min(n, k0 + block_);
    block_cost_[b] = blocks_[b].seconds > 0
                         ? 1e9 * blocks_[b].seconds
                         : 3.0 * (first_offsets_[k1] - first_offsets_[k0]) +
                               30.0 * static_cast<double>(blocks_[b].touching) + 8.0 * static_cast<double>(k1 - k0);
    total += block_cost_[b];
  }
  double prefix = 0;
  std::size_t t = 1;
  for (std::size_t b = 0; b < nb && t < threads; ++b) {
    // block b goes to the thread whose share its middle falls in
    while (t < threads && prefix + 0.5 * block_cost_[b] >= total * static_cast<double>(t) / static_cast<double>(threads))
      thread_split_[t++] = b;
    prefix += block_cost_[b];
  }
  // The previous split stays unless the new one is clearly better (its busiest thread kSplitKeep less work): the
  // blocks near the middle of the work moved between the threads every few sweeps as their measured costs
  // wavered, and a block that moves is read from the other core's cache.
  if (previous_split_.size() == thread_split_.size() && previous_split_.back() == nb && previous_split_ != thread_split_) {
    auto busiest = [this](const std::vector<std::size_t>& split) {
      double most = 0;
      for (std::size_t u = 0; u + 1 < split.size(); ++u) {
        double share = 0;
        for (std::size_t b = split[u]; b < split[u + 1]; ++b) share += block_cost_[b];
        most = std::max(most, share);
      }
      return most;
    };
    if (busiest(previous_split_) <= (1 + kSplitKeep) * busiest(thread_split_)) thread_split_ = previous_split_;
  }
  return thread_split_;
}

// A waiting thread's pause between looks at shared state.
inline void spin_pause() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// One sweep over the blocks of block_ particles (sweep_block_size). Each block (1) compacts its candidate pairs
// (those whose first particle it owns) to the ones that touch, (2) evaluates those contacts (in packs through the
// vector kernel, or one by one) and its particles' walls, adding to its own particles directly and queueing pushes
// to particles of later blocks; once every block reaching it is done, (3) the pushes queued for it are applied in
// block order and (4) its per-block totals, `after` pass and finiteness check run. Blocks are fixed (not per
// thread) and every particle's sum is formed in the same order for any number of threads, so trajectories are
// bitwise identical at 1 and 2 threads.
template <class Law, bool Rot>
void DemSystem::sweep(const StateView& s, double h) {
  const std::size_t n = state_.size();
  const std::size_t nb = (n + block_ - 1) / block_;
  const Vec3* x = s.x; const Vec3* v = s.v; const Vec3* w = s.w; const std::uint8_t* act = state_.active.data();
  const double* rad = props_.radius.data(); const double* mass = props_.mass.data();
  const int* mat = props_.material.data();
  const std::uint32_t* first = pairs_.first.data(); const std::uint32_t* second = pairs_.second.data();
  const std::uint8_t* bonded = has_bonds() ? pair_bonded_.data() : nullptr;
  const Vec3 gravity = scene_.simulator.external_acceleration;
  const bool periodic = box_.any();
  const int fixed_pair = table_.n_materials == 1 ? table_.lookup(0, 0) : -1;  // one material: one parameter set
  const bool want_forces = need_contact_forces_;
  const bool hist_rate = history_ && need_rate_;  // the history's rate is ARKODE's (y' of the history slots)
  // The committed histories updated in place (compute_forces' history_in_place; only for the system's own state)
  const bool in_place = history_ && history_in_place_ && !hist_rate && s.pair_hist == pair_hist_.data() &&
                        s.wall_hist == wall_hist_.data();
  Vec3* const pair_hist_out = in_place ? pair_hist_.data() : out_.pair_history.data();
  Vec3* const wall_hist_out = in_place ? wall_hist_.data() : out_.wall_history.data();
  committed_in_place_ = in_place;
  // the vector kernel's per-contact rows for the outputs (evaluate_columns' `rows`), and its slip power's: ARKODE's
  // dissipation rate reads that, and it is 0 without a tangential history
  const bool rows = hist_rate || want_forces;
  // the vector kernel needs one parameter set and one normal law; the scalar loop is its reference
  const bool vector = uses_vector_kernel();
  // the walls' one parameter set where the vector kernel runs and every wall has the same (-1: the plain loop)
  int wall_params = -1;
  if constexpr (!std::is_same_v<Law, MixedNormal>) if (vector && !scene_.walls.empty()) {
    wall_params = table_.lookup(0, scene_.walls[0].material);
    for (const PlaneWall& wall : scene_.walls)
      if (table_.lookup(0, wall.material) != wall_params) wall_params = -1;
  }
  ForceOutput& o = out_;
  const bool rate = need_rate_;
  // Without the energy balance the vector paths skip the damping forces' and energies' rows, and no damping force
  // or torque is stored (energies() reports NaN for what they would book; the plain paths compute them, unused).
  const bool energy = scene_.simulator.energy_balance;
  const std::size_t stride = push_stride(Rot, energy);  // doubles per block sum and per queued push
  // (3) + (4) for block b, once every block that pushes into it (or reads its particles: the same blocks) is done.
  // `damping`: where the block's damping forces and torques are (null: the force arrays; else [0, block_) and
  // [block_, 2 block_) of a thread's buffer).
  auto finalize = [&](std::size_t b, Vec3* damping) {
    const std::size_t k0 = b * block_, k1 = std::min(n, k0 + block_);
    BlockWork& bw = blocks_[b];
    Vec3* const fd = !energy ? nullptr : damping ? damping : &o.damping_force[k0];
    Vec3* const td = !energy ? nullptr : damping ? damping + block_ : Rot ? &o.damping_torque[k0] : nullptr;
    // (3) The pushes queued for this block's particles, in block order.
    for (std::size_t src = bw.first_source; src < b; ++src) {
      const BlockWork& from = blocks_[src];
      const std::uint32_t* to = from.push_to.data();
      const double* q = from.push.empty() ? nullptr : from.push.data()->d;
      for (std::size_t e = 0, ne = from.queued; e < ne; ++e, q += stride) {
        if (to[e] < k0 || to[e] >= k1) continue;
        const std::size_t k = to[e];
        o.force[k] += packed_at(q, 0);
        if (fd) fd[k - k0] += packed_at(q, 3);
        if constexpr (Rot) { o.torque[k] += packed_at(q, push_torque_at(energy)); if (td) td[k - k0] += packed_at(q, 9); }
      }
    }
    // (4) For the RK path only the dissipation rate of the viscous and rolling forces; `after`; the finiteness
    // check (state and forces: a huge finite velocity can overflow a position).
    double pw = bw.slip_power;
    if (rate && fd)
      for (std::size_t k = k0; k < k1; ++k) {
        pw -= dot(fd[k - k0], v[k]);
        if constexpr (Rot) pw -= dot(td[k - k0], w[k]);
      }
    bw.power = rate ? pw : 0.0;
    const BlockForces forces{&o.force[k0], Rot ? &o.torque[k0] : nullptr, fd, td};
    const BlockPassResult pass = after_ ? (*after_)(k0, k1, forces) : BlockPassResult{};
    bw.after = pass.value;
    // The check runs after the pass, on what it wrote (a non-finite value in a particle's state or forces gives a
    // non-finite new state: v + c F/m, w + c M/I, x + h v), and not at all where the pass vouches for its results.
    std::int64_t bad = -1;
    // the whole block at once where the processor can (finite_avx2; an inactive particle's values count too), the
    // particles one by one only where that fails or cannot run, or where the pass found a non-finite value
    const double* arrays[5] = {&x[k0].x, &v[k0].x, &o.force[k0].x, nullptr, nullptr};
    if constexpr (Rot) { arrays[3] = &w[k0].x; arrays[4] = &o.torque[k0].x; }
    if (pass.checked ? !pass.finite : !avx2_dispatch() || !finite_avx2(arrays, Rot ? 5 : 3, 3 * (k1 - k0)))
      for (std::size_t k = k0; k < k1; ++k) {
        // 0 * a is 0 for a finite a and NaN otherwise: one test for all components, without a branch per value
        double z = 0;
        for (int c = 0; c < 3; ++c) z += 0.0 * x[k][c] + 0.0 * v[k][c] + 0.0 * o.force[k][c];
        if constexpr (Rot) for (int c = 0; c < 3; ++c) z += 0.0 * w[k][c] + 0.0 * o.torque[k][c];
        if (!(z == 0) && act[k]) { bad = static_cast<std::int64_t>(k); break; }
      }
    bw.nonfinite = bad;
  };
  const bool fast_compaction = !reference_kernel_;  // the reference kernel takes the plain compaction loop
  const bool avx2 = avx2_dispatch() && !reference_kernel_;  // the per-particle passes' AVX2 loops (the plain ones: reference)
  position_radius_.resize(n);
  const CompactInput compact_in{first, second, x, rad, act, position_radius_.data(), bonded, box_};
  if (thread_contacts_.size() < static_cast<std::size_t>(omp_get_max_threads()))
    thread_contacts_.resize(static_cast<std::size_t>(omp_get_max_threads()));
  if (thread_sums_.size() < thread_contacts_.size()) thread_sums_.resize(thread_contacts_.size());
  if (thread_pending_.size() < thread_contacts_.size()) thread_pending_.resize(thread_contacts_.size());
  if (thread_walls_.size() < thread_contacts_.size()) thread_walls_.resize(thread_contacts_.size());
  if (thread_damping_.size() < thread_contacts_.size()) thread_damping_.resize(thread_contacts_.size());
  // One block (a small system): one thread, without the team's bookkeeping (its barriers cost a small system's
  // runs on two threads 5 %).
  const int team = nb > 1 ? omp_get_max_threads() : 1;
  const std::vector<std::size_t>& split = thread_blocks(team);
  // Each thread sweeps its range of blocks (thread_blocks): first those that push into the next thread's range,
  // then the rest from the front; then it takes blocks from the back of another's while two or more are left there
  // (a block's work is the same whoever does it). A block is finished by the thread that swept it, once it is
  // ready (its own and its sources' sweeps done). With fixed ranges, a barrier before the blocks that wait for
  // another thread's, and one for the position records, the threads waited 11-17 % of their time at N = 1e4 (for
  // the boundary block's sources, and for a core slowed by the host). Particle k's sum is the same sequence of
  // additions either way. `generation` marks this sweep's states of the blocks.
  if (++sweep_generation_ == 0) {  // wrapped: no block may look swept or filled by this sweep
    for (BlockWork& bw : blocks_) bw.swept = bw.filled = bw.filling = 0;
    sweep_generation_ = 1;
  }
  const std::uint32_t generation = sweep_generation_;
  if (thread_ranges_.size() < static_cast<std::size_t>(omp_get_max_threads()))
    thread_ranges_.resize(static_cast<std::size_t>(omp_get_max_threads()));
  ThreadRange* const ranges = thread_ranges_.data();  // per thread: (front << 32) | end of its blocks left
  const std::size_t requested = static_cast<std::size_t>(team);
  const bool split_fits = split.size() == requested + 1;
  for (std::size_t t = 0; t < requested; ++t) {
    ranges[t].left = split_fits ? (static_cast<std::uint64_t>(split[t]) << 32) | split[t + 1]
                                : (static_cast<std::uint64_t>(nb * t / requested) << 32) | (nb * (t + 1) / requested);
  }
#pragma omp parallel if (nb > 1)
  {
    const std::size_t nt = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
    // the compacted contacts of the block being swept (a block's list is not needed once it is swept): one buffer
    // per thread, grown only when a rebuild made the largest block larger
    std::vector<std::uint32_t>& contacts = thread_contacts_[t];
    if (contacts.size() < contact_room_) contacts.resize(contact_room_ + contact_room_ / 4);
    std::vector<PushLine>& sum_buffer = thread_sums_[t];
    const std::size_t sum_lines = (block_ * stride + 7) / 8;
    if (sum_buffer.size() < sum_lines) sum_buffer.resize(sum_lines);
    double* const sums = sum_buffer.data()->d;
    std::vector<Vec3>& damping_buffer = thread_damping_[t];
    if (!keep_damping_ && damping_buffer.size() < 2 * block_) damping_buffer.resize(2 * block_);
    Vec3* const damping = keep_damping_ ? nullptr : damping_buffer.data();
    const bool balanced = split.size() == nt + 1;  // (the team may be smaller than asked for)
    const std::size_t b_lo = balanced ? split[t] : nb * t / nt, b_hi = balanced ? split[t + 1] : nb * (t + 1) / nt;
    if (nt != requested) {  // (the team is smaller than asked for: an even split of its own)
#pragma omp barrier
      std::atomic_ref<std::uint64_t>(ranges[t].left).store((static_cast<std::uint64_t>(b_lo) << 32) | b_hi,
                                                           std::memory_order_relaxed);
#pragma omp barrier
    }
    // The records the vector compaction and gather read (NaN radius for an inactive particle), block by block: a
    // block's by the first thread to sweep a block that reads them, just before (no barrier; in this core's cache).
    auto records_for = [&](std::size_t b) {
      if (!fast_compaction) return;
      for (std::size_t c = b; c <= blocks_[b].last_target; ++c) {
        BlockWork& bc = blocks_[c];
        if (std::atomic_ref<std::uint32_t>(bc.filled).load(std::memory_order_acquire) == generation) continue;
        if (std::atomic_ref<std::uint32_t>(bc.filling).exchange(generation, std::memory_order_relaxed) != generation) {
          const std::size_t k0 = c * block_, k1 = std::min(n, (c + 1) * block_);
          if (avx2) {
            fill_records_avx2(position_radius_.data(), x, rad, act, k0, k1);
          } else {
            const double nan = std::numeric_limits<double>::quiet_NaN();
            PositionRadius* __restrict xr = position_radius_.data();
            for (std::size_t k = k0; k < k1; ++k) xr[k] = {x[k].x, x[k].y, x[k].z, act[k] ? rad[k] : nan};
          }
          std::atomic_ref<std::uint32_t>(bc.filled).store(generation, std::memory_order_release);
        } else {
          while (std::atomic_ref<std::uint32_t>(bc.filled).load(std::memory_order_acquire) != generation) spin_pause();
        }
      }
    };
    // Whether every block other than b that pushes into block b (or reads its particles: the same blocks) is swept.
    auto sources_swept = [&](std::size_t b) {
      for (std::size_t a = blocks_[b].first_source; a < b; ++a)
        if (std::atomic_ref<std::uint32_t>(blocks_[a].swept).load(std::memory_order_acquire) != generation) return false;
      return true;
    };
    auto sweep_block = [&](std::size_t b) {
      const double started = omp_get_wtime();
      const std::size_t k0 = b * block_, k1 = std::min(n, k0 + block_);
      BlockWork& bw = blocks_[b];
      std::size_t queued = 0;
      // room in the queue for `more` pushes (it only grows)
      auto queue_room = [&bw, &queued, stride](std::size_t more) {
        if (bw.push_to.size() < queued + more || bw.push.size() * 8 < (queued + more) * stride) {
          bw.push_to.resize(2 * (queued + more));
          bw.push.resize((bw.push_to.size() * stride + 7) / 8);
        }
      };
      // The block's contact totals (ContactTotals: its lanes), then its walls' in wall order.
      ContactTotals totals;
      std::size_t touching = 0;
      // The block's particles' sums (stored into the force arrays when the block's contacts are done): the field's
      // and the applied loads first.
      if (avx2) start_sums_avx2(sums, stride, mass + k0, act + k0, gravity, k1 - k0);
      else for (std::size_t k = k0; k < k1; ++k) {
        double* sk = sums + stride * (k - k0);
        std::fill(sk, sk + stride, 0.0);
        if (act[k]) { const Vec3 f = mass[k] * gravity; sk[0] = f.x; sk[1] = f.y; sk[2] = f.z; }
      }
      for (auto it = std::lower_bound(loaded_.begin(), loaded_.end(), k0); it != loaded_.end() && *it < k1; ++it)
        if (act[*it]) {
          const Push load{loaded_force_[static_cast<std::size_t>(it - loaded_.begin())], {}, {}, {}};
          to_packed<true>(sums + stride * (*it - k0), load, false, false);  // (its force only)
        }
      // (1) Compaction: the candidates that touch (neighbor/compact.hpp), in candidate order; the reference kernel
      // takes the plain loop.
      const std::uint32_t p0 = first_offsets_[k0], p1 = first_offsets_[k1];
      const CompactOutput compact_out{contacts.data(), o.pair_touch.data(), history_ ? pair_hist_out : nullptr,
                                      hist_rate ? o.pair_rate.data() : nullptr, in_place};
      const std::uint32_t nc =
          fast_compaction ? compact(compact_in, p0, p1, compact_out) : compact_reference(compact_in, p0, p1, compact_out);
      const std::uint32_t* ct = contacts.data();
      // (2) The contacts. One contact's per-contact outputs where asked for (its totals: `totals`; its new history
      // and pushes on the particles: below):
      auto outputs = [&](std::uint32_t p, double f_normal, const Vec3& force, const Vec3& n, const Vec3& v_t) {
        if (hist_rate) o.pair_rate[p] = v_t;
        if (want_forces) { o.pair_fn[p] = f_normal; o.pair_ft[p] = std::sqrt(norm2(force - f_normal * n)); }
      };
      const PairParams& pp0 = table_.params[fixed_pair < 0 ? 0 : fixed_pair];
      bool vectorised = false;
      if constexpr (!std::is_same_v<Law, MixedNormal>) if (vector) {
        vectorised = true;
        // Packs of contacts through the same law (arkdem/simd.hpp), kChunk contacts at a time: gathered into
        // columns, evaluated into result columns, and finished one by one in contact order, so the sums are the
        // reference loop's. The chunk is padded to a multiple of 8 with copies of its last contact (computed, not
        // used).
        alignas(64) Columns col;
        alignas(64) Results res;
        const int lanes = lanes_within(lane_limit_);
        auto columns = columns_for<Law, Rot>(lanes, energy);
        auto pushes = pushes_for<Rot>(lanes, energy);
        const GatherSource gather_source{first, second, position_radius_.data(), v, Rot ? w : nullptr, s.pair_hist, mass, box_};
        for (std::uint32_t c0 = 0; c0 < nc; c0 += kChunk) {
          const int m = static_cast<int>(std::min<std::uint32_t>(kChunk, nc - c0));
          const int mp = (m + 7) / 8 * 8;
          if (lanes == 8) gather_avx512<Rot>(col, m, mp, ct + c0, gather_source, static_cast<int>(nc - c0));
          else for (int c = 0; c < mp; ++c) {
            prefetch_contact(gather_source, ct[std::min(c0 + c + kGatherAhead, nc - 1)]);
            const std::uint32_t p = ct[c0 + std::min(c, m - 1)];
            const std::uint32_t i = first[p], j = second[p];
            const Vec3 d = periodic ? box_.min_image(x[i] - x[j]) : x[i] - x[j];
            const Vec3& hist = s.pair_hist[p];
            col[DX][c] = d.x; col[DX + 1][c] = d.y; col[DX + 2][c] = d.z;
            col[RI][c] = rad[i]; col[RJ][c] = rad[j]; col[MI][c] = mass[i]; col[MJ][c] = mass[j];
            for (int k = 0; k < 3; ++k) { col[VI + k][c] = v[i][k]; col[VJ + k][c] = v[j][k]; col[XI + k][c] = hist[k]; }
            if constexpr (Rot) for (int k = 0; k < 3; ++k) { col[WI + k][c] = w[i][k]; col[WJ + k][c] = w[j][k]; }
          }
          columns(pp0, col, res, mp, h, rows);
          if (lanes == 8) {
            if (energy) add_totals8<true>(totals, c0, m, res, col, rows); else add_totals8<false>(totals, c0, m, res, col, rows);
          } else {
            for (int c = 0; c < m; ++c)
              totals.add(c0 + c, energy ? res[EN][c] : 0.0, energy ? res[SL][c] : 0.0, energy && rows ? res[SP][c] : 0.0,
                         res[SH][c] != 0, res[OV][c], col[RI][c], col[RJ][c]);
          }
          if (rows)
            for (int c = 0; c < m; ++c) {
              auto R3 = [&res, c](int k) { return Vec3{res[k][c], res[k + 1][c], res[k + 2][c]}; };
              outputs(ct[c0 + c], res[FN][c], R3(F), R3(NN), R3(VT));
            }
          // Their new histories and pushes, in contact order (the same sums either way: push_avx2's comment).
          queue_room(static_cast<std::size_t>(m));
          const PushTargets targets{ct + c0, first, second, sums, static_cast<std::uint32_t>(k0), static_cast<std::uint32_t>(k1),
                                    bw.push.data()->d, bw.push_to.data(), pair_hist_out, history_ && !in_place ? p1 : 0};
          queued = pushes(res, m, targets, queued);
        }
      }
      if (!vectorised) {
        for (std::uint32_t c = 0; c < nc; ++c) {
          const std::uint32_t p = ct[c];
          const std::uint32_t i = first[p], j = second[p];
          const Vec3 d = periodic ? box_.min_image(x[i] - x[j]) : x[i] - x[j];
          const ContactGeometry g = pair_geometry<Rot>(d, rad[i], rad[j], mass[i], mass[j], v[i], v[j],
                                                       Rot ? w[i] : Vec3{}, Rot ? w[j] : Vec3{});
          const PairParams& pp = fixed_pair >= 0 ? pp0 : table_.params[table_.lookup(mat[i], mat[j])];
          const ContactResult r = evaluate_contact<Law, Rot>(pp, g, s.pair_hist[p], h);
          pair_hist_out[p] = r.history;
          totals.add(c, r.energy, r.slip_loss, r.slip_power, r.shortened, g.overlap, rad[i], rad[j]);
          outputs(p, r.f_normal, r.force, g.n, g.v_t);
          // Particle i is this block's; j gets the reaction, directly or through the queue.
          to_packed<true>(sums + stride * (i - k0), push_on_i(r), Rot, energy);
          if (j < k1) to_packed<true>(sums + stride * (j - k0), push_on_j(r), Rot, energy);
          else { queue_room(1); to_packed<false>(bw.push.data()->d + stride * queued, push_on_j(r), Rot, energy); bw.push_to[queued++] = j; }
        }
      }
      bw.touching_pairs = nc;
      touching = nc;
      double elastic = ContactTotals::sum(totals.elastic), slip = ContactTotals::sum(totals.slip);
      double slip_power = ContactTotals::sum(totals.slip_power);
      std::size_t shortened = totals.shortened;
      const auto [overlap_ratio_c, overlap_contact] = totals.largest();
      double overlap_ratio = overlap_ratio_c;
      std::int64_t overlap_particle = -1;
      if (overlap_contact >= 0) {
        const std::uint32_t p = ct[overlap_contact], i = first[p], j = second[p];
        overlap_particle = rad[i] <= rad[j] ? i : j;
      }
      // The walls, in wall-pair order: the touching ones through the vector kernel where every wall has the same
      // parameters (the same numbers as the loop below, and the same sums: totals and pushes in wall-pair order).
      const std::uint32_t q0 = wall_offsets_[k0], q1 = wall_offsets_[k1];
      auto untouched = [&](std::uint32_t q) {
        if (history_ && (!in_place || o.wall_touch[q])) { wall_hist_out[q] = {}; if (hist_rate) o.wall_rate[q] = {}; }
        o.wall_touch[q] = 0;
      };
      bool walls_vectorised = false;
      if constexpr (!std::is_same_v<Law, MixedNormal>) if (wall_params >= 0 && q1 > q0) {
        walls_vectorised = true;
        std::vector<std::uint32_t>& wall_buffer = thread_walls_[t];
        if (wall_buffer.size() < q1 - q0) wall_buffer.resize(q1 - q0);  // (only grows)
        std::uint32_t* wc = wall_buffer.data();
        // which touch (the plain loop's test below, eight at a time where the records are filled): their indices
        // into wc, the others' histories zeroed
        const WallCompactInput wall_in{wall_pairs_.first.data(), wall_pairs_.second.data(), x, rad, act,
                                       wall_records_.data(), fast_compaction ? position_radius_.data() : nullptr};
        const CompactOutput wall_out{wc, o.wall_touch.data(), history_ ? wall_hist_out : nullptr,
                                     hist_rate ? o.wall_rate.data() : nullptr, in_place};
        const std::uint32_t nw = compact_walls(wall_in, q0, q1, wall_out);
        touching += nw;
        const PairParams& pw = table_.params[static_cast<std::size_t>(wall_params)];
        alignas(64) Columns col;
        alignas(64) Results res;
        const int lanes = lanes_within(lane_limit_);
        auto columns = columns_for<Law, Rot, true>(lanes, energy);
        for (std::uint32_t c0 = 0; c0 < nw; c0 += kChunk) {
          const int m = static_cast<int>(std::min<std::uint32_t>(kChunk, nw - c0));
          const int mp = (m + 7) / 8 * 8;
          if (lanes == 8 && fast_compaction)
            gather_walls_avx512<Rot>(col, m, mp, wc + c0, wall_pairs_.first.data(), wall_pairs_.second.data(),
                                     position_radius_.data(), wall_records_.data(), mass, v, Rot ? w : nullptr,
                                     s.wall_hist);
          else for (int c = 0; c < mp; ++c) {
            const std::uint32_t q = wc[c0 + std::min(c, m - 1)], i = wall_pairs_.first[q];
            const PlaneWall& wall = scene_.walls[wall_pairs_.second[q]];
            const Vec3& hist = s.wall_hist[q];
            for (int k = 0; k < 3; ++k) {
              col[DX + k][c] = wall.normal[k]; col[VI + k][c] = v[i][k]; col[XI + k][c] = hist[k];
              if constexpr (Rot) col[WI + k][c] = w[i][k];
            }
            col[RI][c] = dot(x[i] - wall.point, wall.normal); col[RJ][c] = rad[i]; col[MI][c] = mass[i];
          }
          columns(pw, col, res, mp, h, rows);
          for (int c = 0; c < m; ++c) {
            const std::uint32_t q = wc[c0 + c], i = wall_pairs_.first[q];
            auto R3 = [&res, c](int k) { return Vec3{res[k][c], res[k + 1][c], res[k + 2][c]}; };
            wall_hist_out[q] = R3(HI);
            if (hist_rate) o.wall_rate[q] = R3(VT);
            if (want_forces) { o.wall_fn[q] = res[FN][c]; o.wall_ft[q] = std::sqrt(norm2(R3(F) - res[FN][c] * R3(NN))); }
            shortened += res[SH][c] != 0;
            if (energy) { elastic += res[EN][c]; slip += res[SL][c]; if (rows) slip_power += res[SP][c]; }
            const double ratio = res[OV][c] / rad[i];
            if (ratio > overlap_ratio) { overlap_ratio = ratio; overlap_particle = i; }
            to_packed<true>(sums + stride * (i - k0), energy ? push_on_i<Rot, true>(res, c) : push_on_i<Rot, false>(res, c), Rot, energy);
          }
        }
      }
      if (!walls_vectorised) {
        for (std::uint32_t q = q0; q < q1; ++q) {
          const std::uint32_t i = wall_pairs_.first[q];
          const PlaneWall& wall = scene_.walls[wall_pairs_.second[q]];
          const double dist = dot(x[i] - wall.point, wall.normal);
          if (!act[i] || dist >= rad[i]) { untouched(q); continue; }
          o.wall_touch[q] = 1;
          ++touching;
          const ContactGeometry g = wall_geometry<Rot>(wall.normal, dist, rad[i], mass[i], v[i], Rot ? w[i] : Vec3{});
          const PairParams& pp = table_.params[table_.lookup(mat[i], wall.material)];
          const ContactResult r = evaluate_contact<Law, Rot>(pp, g, s.wall_hist[q], h);
          wall_hist_out[q] = r.history;
          if (hist_rate) o.wall_rate[q] = g.v_t;
          if (want_forces) { o.wall_fn[q] = r.f_normal; o.wall_ft[q] = std::sqrt(norm2(r.force - r.f_normal * g.n)); }
          shortened += r.shortened;
          elastic += r.energy; slip += r.slip_loss; slip_power += r.slip_power;
          const double ratio = g.overlap / rad[i];
          if (ratio > overlap_ratio) { overlap_ratio = ratio; overlap_particle = i; }
          to_packed<true>(sums + stride * (i - k0), push_on_i(r), Rot, energy);
        }
      }
      // Whether this thread finishes the block right here: where every block pushing into it is swept (on one
      // thread, every block) and the evaluation lets its damping forces stay in this thread's buffer (the other
      // blocks are finished later, by this thread too, from the arrays).
      const bool own = damping != nullptr && sources_swept(b);
      // The block's sums into the force arrays, its damping ones into the buffer where it is finished here (the
      // pushes queued for its particles are added when it is finished): 48 of the 96 bytes a particle that the flush
      // stores into arrays which, at 1e4 particles, do not stay in L2 from one step to the next (the gain on the 1e4
      // lattice was below this machine's noise: docs/performance.md, twelfth session).
      Vec3* const fd = !energy ? nullptr : own ? damping : &o.damping_force[k0];
      Vec3* const td = !energy ? nullptr : own ? damping + block_ : Rot ? &o.damping_torque[k0] : nullptr;
      Vec3* const tq = Rot ? &o.torque[k0] : nullptr;
      if (avx2) flush_sums_avx2(sums, energy, Rot, k1 - k0, &o.force[k0], fd, tq, td);
      else for (std::size_t k = 0; k < k1 - k0; ++k) flush_one(sums + stride * k, energy, k, &o.force[k0], fd, tq, td);
      bw.queued = queued;
      bw.elastic = elastic; bw.slip = slip; bw.slip_power = slip_power;
      bw.overlap_ratio = overlap_ratio; bw.overlap_particle = overlap_particle;
      bw.shortened = shortened; bw.touching = touching;
      const double took = omp_get_wtime() - started;
      bw.seconds = bw.seconds > 0 ? 0.5 * (bw.seconds + took) : took;
      std::atomic_ref<std::uint32_t>(bw.swept).store(generation, std::memory_order_release);
      return own;
    };
    // Finishes block b (swept by this thread), its damping forces where finalize() says.
    auto finish = [&](std::size_t b, Vec3* damping_of_b) {
      const double started = omp_get_wtime();
      finalize(b, damping_of_b);
      blocks_[b].seconds += 0.5 * (omp_get_wtime() - started);  // (the smoothed share of this sweep)
    };
    // Whether block b is ready to finish: swept, and so is every block pushing into it.
    auto ready = [&](std::size_t b) {
      return std::atomic_ref<std::uint32_t>(blocks_[b].swept).load(std::memory_order_acquire) == generation &&
             sources_swept(b);
    };
    // A block is finished by the thread that swept it (its particles' state and forces are in that core's cache),
    // at once where it is ready, else as soon as it is: the blocks this thread swept and has not finished, in
    // sweep order. (Finishing whichever block a thread found ready first moved 7 % of the 1e4 lattice's blocks
    // between the cores every step, and their kicks read them back from the other core: docs/performance.md,
    // fourteenth session.)
    std::vector<std::size_t>& pending = thread_pending_[t];
    pending.clear();
    auto finish_ready = [&] {
      std::size_t kept = 0;
      for (std::size_t i = 0; i < pending.size(); ++i)
        if (ready(pending[i])) finish(pending[i], nullptr); else pending[kept++] = pending[i];
      pending.resize(kept);
    };
    // Blocks to sweep: this thread's range, then another thread's from its back.
    auto take = [&](std::size_t u, bool front) -> std::size_t {
      std::atomic_ref<std::uint64_t> r(ranges[u].left);
      std::uint64_t cur = r.load(std::memory_order_relaxed);
      for (;;) {
        const std::uint64_t f = cur >> 32, e = cur & 0xFFFFFFFFu;
        // (from another thread's back: only while it has two or more left, never the one it is about to start)
        if (f >= e || (!front && e - f < 2)) return nb;
        const std::uint64_t next = front ? ((f + 1) << 32) | e : (f << 32) | (e - 1);
        if (r.compare_exchange_weak(cur, next, std::memory_order_relaxed)) return front ? f : e - 1;
      }
    };
    // Blocks [from, end) of this thread's range at once (fewer where another thread took some already).
    auto take_back = [&](std::size_t from) -> std::pair<std::size_t, std::size_t> {
      std::atomic_ref<std::uint64_t> r(ranges[t].left);
      std::uint64_t cur = r.load(std::memory_order_relaxed);
      for (;;) {
        const std::uint64_t f = cur >> 32, e = cur & 0xFFFFFFFFu, lo = std::max<std::uint64_t>(f, from);
        if (lo >= e) return {0, 0};
        if (r.compare_exchange_weak(cur, (f << 32) | lo, std::memory_order_relaxed)) return {lo, e};
      }
    };
    auto sweep_one = [&](std::size_t b) {
      records_for(b);
      if (sweep_block(b)) finish(b, damping);
      else pending.push_back(b);
      finish_ready();
    };
    // First the blocks of this range that push into the next thread's range (the sources of its first blocks),
    // so that the next thread finds those ready as it sweeps them; then the range from its front. (Swept last, as
    // in plain front-to-back order, they left the next thread's first blocks waiting to the end of the sweep.)
    if (t + 1 < nt && balanced) {
      std::size_t lo = b_hi;
      for (std::size_t b = b_hi; b < split[t + 2]; ++b) lo = std::min(lo, blocks_[b].first_source);
      const auto [c0, c1] = take_back(std::max(lo, b_lo));
      for (std::size_t b = c0; b < c1; ++b) sweep_one(b);
    }
    for (;;) {
      std::size_t b = take(t, true);
      for (std::size_t u = 1; b == nb && u < nt; ++u) b = take((t + u) % nt, false);
      if (b == nb) break;
      sweep_one(b);
    }
    while (!pending.empty()) {
      finish_ready();
      if (!pending.empty()) spin_pause();
    }
  }
  // Totals in block order.
  o.elastic = o.slip = o.power = 0;
  o.max_overlap_ratio = 0; o.max_overlap_particle = -1; o.nonfinite_particle = -1;
  o.touching = o.touching_pairs = o.shortened = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    const BlockWork& bw = blocks_[b];
    o.elastic += bw.elastic; o.slip += bw.slip; o.power += bw.power;
    o.touching += bw.touching; o.touching_pairs += bw.touching_pairs; o.shortened += bw.shortened;
    if (bw.overlap_ratio > o.max_overlap_ratio) { o.max_overlap_ratio = bw.overlap_ratio; o.max_overlap_particle = bw.overlap_particle; }
    if (o.nonfinite_particle < 0) o.nonfinite_particle = bw.nonfinite;
  }
}

int DemSystem::kernel_lanes() const {
  if (!uses_vector_kernel()) return 1;
  return lanes_within(lane_limit_);
}

StateView DemSystem::view() const {
  return {state_.x.data(), state_.v.data(), rotation_ ? state_.w.data() : nullptr, pair_hist_.data(), wall_hist_.data(),
          bond_state_.data()};
}

void DemSystem::compute_forces(double h) { compute_forces(view(), h); }

double DemSystem::compute_forces(double h, const BlockPass& after, bool keep_damping, bool history_in_place) {
  if (has_bonds()) throw std::logic_error("compute_forces(h, after): not with bonds (their forces come after the sweep)");
  struct Reset {
    const BlockPass*& p; bool& keep; bool& in_place;
    ~Reset() { p = nullptr; keep = true; in_place = false; }
  } reset{after_, keep_damping_, history_in_place_};
  after_ = &after;
  keep_damping_ = keep_damping;
  history_in_place_ = history_in_place;
  compute_forces(view(), h);
  double total = 0;
  for (std::size_t b = 0, nb = (state_.size() + block_ - 1) / block_; b < nb; ++b) total += blocks_[b].after;
  return total;
}

void DemSystem::compute_forces(const StateView& s, double h) {
  if (mixed_models_) {
    if (rotation_) sweep<MixedNormal, true>(s, h); else sweep<MixedNormal, false>(s, h);
  } else if (table_.any_model(ContactModel::Linear)) {
    if (rotation_) sweep<LinearNormal, true>(s, h); else sweep<LinearNormal, false>(s, h);
  } else {
    if (rotation_) sweep<HertzNormal, true>(s, h); else sweep<HertzNormal, false>(s, h);
  }
  if (has_bonds()) bond_forces(s, h);
}

// Bonds: evaluated in parallel into per-bond results, then added to their particles in bond order (the same sums
// for any thread count).
void DemSystem::bond_forces(const StateView& s, double h) {
  const std::size_t nb = bond_params_.size();
  const std::vector<BondEnds>& bonds = bond_ends_;
  ForceOutput& o = out_;
#pragma omp parallel for schedule(static) if (nb >= kParallelMin)
  for (std::size_t b = 0; b < nb; ++b) {
    if (bond_status_[b] != BondStatus::Intact) {
      o.bond_state[b] = s.bonds[b];
      o.bond_rate[b] = {};
      o.bond_force[b] = o.bond_moment[b] = {};
      o.bond_overloaded[b] = 0;
      continue;
    }
    const std::uint32_t i = bonds[b].i, j = bonds[b].j;
    BondKinematics k{s.x[i], s.x[j], s.v[i], s.v[j], s.w[i], s.w[j]};
    if (box_.any()) k.xj = k.xi + box_.min_image(s.x[j] - s.x[i]);
    const BondResult r = evaluate_bond(bond_params_[b], k, s.bonds[b], h);
    bond_results_[b] = r;
    o.bond_state[b] = r.state;
    o.bond_rate[b] = r.rate;
    o.bond_force[b] = r.force_j;
    o.bond_moment[b] = r.moment_j;
    o.bond_overloaded[b] = r.tensile_stress >= bond_params_[b].tensile_strength ||
                           r.shear_stress >= bond_params_[b].shear_strength;
  }
  double elastic = 0, power = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    if (bond_status_[b] != BondStatus::Intact) continue;
    const BondResult& r = bond_results_[b];
    const std::uint32_t i = bonds[b].i, j = bonds[b].j;
    o.force[j] += r.force_j; o.force[i] -= r.force_j;
    o.torque[j] += r.torque_j; o.torque[i] += r.torque_i;
    o.damping_force[j] += r.damping_force_j; o.damping_force[i] -= r.damping_force_j;
    o.damping_torque[j] += r.damping_torque_j; o.damping_torque[i] += r.damping_torque_i;
    elastic += r.energy;
    power -= dot(r.damping_force_j, s.v[j] - s.v[i]) + dot(r.damping_torque_j, s.w[j]) + dot(r.damping_torque_i, s.w[i]);
    if (!(finite3(r.force_j) && finite3(r.torque_i) && finite3(r.torque_j))) {
      const std::int64_t who = static_cast<std::int64_t>(i);
      if (o.nonfinite_particle < 0 || who < o.nonfinite_particle) o.nonfinite_particle = who;
    }
  }
  o.elastic_bond = elastic;
  o.power += power;
}

double DemSystem::engaging_contact_energy(std::uint32_t i, std::uint32_t j) const {
  if (!state_.active[i] || !state_.active[j]) return 0.0;
  const Vec3 d = box_.any() ? box_.min_image(state_.x[i] - state_.x[j]) : state_.x[i] - state_.x[j];
  const double rsum = props_.radius[i] + props_.radius[j];
  const double overlap = rsum - norm(d);
  if (overlap <= 0) return 0.0;
  const PairParams& pp = table_.at(props_.material[i], props_.material[j]);
  const double r_eff = props_.radius[i] * props_.radius[j] / rsum;
  return MixedNormal::eval(pp, overlap, r_eff).energy;
}

double DemSystem::applied_force_work(double scale, const Vec3* v) const {
  double w = 0;
  for (std::size_t q = 0; q < loaded_.size(); ++q)
    if (state_.active[loaded_[q]]) w += dot(loaded_force_[q], scale * v[loaded_[q]]);
  return w;
}

double DemSystem::applied_force_work(const Vec3* x_old, const Vec3* x_new) const {
  double w = 0;
  for (std::size_t q = 0; q < loaded_.size(); ++q) {
    const std::uint32_t i = loaded_[q];
    if (state_.active[i]) w += dot(loaded_force_[q], x_new[i] - x_old[i]);
  }
  return w;
}

void DemSystem::request_dissipation_rate() {
  need_rate_ = true;
  if (history_) { out_.pair_rate.resize(pairs_.size()); out_.wall_rate.resize(wall_pairs_.size()); }
}

void DemSystem::request_contact_forces() {
  need_contact_forces_ = true;
  out_.pair_fn.resize(pairs_.size()); out_.pair_ft.resize(pairs_.size());
  out_.wall_fn.resize(wall_pairs_.size()); out_.wall_ft.resize(wall_pairs_.size());
}

void DemSystem::mark_bonded_pairs() {
  if (!has_bonds()) { pair_bonded_.clear(); return; }  // the sweep does not read it then
  pair_bonded_.assign(pairs_.size(), 0);
  bonded_keys_.clear();
  for (std::size_t b = 0; b < bond_params_.size(); ++b)
    if (bond_status_[b] == BondStatus::Intact) {
      const auto [i, j] = std::minmax(bond_ends_[b].i, bond_ends_[b].j);  // a pair's first is the lower position
      bonded_keys_.push_back(static_cast<std::uint64_t>(i) << 32 | j);
    }
  std::sort(bonded_keys_.begin(), bonded_keys_.end());
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const std::uint64_t key = static_cast<std::uint64_t>(pairs_.first[p]) << 32 | pairs_.second[p];
    pair_bonded_[p] = std::binary_search(bonded_keys_.begin(), bonded_keys_.end(), key);
  }
}

std::size_t DemSystem::commit_history() {
  if (history_ && !committed_in_place_) {  // swapped, not copied: the next evaluation overwrites every slot of the output
    std::swap(out_.pair_history, pair_hist_);
    std::swap(out_.wall_history, wall_hist_);
  }
  committed_in_place_ = false;  // (updated in place: they are the committed ones already)
  if (!has_bonds()) return 0;
  std::copy(out_.bond_state.begin(), out_.bond_state.end(), bond_state_.begin());
  return commit_bonds();
}

std::size_t DemSystem::commit_bonds() {
  std::size_t broke = 0;
  for (std::size_t b = 0; b < bond_params_.size(); ++b)
    if (bond_status_[b] == BondStatus::Intact && out_.bond_overloaded[b]) {
      bond_status_[b] = BondStatus::Broken;
      // The bond's energy leaves with it; a contact between its particles now engages, and if they overlap it
      // starts with the normal spring's energy, which the model creates here: booked against the release.
      released_ += bond_results_[b].energy - engaging_contact_energy(bond_ends_[b].i, bond_ends_[b].j);
      ++broke;
    }
  if (broke) mark_bonded_pairs();
  return broke;
}

std::size_t DemSystem::apply_domain() {
  if (!scene_.simulator.domain) return 0;
  const Domain& dom = *scene_.simulator.domain;
  // Whether any active particle left, in parallel (every step; usually none did); then those in index order.
  const std::size_t n = state_.size();
  bool any_left = false;
#pragma omp parallel for reduction(|| : any_left) schedule(static) if (n >= kParallelMin)
  for (std::size_t i = 0; i < n; ++i) any_left = any_left || (state_.active[i] && !dom.contains(state_.x[i]));
  if (!any_left) return 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (state_.active[i] && !dom.contains(state_.x[i])) {
      state_.active[i] = 0;
      ++count;
      for (std::size_t b = 0; b < bond_params_.size(); ++b)
        if ((bond_ends_[b].i == i || bond_ends_[b].j == i) && bond_status_[b] == BondStatus::Intact) {
          bond_status_[b] = BondStatus::Inactive;
          removed_ += bond_results_[b].energy;  // its stored energy leaves with the particle
        }
      double ke = 0.5 * props_.mass[i] * norm2(state_.v[i]);
      if (rotation_) ke += 0.5 * props_.inertia(i) * norm2(state_.w[i]);
      removed_ += ke;
    }
  }
  return count;
}

Energies DemSystem::energies() const {
  Energies e;
  e.dissipated = dissipated_;
  e.external_work = external_work_;
  for (std::size_t i = 0; i < state_.size(); ++i) {
    if (!state_.active[i]) continue;
    e.kinetic_translational += 0.5 * props_.mass[i] * norm2(state_.v[i]);
    if (rotation_) e.kinetic_rotational += 0.5 * props_.inertia(i) * norm2(state_.w[i]);
  }
  e.elastic = out_.elastic;
  e.elastic_bond = out_.elastic_bond;
  if (!scene_.simulator.energy_balance) e.elastic = e.dissipated = std::numeric_limits<double>::quiet_NaN();
  e.released_by_breakage = released_;
  e.removed = removed_;
  return e;
}

}  // namespace arkdem
