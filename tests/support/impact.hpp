// Measures one impact by stepping the simulator: contact start/end (overlap zero crossings, interpolated
// between steps), peak overlap, peak contact force and the velocities after separation.
#pragma once
#include <cmath>
#include <functional>

#include "arkdem/simulator.hpp"

namespace arkdem::test {

// Hertz normal impact (Johnson 1985, sec. 11.4; Chung & Ooi 2011 tests 1-2):
//   d_max = (15 m* v^2 / (16 E* sqrt(R*)))^{2/5},  F_max = 4/3 E* sqrt(R*) d_max^{3/2},
//   t_c = (4/5) B(2/5, 1/2) d_max / v = 2.9432 d_max / v.   v is the relative normal speed.
struct Hertz {
  double e_star, r_eff, m_eff, v;
  double d_max() const { return std::pow(15 * m_eff * v * v / (16 * e_star * std::sqrt(r_eff)), 0.4); }
  double f_max() const { return 4.0 / 3.0 * e_star * std::sqrt(r_eff) * std::pow(d_max(), 1.5); }
  double t_c() const { return 0.8 * std::tgamma(0.4) * std::tgamma(0.5) / std::tgamma(0.9) * d_max() / v; }
};

inline double sphere_mass(double r, double rho) { return 4.0 / 3.0 * M_PI * r * r * r * rho; }

struct ImpactRecord {
  double t_start = -1, t_end = -1, max_overlap = 0, max_force = 0;
  double duration() const { return t_end - t_start; }
};

// `overlap` returns the current overlap of the contact; `force` the magnitude of the contact force on body 0.
inline ImpactRecord measure_impact(Simulator& sim, const std::function<double(const DemSystem&)>& overlap,
                                   const std::function<double(const DemSystem&)>& force) {
  ImpactRecord rec;
  double d_prev = overlap(sim.system()), t_prev = sim.time();
  while (!sim.finished()) {
    if (auto bad = sim.step()) throw std::runtime_error(bad->message());
    const double d = overlap(sim.system()), t = sim.time();
    if (d_prev <= 0 && d > 0 && rec.t_start < 0) rec.t_start = t_prev + (t - t_prev) * (-d_prev) / (d - d_prev);
    if (d_prev > 0 && d <= 0 && rec.t_start >= 0 && rec.t_end < 0) rec.t_end = t_prev + (t - t_prev) * d_prev / (d_prev - d);
    if (d > rec.max_overlap) rec.max_overlap = d;
    if (d > 0) rec.max_force = std::max(rec.max_force, force(sim.system()));
    d_prev = d;
    t_prev = t;
  }
  return rec;
}

}  // namespace arkdem::test
