#include "arkdem/analysis/critical_step.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "arkdem/simulator.hpp"

namespace arkdem {

StepTrial try_step(const Scene& scene, const std::string& method, double dt, double horizon, double growth) {
  Scene s = scene;
  s.simulator.integrator.name = method;
  s.simulator.integrator.adaptive = false;
  s.simulator.simulation_step = dt;
  s.simulator.step_fraction_of_recommended.reset();
  s.simulator.end_time = horizon;
  s.simulator.saving_step = horizon;
  s.simulator.energy_balance = true;  // its instability criterion is the energy balance
  StepTrial t;
  t.dt = dt;
  Simulator sim(std::move(s));
  const Energies start = sim.system().energies();
  const double e0 = sim.system().initial_energy();
  const double kinetic0 = start.kinetic_translational + start.kinetic_rotational;
  auto grown = [&]() -> std::optional<Instability> {
    const Energies e = sim.system().energies();
    const double ref = std::max(kinetic0 + std::fabs(e.external_work) + e.dissipated, 1e-300);
    const double excess = e.excess(e0);
    // Kinetic energy against the initial kinetic energy plus the work of the field: a growing mode shows here even
    // when the dissipation it drives keeps the balance (damped contacts).
    const double ke = e.kinetic_translational + e.kinetic_rotational;
    const double ref_k = kinetic0 + std::fabs(e.external_work);
    std::ostringstream o;
    o.precision(4);
    if (excess > growth * ref) {
      o << "energy grew by " << excess << " J, beyond " << growth << " x the perturbation energy " << ref << " J";
    } else if (ref_k > 0 && ke > (1 + growth) * ref_k) {
      o << "kinetic energy grew to " << ke << " J, beyond (1 + " << growth << ") x its initial value plus the work done ("
        << ref_k << " J)";
    } else {
      return std::nullopt;
    }
    return Instability{sim.time(), -1, o.str()};
  };
  while (!sim.finished()) {
    // The step's own checks (non-finite values, overlap), then the growth test. The simulator's general energy check
    // (0.5 x the energy that flowed) is not used: on an unloaded structure the flow is the perturbation itself, and
    // velocity Verlet's bounded energy error exceeds half of it well below its bound (5x at 0.92 of it).
    std::optional<Instability> bad = sim.step();
    if (!bad && (sim.steps_done() % 16 == 0 || sim.finished())) bad = grown();
    if (bad) {
      t.verdict = bad->message();
      return t;
    }
  }
  t.stable = true;
  return t;
}

CriticalStepResult find_critical_step(const Scene& scene, const std::string& method, double dt_guess,
                                      const CriticalStepOptions& o) {
  if (!(dt_guess > 0)) throw std::invalid_argument("the starting step must be > 0");
  const double horizon = o.horizon > 0 ? o.horizon : scene.simulator.end_time;
  CriticalStepResult r;
  r.method = method;
  auto run = [&](double dt) {
    if (r.runs >= o.max_runs)
      throw std::runtime_error(method + ": no critical step within " + std::to_string(o.max_runs) + " runs");
    ++r.runs;
    r.trials.push_back(try_step(scene, method, dt, horizon, o.growth));
    return r.trials.back();
  };
  double lo = 0, hi = 0;
  StepTrial t = run(dt_guess);
  if (t.stable) {
    lo = dt_guess;
    for (double dt = 1.5 * dt_guess;; dt *= 1.5) {
      t = run(dt);
      if (!t.stable) { hi = dt; r.verdict = t.verdict; break; }
      lo = dt;
    }
  } else {
    hi = dt_guess;
    r.verdict = t.verdict;
    for (double dt = dt_guess / 1.5;; dt /= 1.5) {
      if (dt < o.floor * dt_guess) {  // unstable far below the guess: a physical instability, not the method's
        r.dt_critical = 0;
        r.dt_unstable = hi;
        return r;
      }
      t = run(dt);
      if (t.stable) { lo = dt; break; }
      hi = dt;
      r.verdict = t.verdict;
    }
  }
  while (hi - lo > o.precision * lo) {
    const double mid = 0.5 * (lo + hi);
    t = run(mid);
    if (t.stable) lo = mid; else { hi = mid; r.verdict = t.verdict; }
  }
  r.dt_critical = lo;
  r.dt_unstable = hi;
  return r;
}

}  // namespace arkdem

#include <cmath>
#include <limits>

#include "arkdem/analysis/eigen.hpp"
#include "arkdem/integrators/methods.hpp"
#include "arkdem/timestep.hpp"

namespace arkdem {

CriticalStepStudy critical_step_study(const Scene& scene, const std::vector<std::string>& methods,
                                      const CriticalStepOptions& options, const std::function<bool(std::size_t)>& mine) {
  CriticalStepStudy study;
  const TimestepReport ts = recommend_timestep(scene);
  {
    const DemSystem sys{Scene(scene)};
    const EigenReport e = max_frequency(sys);
    study.omega_max = e.omega_max;
    study.eigen_solver = e.solver;
    study.dofs = e.dofs;
  }
  double sqrt_mk = 0;
  {
    bool all_linear = !scene.interactions.empty();
    double kmax = 0, mmin = std::numeric_limits<double>::infinity();
    for (const Interaction& in : scene.interactions) {
      all_linear = all_linear && in.model == ContactModel::Linear;
      kmax = std::max(kmax, in.normal_stiffness);
    }
    for (const Particle& p : scene.particles)
      mmin = std::min(mmin, 4.0 / 3.0 * M_PI * p.radius * p.radius * p.radius * scene.materials[p.material].density);
    if (all_linear && kmax > 0) sqrt_mk = std::sqrt(mmin / kmax);
  }
  study.rows.resize(methods.size());
  for (std::size_t k = 0; k < methods.size(); ++k) {
    CriticalStepRow& row = study.rows[k];
    const std::string& m = methods[k];
    row.bound = (m == "verlet" || m == "leapfrog") ? verlet_stability_bounds().imaginary
                                                   : stability_bounds(load_butcher_table(m)).imaginary;
    row.predicted = study.omega_max > 0 ? row.bound / study.omega_max : 0;
    row.t_rayleigh = ts.t_rayleigh;
    row.t_bond = ts.t_bond;
    row.sqrt_m_over_k = sqrt_mk;
  }
  std::vector<std::string> errors(methods.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (std::size_t k = 0; k < methods.size(); ++k) {
    if (mine && !mine(k)) continue;
    CriticalStepRow& row = study.rows[k];
    // Start below the prediction, so that the bracket is found by stepping up and the bisection is unbiased.
    const double guess = row.predicted > 0 ? 0.9 * row.predicted : 0.1 * ts.t_rayleigh;
    try {
      row.measured = find_critical_step(scene, methods[k], guess, options);
    } catch (const std::exception& e) {
      errors[k] = e.what();
    }
  }
  for (const std::string& e : errors)
    if (!e.empty()) throw std::runtime_error(e);
  return study;
}

}  // namespace arkdem
