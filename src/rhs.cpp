#include "arkdem/rhs.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "arkdem/contact/contact.hpp"

namespace arkdem {

namespace {
// Per-pair dispatch for scenes that mix contact models; scenes with one model dispatch once per sweep.
struct MixedNormal {
  static NormalResult eval(const PairParams& p, double overlap, double r_eff) {
    return p.model == ContactModel::Linear ? LinearNormal::eval(p, overlap, r_eff)
                                           : HertzNormal::eval(p, overlap, r_eff);
  }
};

struct OverlapMax {
  double ratio = 0;
  std::int64_t particle = -1;
  void take(double r, std::int64_t p) {
    if (r > ratio || (r == ratio && p >= 0 && (particle < 0 || p < particle))) { ratio = r; particle = p; }
  }
};
}  // namespace

DemSystem::DemSystem(Scene scene_in) : scene_(std::move(scene_in)), table_(build_pair_table(scene_)) {
  const Scene& scene = scene_;
  const std::size_t n = scene.particles.size();
  props_.radius.resize(n); props_.mass.resize(n); props_.inv_mass.resize(n); props_.inv_inertia.resize(n);
  props_.material.resize(n);
  rotation_ = table_.any_tangential() || table_.any_rolling();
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
    props_.inv_mass[i] = 1.0 / m;
    props_.inv_inertia[i] = 1.0 / (0.4 * m * p.radius * p.radius);
    props_.material[i] = p.material;
    state_.x[i] = p.position;
    state_.v[i] = p.velocity;
    if (rotation_) state_.w[i] = p.angular_velocity;
    rmin = std::min(rmin, p.radius);
  }
  skin_ = scene.simulator.neighbor_skin ? *scene.simulator.neighbor_skin : (n ? 0.5 * rmin : 0.0);
  if (scene.simulator.domain) {
    const Domain& d = *scene.simulator.domain;
    for (int k = 0; k < 3; ++k) box_.periodic[k] = d.periodic[k];
    box_.lo = d.min;
    box_.length = d.max - d.min;
  }
  shift_.assign(n, Vec3{});
  x0_ = state_.x;
  dissipated_.assign(n, 0.0);
  out_.force.assign(n, Vec3{});
  if (rotation_) out_.torque.assign(n, Vec3{});
  out_.damping_force.assign(n, Vec3{});
  if (rotation_) out_.damping_torque.assign(n, Vec3{});
  out_.slip.assign(n, 0.0);
  out_.slip_power.assign(n, 0.0);
  out_.energy.assign(n, 0.0);
  out_.power.assign(n, 0.0);
  update_neighbors(true);
  compute_forces(0.0);
  commit_history();
  initial_energy_ = energies().mechanical();
}

void DemSystem::update_neighbors(bool force_rebuild) {
  const std::size_t n = state_.size();
  if (!force_rebuild) {
    double max_d2 = 0;
#pragma omp parallel for reduction(max : max_d2) schedule(static) if (n >= kParallelMin)
    for (std::size_t i = 0; i < n; ++i)
      if (state_.active[i]) max_d2 = std::max(max_d2, norm2(state_.x[i] - x_at_build_[i]));
    if (4.0 * max_d2 <= skin_ * skin_) return;
  }
  ++rebuilds_;
  if (box_.any())
    for (std::size_t i = 0; i < n; ++i)
      if (state_.active[i]) shift_[i] += box_.wrap(state_.x[i]);
  x_at_build_ = state_.x;
  // Particle pairs: history follows the pair across the rebuild.
  build_pairs_cell_grid(state_.x, props_.radius, state_.active, skin_, scratch_, box_);
  if (history_) { transfer_history(pairs_, pair_hist_, scratch_, scratch_hist_); std::swap(pair_hist_, scratch_hist_); }
  std::swap(pairs_, scratch_);
  build_wall_pairs(state_.x, props_.radius, state_.active, scene_.walls, skin_, scratch_);
  if (history_) { transfer_history(wall_pairs_, wall_hist_, scratch_, scratch_hist_); std::swap(wall_hist_, scratch_hist_); }
  std::swap(wall_pairs_, scratch_);
  if (!history_) { pair_hist_.assign(pairs_.size(), Vec3{}); wall_hist_.assign(wall_pairs_.size(), Vec3{}); }

  // Rows of `first` and of walls are contiguous (the lists are sorted): per-particle offsets into both.
  auto offsets_of = [n](const std::vector<std::uint32_t>& keys, std::vector<std::uint32_t>& off) {
    off.assign(n + 1, 0);
    for (std::uint32_t k : keys) ++off[k + 1];
    for (std::size_t i = 0; i < n; ++i) off[i + 1] += off[i];
  };
  offsets_of(pairs_.first, first_offsets_);
  offsets_of(wall_pairs_.first, wall_offsets_);
  const std::size_t np = pairs_.size(), nw = wall_pairs_.size();
  out_.pair_touch.assign(np, 0); out_.wall_touch.assign(nw, 0);
  out_.pair_history.resize(np); out_.wall_history.resize(nw);
  if (history_) { out_.pair_rate.resize(np); out_.wall_rate.resize(nw); }
}

