#include "arkdem/integrators/verlet.hpp"

#include <stdexcept>


#include "arkdem/parallel.hpp"
#include "arkdem/rhs.hpp"

namespace arkdem {

namespace {
// v += c F/m and w += c M/I for active particles, then optionally drift x += dt v. The work of the dissipative
// forces over the kick, c F_d . (v_old + v_new) / 2, is exactly the kinetic energy they removed; it is booked
// as dissipated energy, so the energy balance of a run closes up to the integrator's own error.
void kick(DemSystem& sys, double c, double drift) {
  State& s = sys.state();
  const ParticleProps& p = sys.props();
  const ForceOutput& f = sys.forces();
  const bool rot = s.has_rotation();
  const double work = chunked_sum(s.size(), [&](std::size_t i) {
    if (!s.active[i]) return 0.0;
    const Vec3 v_old = s.v[i];
    s.v[i] += (c * p.inv_mass[i]) * f.force[i];
    double wk = dot(f.damping_force[i], v_old + s.v[i]);
    if (rot) {
      const Vec3 w_old = s.w[i];
      s.w[i] += (c * p.inv_inertia[i]) * f.torque[i];
      wk += dot(f.damping_torque[i], w_old + s.w[i]);
    }
    if (drift != 0) s.x[i] += drift * s.v[i];
    return wk;
  });
  sys.dissipated() -= 0.5 * c * work;
}
// Positions changed: domain, neighbour lists, then forces with the history advanced over dt; slip losses booked.
void new_forces(DemSystem& sys, double dt) {
  sys.apply_domain();
  sys.update_neighbors();
  sys.compute_forces(dt);
  sys.dissipated() += sys.forces().slip;
  // A bond that broke at this commit acts no more: the forces of the committed state are recomputed without it
  // (h = 0: the committed histories are not advanced again, and no slip is booked twice).
  if (sys.commit_history() > 0) sys.compute_forces(0.0);
}
}  // namespace

void VelocityVerlet::step(DemSystem& sys, double dt) {
  kick(sys, 0.5 * dt, dt);
  new_forces(sys, dt);
  ++evaluations_;
  kick(sys, 0.5 * dt, 0.0);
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
  kick(sys, started_ ? dt : 0.5 * dt, dt);
  started_ = true;
  new_forces(sys, dt);
  ++evaluations_;
}

}  // namespace arkdem
