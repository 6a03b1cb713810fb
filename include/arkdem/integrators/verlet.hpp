// Velocity Verlet (kick-drift-kick; forces from positions at t+dt and half-step velocities) and MUSEN's
// leapfrog (an initial half kick, then kick-drift: v += a dt; x += v dt).
#pragma once
#include "arkdem/integrators/integrator.hpp"

namespace arkdem {

class VelocityVerlet final : public Integrator {
 public:
  void step(DemSystem& sys, double dt) override;
  const MethodInfo& info() const override;
};

class Leapfrog final : public Integrator {
 public:
  void step(DemSystem& sys, double dt) override;
  const MethodInfo& info() const override;
  bool velocities_synchronous() const override { return false; }

 private:
  bool started_ = false;
};

}  // namespace arkdem
