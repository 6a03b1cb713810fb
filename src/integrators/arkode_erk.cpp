#include "arkdem/integrators/arkode_erk.hpp"

#include <arkode/arkode_erkstep.h>
#include <nvector/nvector_serial.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "arkdem/integrators/nvector_dem.hpp"
#include "arkdem/parallel.hpp"

namespace arkdem {

namespace {
// ARKODE's own messages go here instead of stderr; the last one is added to the failure we report.
thread_local std::string g_last_arkode_message;
extern "C" void arkode_error_handler(int, const char* module, const char* function, char* msg, void*) {
  g_last_arkode_message = std::string(module ? module : "") + "::" + (function ? function : "") + ": " + (msg ? msg : "");
}

void check_flag(int flag, const char* what) {
  if (flag < 0) {
    char* name = ERKStepGetReturnFlagName(flag);
    std::string msg = std::string("ARKODE ") + what + " failed: " + (name ? name : std::to_string(flag));
    std::free(name);
    if (!g_last_arkode_message.empty()) msg += " (" + g_last_arkode_message + ")";
    g_last_arkode_message.clear();
    throw IntegratorFailure(msg);
  }
}
}  // namespace

ArkodeErk::ArkodeErk(DemSystem& sys, const IntegratorSettings& settings, double dt)
    : sys_(sys), settings_(settings), table_(load_butcher_table(settings.name)), dt_(dt) {
  rot_ = sys.rotation();
  hist_ = sys.history();
  if (SUNContext_Create(nullptr, &ctx_) != 0) throw IntegratorFailure("SUNContext_Create failed");
  layout();
  sys.request_dissipation_rate();
  sys.compute_forces(sys.view(), 0.0);  // the initial forces again, now with the dissipation rate
  power_prev_ = sys.forces().power;
  create(0.0);
  // The forces of the initial state (computed by DemSystem) serve the first stage of the first step.
  cache_t_ = 0.0;
  cache_valid_ = true;
}

ArkodeErk::~ArkodeErk() {
  if (mem_) ERKStepFree(&mem_);
  if (y_) N_VDestroy(y_);
  if (ctx_) SUNContext_Free(&ctx_);
}

void ArkodeErk::layout() {
  n_ = sys_.state().size();
  np_ = hist_ ? sys_.pairs().size() : 0;
  nw_ = hist_ ? sys_.wall_pairs().size() : 0;
  off_v_ = 3 * n_;
  off_w_ = 6 * n_;
  off_ph_ = off_w_ + (rot_ ? 3 * n_ : 0);
  off_wh_ = off_ph_ + 3 * np_;
  nb_ = sys_.bond_params().size();
  off_b_ = off_wh_ + 3 * nw_;
  length_ = off_b_ + kBondDoubles * nb_;
}

N_Vector ArkodeErk::new_vector() const {
  const sunindextype len = static_cast<sunindextype>(length_);
  N_Vector v = settings_.nvector == "serial" ? N_VNew_Serial(len, ctx_) : make_dem_vector(len, ctx_);
  if (!v) throw IntegratorFailure("cannot allocate the ARKODE state vector");
  return v;
}

void ArkodeErk::pack(double* y) const {
  const State& s = sys_.state();
  std::memcpy(y, s.x.data(), sizeof(Vec3) * n_);
  std::memcpy(y + off_v_, s.v.data(), sizeof(Vec3) * n_);
  if (rot_) std::memcpy(y + off_w_, s.w.data(), sizeof(Vec3) * n_);
  if (hist_) {
    if (np_) std::memcpy(y + off_ph_, sys_.pair_history().data(), sizeof(Vec3) * np_);
    if (nw_) std::memcpy(y + off_wh_, sys_.wall_history().data(), sizeof(Vec3) * nw_);
  }
  if (nb_) std::memcpy(y + off_b_, sys_.bond_state().data(), sizeof(BondState) * nb_);
}

void ArkodeErk::unpack(const double* y) {
  State& s = sys_.state();
  std::memcpy(static_cast<void*>(s.x.data()), y, sizeof(Vec3) * n_);
  std::memcpy(static_cast<void*>(s.v.data()), y + off_v_, sizeof(Vec3) * n_);
  if (rot_) std::memcpy(static_cast<void*>(s.w.data()), y + off_w_, sizeof(Vec3) * n_);
  if (hist_) {
    if (np_) std::memcpy(static_cast<void*>(sys_.pair_history().data()), y + off_ph_, sizeof(Vec3) * np_);
    if (nw_) std::memcpy(static_cast<void*>(sys_.wall_history().data()), y + off_wh_, sizeof(Vec3) * nw_);
  }
  if (nb_) std::memcpy(static_cast<void*>(sys_.bond_state().data()), y + off_b_, sizeof(BondState) * nb_);
}

void ArkodeErk::create(double t0) {
  y_ = new_vector();
  pack(N_VGetArrayPointer(y_));
  mem_ = ERKStepCreate(rhs_callback, t0, y_, ctx_);
  if (!mem_) throw IntegratorFailure("ERKStepCreate failed");
  check_flag(ERKStepSetUserData(mem_, this), "SetUserData");
  check_flag(ERKStepSetErrHandlerFn(mem_, arkode_error_handler, nullptr), "SetErrHandlerFn");
  std::vector<double> d = table_.d;
  ARKodeButcherTable B = ARKodeButcherTable_Create(table_.stages, table_.order, table_.embedded_order,
                                                   const_cast<double*>(table_.c.data()),
                                                   const_cast<double*>(table_.A.data()),
                                                   const_cast<double*>(table_.b.data()), d.empty() ? nullptr : d.data());
  if (!B) throw IntegratorFailure("ARKodeButcherTable_Create failed for " + table_.name);
  const int flag = ERKStepSetTable(mem_, B);
  ARKodeButcherTable_Free(B);
  check_flag(flag, "SetTable");
  check_flag(ERKStepSetPostprocessStepFn(mem_, post_callback), "SetPostprocessStepFn");
  check_flag(ERKStepSetMaxNumSteps(mem_, 1000000), "SetMaxNumSteps");
  if (settings_.adaptive) {
    check_flag(ERKStepSStolerances(mem_, settings_.rtol, settings_.atol), "SStolerances");
    if (settings_.min_step) check_flag(ERKStepSetMinStep(mem_, *settings_.min_step), "SetMinStep");
    if (settings_.max_step) check_flag(ERKStepSetMaxStep(mem_, *settings_.max_step), "SetMaxStep");
    // The initial step is ARKODE's own estimate; internal steps never cross the simulator's step (stop time).
  } else {
    h_fixed_ = dt_;
    check_flag(ERKStepSetFixedStep(mem_, dt_), "SetFixedStep");
  }
  t_ = t0;
  t_prev_ = t0;
}

StateView ArkodeErk::view_of(const double* y) const {
  const Vec3* base = reinterpret_cast<const Vec3*>(y);
  StateView v;
  v.x = base;
  v.v = reinterpret_cast<const Vec3*>(y + off_v_);
  v.w = rot_ ? reinterpret_cast<const Vec3*>(y + off_w_) : nullptr;
  static const Vec3 none{};
  v.pair_hist = hist_ && np_ ? reinterpret_cast<const Vec3*>(y + off_ph_) : &none;
  v.wall_hist = hist_ && nw_ ? reinterpret_cast<const Vec3*>(y + off_wh_) : &none;
  if (!hist_) {  // frictionless: the kernels never read history, but keep valid pointers of the right length
    v.pair_hist = sys_.pair_history().data();
    v.wall_hist = sys_.wall_history().data();
  }
  v.bonds = nb_ ? reinterpret_cast<const BondState*>(y + off_b_) : sys_.bond_state().data();
  return v;
}

bool ArkodeErk::derivative(const double* y, double* ydot) const {
  const ForceOutput& f = sys_.forces();
  const ParticleProps& p = sys_.props();
  const auto& act = sys_.state().active;
  const Vec3* v = reinterpret_cast<const Vec3*>(y + off_v_);
  Vec3* dx = reinterpret_cast<Vec3*>(ydot);
  Vec3* dv = reinterpret_cast<Vec3*>(ydot + off_v_);
  Vec3* dw = rot_ ? reinterpret_cast<Vec3*>(ydot + off_w_) : nullptr;
  const std::size_t n = n_;
  int finite = 1;
#pragma omp parallel for schedule(static) reduction(min : finite) if (n >= kParallelMin)
  for (std::size_t i = 0; i < n; ++i) {
    if (act[i]) {
      dx[i] = v[i];
      dv[i] = p.inv_mass[i] * f.force[i];
      if (dw) dw[i] = p.inv_inertia[i] * f.torque[i];
      // Forces and torques carry every non-finite value of the state into the rates (positions through the
      // geometry, velocities through damping and v itself).
      if (!isfinite(dv[i]) || !isfinite(v[i]) || (dw && !isfinite(dw[i]))) finite = 0;
    } else {
      dx[i] = {};
      dv[i] = {};
      if (dw) dw[i] = {};
    }
  }
  if (hist_) {
    if (np_) std::memcpy(ydot + off_ph_, f.pair_rate.data(), sizeof(Vec3) * np_);
    if (nw_) std::memcpy(ydot + off_wh_, f.wall_rate.data(), sizeof(Vec3) * nw_);
  }
  if (nb_) std::memcpy(ydot + off_b_, f.bond_rate.data(), sizeof(BondState) * nb_);
  return finite != 0;
}

int ArkodeErk::rhs_callback(double t, N_Vector y, N_Vector ydot, void* self) {
  try {
    return static_cast<ArkodeErk*>(self)->rhs(t, y, ydot);
  } catch (...) {
    return -1;  // no C++ exception crosses into ARKODE
  }
}

int ArkodeErk::post_callback(double t, N_Vector y, void* self) {
  try {
    return static_cast<ArkodeErk*>(self)->post(t, y);
  } catch (...) {
    return -1;
  }
}

int ArkodeErk::rhs(double t, N_Vector yv, N_Vector ydotv) {
  const double* y = N_VGetArrayPointer(yv);
  double* ydot = N_VGetArrayPointer(ydotv);
  // First stage of a step: ERKStep evaluates f at (t_n, y_n), the state post() has just evaluated, and no other
  // evaluation happens in between, so the rates come from the force output as it stands. (A rejected adaptive
  // step retries from the same (t_n, y_n).) Keyed by t; every change of the state between steps clears it.
  if (cache_valid_ && t == cache_t_) {
#ifndef NDEBUG
    sys_.compute_forces(view_of(y), 0.0);  // debug builds recompute instead: a test difference would expose a miss
#endif
    return derivative(y, ydot) ? 0 : -1;
  }
  cache_valid_ = false;
  sys_.compute_forces(view_of(y), 0.0);
  ++evaluations_;
  if (!derivative(y, ydot)) return -1;  // fatal: non-finite values
  const ForceOutput& f = sys_.forces();
  // Recoverable: an overlap beyond the instability bound; in adaptive mode ARKODE retries with a smaller step.
  // (SUNDIALS 6.4.1's ERKStep does not retry after a positive return: it stops with ARK_UNREC_RHSFUNC_ERR, which
  // the simulator reports as an instability. Later SUNDIALS versions retry with a smaller step.)
  if (settings_.adaptive && f.max_overlap_ratio > sys_.scene().simulator.instability.max_overlap_fraction) return 1;
  return 0;
}

int ArkodeErk::post(double t, N_Vector yv) {
  double* y = N_VGetArrayPointer(yv);
  sys_.compute_forces(view_of(y), 0.0);
  ++evaluations_;
  if (hist_) {
    // Commit: the histories rotated into the tangent plane and limited by Coulomb.
    const ForceOutput& f = sys_.forces();
    if (np_) std::memcpy(y + off_ph_, f.pair_history.data(), sizeof(Vec3) * np_);
    if (nw_) std::memcpy(y + off_wh_, f.wall_history.data(), sizeof(Vec3) * nw_);
    if (f.shortened > 0) {  // the limit changed a spring: forces of the committed state differ
      sys_.compute_forces(view_of(y), 0.0);
      ++evaluations_;
    }
  }
  if (nb_) {
    // Commit the bonds: states rotated with their axes; overloaded bonds break (their force leaves the state).
    std::memcpy(y + off_b_, sys_.forces().bond_state.data(), sizeof(BondState) * nb_);
    std::memcpy(static_cast<void*>(sys_.bond_state().data()), y + off_b_, sizeof(BondState) * nb_);
    if (sys_.commit_bonds() > 0) {
      sys_.compute_forces(view_of(y), 0.0);
      ++evaluations_;
    }
  }
  // Dissipation: trapezoid of the dissipation rate over the step.
  const double h = t - t_prev_;
  const double p = sys_.forces().power;
  sys_.dissipated() += 0.5 * h * (power_prev_ + p);
  power_prev_ = p;
  t_prev_ = t;
  // The force output now describes (t, y): it serves the next step's first stage.
  cache_t_ = t;
  cache_valid_ = true;
  return 0;
}

void ArkodeErk::step(DemSystem& sys, double dt) {
  const double t_end = t_ + dt;
  if (!settings_.adaptive && dt != h_fixed_) {
    h_fixed_ = dt;
    check_flag(ERKStepSetFixedStep(mem_, dt), "SetFixedStep");
  }
  check_flag(ERKStepSetStopTime(mem_, t_end), "SetStopTime");
  double t_ret = t_;
  check_flag(ERKStepEvolve(mem_, t_end, y_, &t_ret, ARK_NORMAL), "Evolve");
  t_ = t_end;
  {  // the work of the field and the applied forces over the step, from the displacement (before any wrap)
    const Vec3* x_new = reinterpret_cast<const Vec3*>(N_VGetArrayPointer(y_));
    const Vec3* x_old = sys.state().x.data();
    const auto& act = sys.state().active;
    sys.external_work() += chunked_sum(n_, [&](std::size_t i) { return act[i] ? sys.field_work(i, x_new[i] - x_old[i]) : 0.0; }) +
                           sys.applied_force_work(x_old, x_new);
  }
  unpack(N_VGetArrayPointer(y_));
  // Between steps: the domain and the contact set. Either change invalidates the cached first stage.
  const std::size_t left = sys.apply_domain();
  const std::size_t rebuilds = sys.rebuilds();
  sys.update_neighbors();
  if (sys.rebuilds() != rebuilds) {
    layout();
    N_Vector y_new = new_vector();
    pack(N_VGetArrayPointer(y_new));
    check_flag(ERKStepResize(mem_, y_new, 1.0, t_, nullptr, nullptr), "Resize");
    N_VDestroy(y_);
    y_ = y_new;
  }
  if (left || sys.rebuilds() != rebuilds) {
    cache_valid_ = false;
    sys.compute_forces(sys.view(), 0.0);  // forces of the final state for the checks and energies
    ++evaluations_;
    power_prev_ = sys.forces().power;
  }
}

std::uint64_t ArkodeErk::rejected_steps() const {
  long attempts = 0, steps = 0;
  ERKStepGetNumStepAttempts(mem_, &attempts);
  ERKStepGetNumSteps(mem_, &steps);
  return rejected_before_ + static_cast<std::uint64_t>(attempts - steps);
}

std::vector<double> ArkodeErk::save_state() const {
  double h_last = 0;
  ERKStepGetLastStep(mem_, &h_last);
  return {double(evaluations_), double(rejected_steps()), t_, t_prev_, power_prev_, h_last};
}

void ArkodeErk::restore_state(DemSystem& sys, const std::vector<double>& s) {
  if (s.size() != 6) throw std::runtime_error("checkpoint: the ARKODE state has 6 numbers");
  if (&sys != &sys_) throw std::logic_error("ArkodeErk::restore_state: another system");
  if (mem_) ERKStepFree(&mem_);
  if (y_) N_VDestroy(y_);
  mem_ = nullptr;
  y_ = nullptr;
  layout();
  create(s[2]);
  evaluations_ = static_cast<std::uint64_t>(s[0]);
  rejected_before_ = static_cast<std::uint64_t>(s[1]);
  t_prev_ = s[3];
  power_prev_ = s[4];
  // The adaptive controller restarts from the last accepted step (its error history is not restored).
  if (settings_.adaptive && s[5] > 0) check_flag(ERKStepSetInitStep(mem_, s[5]), "SetInitStep");
  cache_t_ = t_;
  cache_valid_ = true;
}

}  // namespace arkdem
