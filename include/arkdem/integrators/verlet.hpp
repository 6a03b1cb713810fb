// Velocity Verlet (kick-drift-kick; forces from positions at t+dt and half-step velocities) and MUSEN's
// leapfrog (an initial half kick, then kick-drift: v += a dt; x += v dt).
#pragma once
#include "arkdem/integrators/integrator.hpp"

namespace arkdem {

class VelocityVerlet final : public Integrator {
 public:
  void step(DemSystem& sys, double dt) override;
  std::string name() const override { return "verlet"; }
  std::uint64_t force_evaluations() const override { return evaluations_; }
  std::vector<double> save_state() const override { return {double(evaluations_)}; }
  void restore_state(DemSystem&, const std::vector<double>& s) override;

 private:
  std::uint64_t evaluations_ = 1;  // the initial one, done by DemSystem
};

class Leapfrog final : public Integrator {
 public:
  void step(DemSystem& sys, double dt) override;
  std::string name() const override { return "leapfrog"; }
  std::uint64_t force_evaluations() const override { return evaluations_; }
  std::vector<double> save_state() const override { return {double(evaluations_), started_ ? 1.0 : 0.0}; }
  void restore_state(DemSystem&, const std::vector<double>& s) override;

 private:
  bool started_ = false;
  std::uint64_t evaluations_ = 1;
};

}  // namespace arkdem