namespace {
// Adds one contact's contribution to its particle (the single place where contributions are summed).
template <bool Rot>
inline void add_contribution(ForceOutput& o, const Crossing& c) {
  o.force[c.j] += c.f;
  o.damping_force[c.j] += c.fd;
  if constexpr (Rot) { o.torque[c.j] += c.t; o.damping_torque[c.j] += c.td; }
  o.slip[c.j] += c.slip; o.slip_power[c.j] += c.slip_power; o.energy[c.j] += c.energy;
}
}  // namespace

// One sweep over the blocks of kBlock particles: each block handles the candidate pairs whose first particle it
// owns (and those particles' walls), adds to its own particles directly and queues contributions to particles of
// later blocks. Blocks are fixed (not per thread), and queued contributions are applied block by block in order
// afterwards, so every particle's sum is formed in the same order for any number of threads: trajectories are
// bitwise identical at 1 and 2 threads.
template <class Law, bool Rot>
void DemSystem::sweep(const StateView& s, double h) {
  const std::size_t n = state_.size();
  const std::size_t nb = (n + kBlock - 1) / kBlock;
  if (crossings_.size() < nb) crossings_.resize(nb);
  const Vec3* x = s.x; const Vec3* v = s.v; const Vec3* w = s.w; const auto& act = state_.active;
  const auto& rad = props_.radius; const auto& mass = props_.mass; const auto& mat = props_.material;
  const Vec3 gravity = scene_.simulator.external_acceleration;
  const bool periodic = box_.any();
  ForceOutput& o = out_;
  OverlapMax best;
  std::size_t touching = 0, touching_pairs = 0, shortened = 0;
#pragma omp parallel if (nb > 1)
  {
    OverlapMax mine;
    std::size_t my_touch = 0, my_pairs = 0, my_short = 0;
#pragma omp for schedule(static)
    for (std::size_t b = 0; b < nb; ++b) {
      const std::size_t k0 = b * kBlock, k1 = std::min(n, k0 + kBlock);
      std::vector<Crossing>& queue = crossings_[b];
      queue.clear();
      for (std::size_t k = k0; k < k1; ++k) {
        o.force[k] = act[k] ? mass[k] * gravity : Vec3{};
        o.damping_force[k] = {};
        if constexpr (Rot) { o.torque[k] = {}; o.damping_torque[k] = {}; }
        o.slip[k] = 0; o.slip_power[k] = 0; o.energy[k] = 0;
      }
      for (std::uint32_t p = first_offsets_[k0]; p < first_offsets_[k1]; ++p) {
        const std::uint32_t i = pairs_.first[p], j = pairs_.second[p];
        const Vec3 d = periodic ? box_.min_image(x[i] - x[j]) : x[i] - x[j];
        const double rsum = rad[i] + rad[j];
        const double dist2 = norm2(d);
        if (!act[i] || !act[j] || dist2 >= rsum * rsum) {
          o.pair_touch[p] = 0;
          if (history_) { o.pair_history[p] = {}; o.pair_rate[p] = {}; }
          continue;
        }
        o.pair_touch[p] = 1;
        ++my_pairs;
        ContactGeometry g;
        const double dist = std::sqrt(dist2);
        g.n = d * (1.0 / dist);
        g.overlap = rsum - dist;
        g.r_eff = rad[i] * rad[j] / rsum;
        g.m_eff = mass[i] * mass[j] / (mass[i] + mass[j]);
        g.v_rel = v[i] - v[j];
        if constexpr (Rot) {
          g.arm_i = -(rad[i] - 0.5 * g.overlap) * g.n;
          g.arm_j = (rad[j] - 0.5 * g.overlap) * g.n;
          g.v_rel += cross(w[i], g.arm_i) - cross(w[j], g.arm_j);
          g.w_rel = w[i] - w[j];
        }
        g.v_n = dot(g.v_rel, g.n);
        g.v_t = g.v_rel - g.v_n * g.n;
        const PairParams& pp = table_.params[table_.lookup(mat[i], mat[j])];
        const ContactResult r = evaluate_contact<Law, Rot>(pp, g, s.pair_hist[p], h);
        o.pair_history[p] = r.history;
        if (history_) o.pair_rate[p] = g.v_t;
        my_short += r.shortened;
        const double ratio = g.overlap / std::min(rad[i], rad[j]);
        if (ratio > mine.ratio) mine.take(ratio, rad[i] <= rad[j] ? i : j);
        // Particle i is this block's; j gets the reaction, directly or through the queue.
        add_contribution<Rot>(o, {i, r.force, r.torque_i, r.damping_force, r.damping_torque_i, 0.5 * r.slip_loss,
                                  0.5 * r.slip_power, 0.5 * r.energy});
        const Crossing to_j{j, -r.force, r.torque_j, -r.damping_force, r.damping_torque_j, 0.5 * r.slip_loss,
                            0.5 * r.slip_power, 0.5 * r.energy};
        if (j < k1) add_contribution<Rot>(o, to_j); else queue.push_back(to_j);
      }
      for (std::uint32_t q = wall_offsets_[k0]; q < wall_offsets_[k1]; ++q) {
        const std::uint32_t i = wall_pairs_.first[q];
        const PlaneWall& wall = scene_.walls[wall_pairs_.second[q]];
        const double dist = dot(x[i] - wall.point, wall.normal);
        if (!act[i] || dist >= rad[i]) {
          o.wall_touch[q] = 0;
          if (history_) { o.wall_history[q] = {}; o.wall_rate[q] = {}; }
          continue;
        }
        o.wall_touch[q] = 1;
        ++my_touch;
        ContactGeometry g;
        g.n = wall.normal;
        g.overlap = rad[i] - dist;
        g.r_eff = rad[i];
        g.m_eff = mass[i];
        g.v_rel = v[i];
        if constexpr (Rot) {
          g.arm_i = -dist * g.n;
          g.v_rel += cross(w[i], g.arm_i);
          g.w_rel = w[i];
        }
        g.v_n = dot(g.v_rel, g.n);
        g.v_t = g.v_rel - g.v_n * g.n;
        const PairParams& pp = table_.params[table_.lookup(mat[i], wall.material)];
        const ContactResult r = evaluate_contact<Law, Rot>(pp, g, s.wall_hist[q], h);
        o.wall_history[q] = r.history;
        if (history_) o.wall_rate[q] = g.v_t;
        my_short += r.shortened;
        const double ratio = g.overlap / rad[i];
        if (ratio > mine.ratio) mine.take(ratio, i);
        add_contribution<Rot>(o, {i, r.force, r.torque_i, r.damping_force, r.damping_torque_i, r.slip_loss,
                                  r.slip_power, r.energy});
      }
    }
#pragma omp critical
    {
      best.take(mine.ratio, mine.particle);
      touching += my_touch + my_pairs;
      touching_pairs += my_pairs;
      shortened += my_short;
    }
  }
  // Contributions across blocks, in block order (serial: a fraction of the pairs).
  for (std::size_t b = 0; b < nb; ++b)
    for (const Crossing& c : crossings_[b]) add_contribution<Rot>(o, c);
  // Dissipation rate per particle (the RK path books it), from the dissipative forces and the sliding power.
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
  for (std::size_t k = 0; k < n; ++k)
    o.power[k] = o.slip_power[k] - dot(o.damping_force[k], v[k]) - (Rot ? dot(o.damping_torque[k], w[k]) : 0.0);
  o.max_overlap_ratio = best.ratio;
  o.max_overlap_particle = best.particle;
  o.touching = touching;
  o.touching_pairs = touching_pairs;
  o.shortened = shortened;
}

