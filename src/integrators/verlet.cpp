#include "arkdem/integrators/verlet.hpp"

#include <stdexcept>

#include "arkdem/rhs.hpp"

namespace arkdem {

namespace {
// v += c F/m and w += c M/I for active particles; optionally drift x += dt v afterwards.
void kick(DemSystem& sys, double c, double drift) {
  State& s = sys.state();
  const ParticleProps& p = sys.props();
  const ForceOutput& f = sys.forces();
  const std::size_t n = s.size();
  const bool rot = s.has_rotation();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!s.active[i]) continue;
    s.v[i] += (c * p.inv_mass[i]) * f.force[i];
    if (rot) s.w[i] += (c * p.inv_inertia[i]) * f.torque[i];
    if (drift != 0) s.x[i] += drift * s.v[i];
  }
}
void account_dissipation(DemSystem& sys, double dt) {
  const std::size_t n = sys.state().size();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) sys.accumulate_dissipation(i, dt);
}
// Positions changed: domain, neighbour lists, then forces with the history advanced over dt.
void new_forces(DemSystem& sys, double dt) {
  sys.apply_domain();
  sys.update_neighbors();
  sys.compute_forces(dt);
  sys.commit_history();
  account_dissipation(sys, dt);
}
}  // namespace

void VelocityVerlet::step(DemSystem& sys, double dt) {
  kick(sys, 0.5 * dt, dt);
  new_forces(sys, dt);
  kick(sys, 0.5 * dt, 0.0);
}

const MethodInfo& VelocityVerlet::info() const {
  static const MethodInfo m{"verlet", 2, 1, "velocity Verlet (kick-drift-kick), the default"};
  return m;
}

void Leapfrog::step(DemSystem& sys, double dt) {
  kick(sys, started_ ? dt : 0.5 * dt, dt);
  started_ = true;
  new_forces(sys, dt);
}

const MethodInfo& Leapfrog::info() const {
  static const MethodInfo m{"leapfrog", 2, 1, "MUSEN's leapfrog: initial half kick, then v += a dt; x += v dt (v lags x by dt/2)"};
  return m;
}

const std::vector<MethodInfo>& builtin_methods() {
  static const std::vector<MethodInfo> all{VelocityVerlet().info(), Leapfrog().info()};
  return all;
}

std::unique_ptr<Integrator> make_integrator(const std::string& name) {
  if (name == "verlet") return std::make_unique<VelocityVerlet>();
  if (name == "leapfrog") return std::make_unique<Leapfrog>();
  throw std::invalid_argument("unknown integrator '" + name + "'");
}

}  // namespace arkdem
