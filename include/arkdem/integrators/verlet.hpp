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
  std::vector<double> save_state() const override;
  void restore_state(DemSystem&, const std::vector<double>& s) override;
  // Without bonds, a promised next step's opening half kick and drift run in the force sweep, after each block's
  // closing kick (a block's particles are read by no later block of the sweep: DemSystem::sweep); its sums are
  // booked when that step starts, in the order of an opening kick of its own.
  void promise_next(double next_dt) override { promised_ = next_dt; }
  bool in_step() const override { return begun_ > 0; }
  void settle(DemSystem& sys) override;

 private:
  std::uint64_t evaluations_ = 1;  // the initial one, done by DemSystem
  double promised_ = 0;            // promise_next() for the coming step
  double begun_ = 0;               // the step begun by the last one (its dt), 0 if none
  std::vector<double> opening_;    // its opening kick's sums per chunk of kSumChunk particles (work, max d2, field)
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