StateView DemSystem::view() const {
  return {state_.x.data(), state_.v.data(), rotation_ ? state_.w.data() : nullptr, pair_hist_.data(), wall_hist_.data()};
}

void DemSystem::compute_forces(double h) { compute_forces(view(), h); }

void DemSystem::compute_forces(const StateView& s, double h) {
  if (mixed_models_) {
    if (rotation_) sweep<MixedNormal, true>(s, h); else sweep<MixedNormal, false>(s, h);
  } else if (table_.any_model(ContactModel::Linear)) {
    if (rotation_) sweep<LinearNormal, true>(s, h); else sweep<LinearNormal, false>(s, h);
  } else {
    if (rotation_) sweep<HertzNormal, true>(s, h); else sweep<HertzNormal, false>(s, h);
  }
}

void DemSystem::commit_history() {
  if (!history_) return;
  std::copy(out_.pair_history.begin(), out_.pair_history.end(), pair_hist_.begin());
  std::copy(out_.wall_history.begin(), out_.wall_history.end(), wall_hist_.begin());
}

std::size_t DemSystem::apply_domain() {
  if (!scene_.simulator.domain) return 0;
  const Domain& dom = *scene_.simulator.domain;
  std::size_t count = 0;
  for (std::size_t i = 0; i < state_.size(); ++i) {
    if (state_.active[i] && !dom.contains(state_.x[i])) {
      state_.active[i] = 0;
      ++count;
      double ke = 0.5 * props_.mass[i] * norm2(state_.v[i]);
      if (rotation_) ke += 0.5 / props_.inv_inertia[i] * norm2(state_.w[i]);
      removed_ += ke;
    }
  }
  return count;
}

Energies DemSystem::energies() const {
  Energies e;
  const Vec3 g = scene_.simulator.external_acceleration;
  for (std::size_t i = 0; i < state_.size(); ++i) {
    e.dissipated += dissipated_[i];
    e.external_work += props_.mass[i] * dot(g, unwrapped(i) - x0_[i]);
    if (!state_.active[i]) continue;
    e.kinetic_translational += 0.5 * props_.mass[i] * norm2(state_.v[i]);
    if (rotation_) e.kinetic_rotational += 0.5 / props_.inv_inertia[i] * norm2(state_.w[i]);
  }
  for (double u : out_.energy) e.elastic += u;
  e.removed = removed_;
  return e;
}

}  // namespace arkdem
