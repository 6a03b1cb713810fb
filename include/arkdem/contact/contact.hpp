// One contact, all sub-laws in turn: geometry -> normal (Hertz or linear) -> normal damping ->
// tangential spring + Coulomb -> rolling. Written once; the force loop and every integrator use it.
#pragma once
#include "arkdem/contact/damping.hpp"
#include "arkdem/contact/geometry.hpp"
#include "arkdem/contact/hertz.hpp"
#include "arkdem/contact/linear.hpp"
#include "arkdem/contact/pair_params.hpp"
#include "arkdem/contact/rolling.hpp"
#include "arkdem/contact/tangential.hpp"

namespace arkdem {

// The normal law chosen per pair from its parameters: for scenes that mix models (one-model scenes dispatch once
// per sweep instead), and for callers outside the sweep (the eigenvalue estimate, breakage bookkeeping).
struct MixedNormal {
  static NormalResult eval(const PairParams& p, double overlap, double r_eff) {
    return p.model == ContactModel::Linear ? LinearNormal::eval(p, overlap, r_eff)
                                           : HertzNormal::eval(p, overlap, r_eff);
  }
};

template <class T>
struct ContactResultT {
  Vec3T<T> force;       // on i (j gets -force)
  Vec3T<T> torque_i, torque_j;
  Vec3T<T> history;     // new tangential history
  T f_normal;           // total normal force (elastic + damping)
  T energy;             // elastic (normal + tangential spring)
  Vec3T<T> damping_force;                      // dissipative part of `force` (viscous), on i
  Vec3T<T> damping_torque_i, damping_torque_j;  // dissipative torques (tangential damping, rolling resistance)
  T slip_loss;          // J, this evaluation (history advanced over h)
  T slip_power;         // W, frictional dissipation rate while sliding (RK formulation, h = 0)
  Mask<T> shortened;    // the Coulomb limit shortened the spring
};
using ContactResult = ContactResultT<double>;

// T = double: one contact; T = a pack: one contact per lane, each lane exactly as the scalar evaluation.
template <class NormalLaw, bool Rotation, class T>
ARKDEM_INLINE ContactResultT<T> evaluate_contact(const PairParams& p, const ContactGeometryT<T>& g,
                                                                 const Vec3T<T>& xi_old, double h) {
  ContactResultT<T> r;  // vectors start at zero; the numbers only some branches set are zeroed here (a `{}` of the
  r.slip_loss = r.slip_power = T{};  // whole struct compiled to a memset, measured at 7 % of the vector kernel)
  r.shortened = Mask<T>{};
  const NormalResultT<T> nr = NormalLaw::eval(p, g.overlap, g.r_eff);
  const T c_n = damping_coefficient(p.gamma, g.m_eff, nr.stiffness);
  T f_damp = -(c_n * g.v_n);
  if (p.tensile_cutoff) f_damp = select(nr.force + f_damp < 0, -nr.force, f_damp);  // never pull
  r.f_normal = nr.force + f_damp;
  r.force = r.f_normal * g.n;
  r.energy = nr.energy;
  r.damping_force = f_damp * g.n;
  if constexpr (Rotation) {
    if (p.tangential()) {
      const TangentialResultT<T> t = tangential_force(g, xi_old, h, nr.k_t, c_n * p.tangential_damping, p.mu_s,
                                                       r.f_normal);
      r.force += t.force;
      r.history = t.history;
      r.energy += t.energy;
      r.slip_loss = t.slip_loss;
      r.slip_power = t.slip_power;
      r.shortened = t.shortened;
      r.damping_force += t.damping_force;
      // arm_i x F = -lever_i (n x F), arm_j x (-F) = -lever_j (n x F)
      const Vec3T<T> nf = cross(g.n, t.force), nd = cross(g.n, t.damping_force);
      r.torque_i = -g.lever_i * nf;
      r.torque_j = -g.lever_j * nf;
      r.damping_torque_i = -g.lever_i * nd;
      r.damping_torque_j = -g.lever_j * nd;
    }
    if (p.mu_r > 0) {
      const Vec3T<T> m = rolling_torque(g, p.mu_r, r.f_normal);
      r.torque_i += m;
      r.torque_j -= m;
      r.damping_torque_i += m;
      r.damping_torque_j -= m;
    }
  }
  return r;
}

}  // namespace arkdem
