// The integrator interface: a thin driver that advances a DemSystem by one step of the simulator loop. The loop
// (saving, end time, domain, instability checks) is the same for every integrator.
#pragma once
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "arkdem/scene.hpp"

namespace arkdem {

class DemSystem;

// Thrown by an integrator (outside any C callback) when it cannot complete a step; the simulator reports it as an
// instability with this message.
class IntegratorFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  // Advances the system from t to t + dt. On return the state, the committed histories and the force output
  // describe t + dt (forces of the final state, as the instability checks and energies need).
  virtual void step(DemSystem& sys, double dt) = 0;
  // A promise for the next step() only: nothing reads the state between it and the step after it, which advances
  // by `next_dt` (0: no promise). An integrator may then begin the step after it inside it (velocity Verlet: the
  // next opening kick and drift in the force sweep, block by block, while each block's data is in cache); the state
  // between the two is then mid-step (in_step()) and only the force output may be read. The trajectory and the
  // energies are bitwise those without the promise.
  virtual void promise_next(double next_dt) { (void)next_dt; }
  // Whether the state is mid-step (the last step began the next); settle() brings it back to the end of the last
  // step, to rounding (the report of an instability found by that step's checks).
  virtual bool in_step() const { return false; }
  virtual void settle(DemSystem& sys) { (void)sys; }
  virtual std::string name() const = 0;
  // Force (right-hand-side) evaluations actually computed so far, and rejected steps (adaptive ARKODE).
  virtual std::uint64_t force_evaluations() const = 0;
  virtual std::uint64_t rejected_steps() const { return 0; }
  // The integrator's own state for a checkpoint (counters, ARKODE's time and step), and restoring it after the
  // system was restored from the same checkpoint: the next step is then exactly the uninterrupted run's.
  virtual std::vector<double> save_state() const = 0;
  virtual void restore_state(DemSystem& sys, const std::vector<double>& state) = 0;
};

// Builds the integrator named in `settings` for `sys` (whose forces of the initial state are computed).
std::unique_ptr<Integrator> make_integrator(const IntegratorSettings& settings, DemSystem& sys, double dt);

}  // namespace arkdem
