// Viscous damping, one law for every normal and tangential spring:  F_d = -gamma sqrt(m* K) v,
// K the spring's current stiffness. Both laws keep k_t / K_n constant (Hertz-Mindlin 4 G*/E*, linear kt/kn), so the
// tangential coefficient is the normal one times sqrt(k_t / K_n) (PairParams::tangential_damping): one square root
// per contact fewer. For a linear spring gamma = 2 zeta gives the closed-form restitution
// zeta = -ln e / sqrt(pi^2 + ln^2 e). For Hertz, K ~ d^{1/2} (Tsuji-type damping): the restitution then depends on
// gamma only, not on speed, size or material, and gamma is found once by solving the dimensionless impact.
//
// With the normal force allowed to pull near the end of the contact (the default, as in LAMMPS, LIGGGHTS and
// MUSEN) the ln(e) coefficient of MUSEN/EDEM, gamma = -2 sqrt(5/6) ln e / sqrt(pi^2 + ln^2 e), is exact for Hertz
// too (Antypov & Elliott 2011, EPL 94:50004; the calibration below reproduces it to 1e-6). With a tensile
// cut-off (F_n >= 0, no pull) the contact ends before the overlap closes, both closed forms fail, and only the
// calibrated coefficient gives the requested restitution.
#pragma once
#include <cmath>

#include "arkdem/scene.hpp"
#include "arkdem/vec3.hpp"

namespace arkdem {

// The coefficient c = gamma sqrt(m* K) of a spring of stiffness K (the force is -c v).
template <class T>
ARKDEM_INLINE T damping_coefficient(double gamma, T m_eff, T stiffness) {
  return gamma * vsqrt(m_eff * stiffness);
}

// Linear spring-dashpot without cut-off: gamma = 2 zeta (exact).
double linear_gamma_for_restitution(double e);
// MUSEN/EDEM formula: gamma = -2 sqrt(5/6) beta, beta = ln e / sqrt(pi^2 + ln^2 e).
double musen_gamma_for_restitution(double e);
// Restitution of the dimensionless impact, s(0) = 0, s'(0) = 1, until the overlap s returns to 0:
//   Hertz:  s'' = -[s^{3/2} + gamma sqrt(3/2) s^{1/4} s'],   linear:  s'' = -[s + gamma s'],
// the bracket clipped at 0 when `tensile_cutoff`.
double restitution_for_gamma(ContactModel model, double gamma, bool tensile_cutoff);
// The gamma whose impact gives restitution e (a root of the function above, to 1e-10 relative; cached).
double gamma_for_restitution(ContactModel model, double e, bool tensile_cutoff);

}  // namespace arkdem
