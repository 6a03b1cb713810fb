// The integrator interface: a thin driver that advances a DemSystem by one step. The simulator loop
// (saving, end time, domain, instability checks) is the same for every integrator.
#pragma once
#include <memory>
#include <string>
#include <vector>

namespace arkdem {

class DemSystem;

struct MethodInfo {
  std::string name;
  int order;
  int force_evaluations_per_step;
  std::string description;
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  // Advances the system from t to t + dt. Forces of the current state are valid on entry and on exit.
  virtual void step(DemSystem& sys, double dt) = 0;
  virtual const MethodInfo& info() const = 0;
  // Velocities held by the state are at t (false for leapfrog: they lag half a step).
  virtual bool velocities_synchronous() const { return true; }
};

std::unique_ptr<Integrator> make_integrator(const std::string& name);
const std::vector<MethodInfo>& builtin_methods();

}  // namespace arkdem
