#include "arkdem/integrators/verlet.hpp"

#include <algorithm>
#include <cstdint>
#include <stdexcept>

#include <omp.h>

#include "arkdem/integrators/kick.hpp"
#include "arkdem/parallel.hpp"
#include "arkdem/rhs.hpp"

namespace arkdem {

namespace {
// The kick's arrays over the whole system (particle k at k), or from a force sweep's pass over particles [k0, k1):
// shifted to the block (particle k0 + i at i) with its forces as the sweep passes them. Without the energy balance
// no damping forces (their work is not booked).
KickArrays kick_arrays(DemSystem& sys) {
  State& s = sys.state();
  const ParticleProps& p = sys.props();
  const ForceOutput& f = sys.forces();
  const bool rot = s.has_rotation(), energy = sys.scene().simulator.energy_balance;
  auto d = [](auto& vec) { return reinterpret_cast<double*>(vec.data()); };
  auto cd = [](const auto& vec) { return reinterpret_cast<const double*>(vec.data()); };
  return {d(s.x), d(s.v), rot ? d(s.w) : nullptr, cd(f.force), rot ? cd(f.torque) : nullptr,
          energy ? cd(f.damping_force) : nullptr, rot && energy ? cd(f.damping_torque) : nullptr, p.inv_mass.data(), p.inv_inertia.data(), p.mass.data(),
          reinterpret_cast<const float*>(sys.positions_at_build().data()), s.active.data(),
          sys.scene().simulator.external_acceleration, sys.drift_centre()};
}
KickArrays kick_arrays(DemSystem& sys, std::size_t k0, const DemSystem::BlockForces& f) {
  const KickArrays a = kick_arrays(sys);
  const std::size_t q = 3 * k0;
  auto cd = [](const Vec3* p) { return p ? &p->x : nullptr; };
  return {a.x + q, a.v + q, a.w ? a.w + q : nullptr, cd(f.force), cd(f.torque), a.fd ? cd(f.damping_force) : nullptr,
          a.fd ? cd(f.damping_torque) : nullptr, a.inv_mass + k0, a.inv_inertia ? a.inv_inertia + k0 : nullptr, a.mass + k0,
          a.x_build + q, a.active + k0, a.field, a.centre};
}

// v += c F/m and w += c M/I for the active particles of [k0, k1), then with a drift x += drift v (integrators/kick.hpp).
// Returns the work of the dissipative forces over the kick without the factor c / 2 (booked as dissipated energy,
// so that the energy balance of a run closes up to the integrator's own error); with a drift, `part` (kKickParts
// numbers) gets that work, the displacements' measure since the last neighbour build (KickSums::max_d2), the work
// of the external field and the sum of m dx.
double kick_range(DemSystem& sys, double c, double drift, std::size_t k0, std::size_t k1, double* part = nullptr) {
  const KickSums r = kick(kick_arrays(sys), c, drift, k0, k1);
  if (part) {
    part[0] = r.work; part[1] = r.max_d2; part[2] = r.field;
    part[3] = r.mass_dx.x; part[4] = r.mass_dx.y; part[5] = r.mass_dx.z;
  }
  return r.work;
}

// The opening half kick and the drift in fixed chunks of kSumChunk particles, each chunk's sums (the dissipative
// forces' work, the displacements' measure since the last neighbour build, the field's work, the sum of m dx) into
// part[kKickParts k ..]: their total is then independent of the thread count and of who kicked the chunk.
void opening_parts(DemSystem& sys, double c, double drift, double* part) {
  const std::size_t n = sys.state().size();
  const std::size_t nc = (n + kSumChunk - 1) / kSumChunk;
  // Each thread kicks the particles of the blocks it starts sweeping from (DemSystem::thread_blocks; it sweeps most
  // of them, taking others' only at the end): with an even split of its own, up to a
  // fifth of the particles moved between the two cores' caches twice a step in a settling bed (13 % of a 1e4 run on
  // two threads). Which thread kicks a chunk changes no result.
  const std::vector<std::size_t>& blocks = sys.thread_blocks(omp_get_max_threads());
  const std::size_t per_block = sys.block_size() / kSumChunk;  // chunks per sweep block
  const bool aligned = sys.block_size() % kSumChunk == 0;
#pragma omp parallel if (n >= kParallelMin)
  {
    const std::size_t nt = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
    const bool same = aligned && blocks.size() == nt + 1;
    const std::size_t c0 = same ? std::min(nc, blocks[t] * per_block) : nc * t / nt;
    const std::size_t c1 = same ? std::min(nc, blocks[t + 1] * per_block) : nc * (t + 1) / nt;
    for (std::size_t k = c0; k < c1; ++k)
      kick_range(sys, c, drift, k * kSumChunk, std::min(n, (k + 1) * kSumChunk), &part[kKickParts * k]);
  }
}

// Books the chunks' sums in chunk order: the dissipated energy and, with a drift, the work of the field and of the
// applied forces over it (at the half-step velocities); returns the displacements' measure for the rebuild test and
// in `moved` the drift's sum of m dx (both for DemSystem::update_neighbors_with).
struct Opening { double max_d2; Vec3 moved; };
Opening book_opening(DemSystem& sys, double c, double drift, const double* part) {
  const std::size_t nc = (sys.state().size() + kSumChunk - 1) / kSumChunk;
  double total = 0, max_d2 = 0, field = 0;
  Vec3 moved{};
  for (std::size_t k = 0; k < nc; ++k) {
    const double* p = part + kKickParts * k;
    total += p[0];
    max_d2 = std::max(max_d2, p[1]);
    field += p[2];
    moved += Vec3{p[3], p[4], p[5]};
  }
  sys.dissipated() -= 0.5 * c * total;
  if (drift != 0) sys.external_work() += field + sys.applied_force_work(drift, sys.state().v.data());
  return {max_d2, moved};
}

// A half kick (and a drift), booked; returns what the rebuild test needs (book_opening).
Opening drift_kick(DemSystem& sys, double c, double drift) {
  const std::size_t nc = (sys.state().size() + kSumChunk - 1) / kSumChunk;
  thread_local std::vector<double> buf;  // the calling thread's; the loop uses a plain pointer
  buf.assign(kKickParts * nc, 0.0);
  opening_parts(sys, c, drift, buf.data());
  return book_opening(sys, c, drift, buf.data());
}

// Positions changed: domain, neighbour lists, then forces with the history advanced over dt; slip losses booked.
// With `closing_kick` > 0 (velocity Verlet without bonds) the closing half kick runs inside the force sweep, block by
// block; with `opening` also the next step's opening kick and drift over next_dt, each chunk's sums into
// opening[kKickParts k ..] as opening_parts() forms them (the blocks are whole chunks).
void new_forces(DemSystem& sys, double dt, const Opening& opened, double closing_kick, double next_dt = 0,
                double* opening = nullptr) {
  sys.apply_domain();
  sys.update_neighbors_with(opened.max_d2, opened.moved);
  if (closing_kick > 0) {
    // The passes kick the block as the sweep hands it over (its own indices from 0). With the next step begun, the
    // damping forces are read by this pass only (the next step's opening kick is in it; settle() reads the forces
    // and torques alone): they need not be kept.
    // The opening drift's displacements need be exact only where they may exceed the rebuild test's limit (the
    // same at the next step's test: no build comes in between).
    const double d2_limit = sys.displacement2_limit();
    auto pass = [&sys, closing_kick, next_dt, opening, d2_limit](std::size_t k0, std::size_t k1,
                                                                 const DemSystem::BlockForces& f) {
      const KickArrays a = kick_arrays(sys, k0, f);
      if (!opening) return DemSystem::BlockPassResult{kick(a, closing_kick, 0.0, 0, k1 - k0).work};
      // both kicks in one pass: the numbers of the closing kick followed by each chunk's opening kick and drift; it
      // vouches for the finiteness of the new x and w (the sweep's check is then skipped)
      const KickSums r = kick_twice(a, closing_kick, 0.5 * next_dt, next_dt, 0, k1 - k0, kSumChunk,
                                    opening + kKickParts * (k0 / kSumChunk), d2_limit);
      return DemSystem::BlockPassResult{r.work, true, r.finite};
    };
    // (the histories updated in place: this evaluation is committed right below)
    const double work = sys.compute_forces(dt, pass, opening == nullptr, true);
    sys.dissipated() += sys.forces().slip;
    sys.commit_history();
    sys.dissipated() -= 0.5 * closing_kick * work;
    return;
  }
  sys.compute_forces(dt);
  sys.dissipated() += sys.forces().slip;
  // A bond that broke at this commit acts no more: the forces of the committed state are recomputed without it
  // (h = 0: the committed histories are not advanced again, and no slip is booked twice).
  if (sys.commit_history() > 0) sys.compute_forces(0.0);
}
}  // namespace

void VelocityVerlet::step(DemSystem& sys, double dt) {
  const double next = promised_;
  promised_ = 0;
  Opening opened;
  if (begun_ > 0) {  // the opening kick and drift ran in the last step's sweep
    if (dt != begun_) throw std::logic_error("velocity Verlet: the step begun by the last one was of another size");
    begun_ = 0;
    opened = book_opening(sys, 0.5 * dt, dt, opening_.data());
  } else {
    opened = drift_kick(sys, 0.5 * dt, dt);
  }
  ++evaluations_;
  if (!sys.has_bonds()) {  // the closing kick fused into the sweep, and the next opening kick where promised
    const bool begin = next > 0 && sys.block_size() % kSumChunk == 0;
    if (begin) opening_.assign(kKickParts * ((sys.state().size() + kSumChunk - 1) / kSumChunk), 0.0);
    new_forces(sys, dt, opened, 0.5 * dt, begin ? next : 0.0, begin ? opening_.data() : nullptr);
    if (begin) begun_ = next;
    return;
  }
  new_forces(sys, dt, opened, 0.0);
  drift_kick(sys, 0.5 * dt, 0.0);
}

void VelocityVerlet::settle(DemSystem& sys) {
  if (begun_ <= 0) return;
  const double dt = begun_;
  begun_ = 0;  // its sums are not booked: undone, the kick and drift never happened
  const std::size_t n = sys.state().size();
  kick_range(sys, 0.0, -dt, 0, n);       // x -= dt v (v + 0 F/m is v)
  kick_range(sys, -0.5 * dt, 0.0, 0, n);  // v -= (dt/2) F/m
}

std::vector<double> VelocityVerlet::save_state() const {
  if (begun_ > 0) throw std::logic_error("velocity Verlet: no checkpoint of a state between two steps");
  return {double(evaluations_)};
}

void VelocityVerlet::restore_state(DemSystem&, const std::vector<double>& s) {
  if (s.size() != 1) throw std::runtime_error("checkpoint: the velocity Verlet state has 1 number");
  evaluations_ = static_cast<std::uint64_t>(s[0]);
}

void Leapfrog::restore_state(DemSystem&, const std::vector<double>& s) {
  if (s.size() != 2) throw std::runtime_error("checkpoint: the leapfrog state has 2 numbers");
  evaluations_ = static_cast<std::uint64_t>(s[0]);
  started_ = s[1] != 0;
}

void Leapfrog::step(DemSystem& sys, double dt) {
  const Opening opened = drift_kick(sys, started_ ? dt : 0.5 * dt, dt);
  started_ = true;
  new_forces(sys, dt, opened, 0.0);
  ++evaluations_;
}

}  // namespace arkdem
