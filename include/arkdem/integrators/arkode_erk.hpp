// The DEM right-hand side as a SUNDIALS ARKODE ERKStep problem: every explicit Runge-Kutta table, fixed step or
// adaptive, on the same force kernels as velocity Verlet (DemSystem::compute_forces on a state view).
//
//   y = [ x (3N) | v (3N) | w (3N, only with rotation) | tangential histories (3P pairs + 3W wall pairs, only with
//         friction) ],   y' = [ v | F/m | M/I | v_t ]      (inactive particles and open contacts: zero rates)
//
// History is part of y (its rate is the relative tangential velocity), so no stage ever writes committed
// history. After each accepted step the post-processing function commits it: rotates it into the tangent plane and
// applies the Coulomb limit (a projection, as in the Verlet loop). That function also evaluates f at the new
// state; the force output it leaves serves the next step's first stage (ERKStep evaluates that stage at the same
// (t_n, y_n) and nothing is evaluated in between), which also works around the 6.4.1 FSAL bug: with a post-processing function registered, ERKStep recomputes the first
// stage instead of reusing the last one of a table that only looks FSAL (c_s = 1).
// The contact set changes only between steps of the simulator loop: after a neighbour rebuild y is resized
// (ERKStepResize) to the new number of candidate pairs, histories following their pairs.
#pragma once
#include <sundials/sundials_context.h>
#include <sundials/sundials_nvector.h>

#include <vector>

#include "arkdem/integrators/integrator.hpp"
#include "arkdem/integrators/methods.hpp"
#include "arkdem/rhs.hpp"

namespace arkdem {

class ArkodeErk final : public Integrator {
 public:
  ArkodeErk(DemSystem& sys, const IntegratorSettings& settings, double dt);
  ~ArkodeErk() override;
  ArkodeErk(const ArkodeErk&) = delete;
  ArkodeErk& operator=(const ArkodeErk&) = delete;

  void step(DemSystem& sys, double dt) override;
  std::string name() const override { return settings_.name; }
  std::uint64_t force_evaluations() const override { return evaluations_; }
  std::uint64_t rejected_steps() const override;
  // evaluations, rejected steps, t, t of the last commit, dissipation rate there, last step size (adaptive)
  std::vector<double> save_state() const override;
  // Recreates the ERKStep problem at the saved time on the restored system; the first stage is served by the
  // restored force output, as it is by the post-step evaluation in an uninterrupted run.
  void restore_state(DemSystem& sys, const std::vector<double>& state) override;
  const ButcherTable& table() const { return table_; }

 private:
  static int rhs_callback(double t, N_Vector y, N_Vector ydot, void* self);
  static int post_callback(double t, N_Vector y, void* self);
  int rhs(double t, N_Vector y, N_Vector ydot);
  int post(double t, N_Vector y);
  StateView view_of(const double* y) const;
  // Rates from the force output of the last evaluation; false if any is not finite.
  bool derivative(const double* y, double* ydot) const;
  void layout();
  N_Vector new_vector() const;
  void pack(double* y) const;
  void unpack(const double* y);
  void create(double t0);

  DemSystem& sys_;
  IntegratorSettings settings_;
  ButcherTable table_;
  double dt_;
  SUNContext ctx_ = nullptr;
  void* mem_ = nullptr;
  N_Vector y_ = nullptr;
  std::size_t n_ = 0, np_ = 0, nw_ = 0, length_ = 0;
  std::size_t off_v_ = 0, off_w_ = 0, off_ph_ = 0, off_wh_ = 0, off_b_ = 0, nb_ = 0;
  static constexpr std::size_t kBondDoubles = sizeof(BondState) / sizeof(double);
  bool rot_ = false, hist_ = false;
  double t_ = 0, h_fixed_ = 0;
  std::uint64_t evaluations_ = 1;
  std::uint64_t rejected_before_ = 0;  // rejected steps of earlier ERKStep problems (a continued run)
  // first stage served by the post-step evaluation (see rhs())
  double cache_t_ = 0;
  bool cache_valid_ = false;
  // dissipation: trapezoid of the per-particle dissipation rate over each accepted step
  double power_prev_ = 0;
  double t_prev_ = 0;
};

}  // namespace arkdem
