// Measures one impact by stepping the simulator: contact start/end (overlap zero crossings, interpolated
// between steps), peak overlap, peak contact force and the velocities after separation.
#pragma once
#include <functional>

#include "arkdem/simulator.hpp"

namespace arkdem::test {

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
