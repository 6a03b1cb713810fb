// Viscous damping, one law for every normal and tangential spring:  F_d = -gamma sqrt(m* K) v,
// K the spring's current stiffness. For a linear spring gamma = 2 zeta gives the closed-form restitution
// zeta = -ln e / sqrt(pi^2 + ln^2 e). For Hertz, K ~ d^{1/2} (Tsuji-type): the restitution then depends on gamma
// only, not on speed or material, and gamma is found once by solving the dimensionless impact (calibration below).
#pragma once
#include <cmath>

namespace arkdem {

inline double damping_force(double gamma, double m_eff, double stiffness, double velocity) {
  return -gamma * std::sqrt(m_eff * stiffness) * velocity;
}

// Linear spring-dashpot: gamma = 2 zeta for the requested restitution (exact).
double linear_gamma_for_restitution(double e);
// MUSEN/EDEM formula: gamma = -2 sqrt(5/6) beta, beta = ln e / sqrt(pi^2 + ln^2 e) (exact only for linear springs).
double musen_gamma_for_restitution(double e);
// Hertz with the damping above: the gamma whose impact gives restitution e (bisection on the dimensionless impact).
double hertz_gamma_for_restitution(double e);
// Restitution of the dimensionless Hertz impact s'' = -s^{3/2} - gamma sqrt(3/2) s^{1/4} s', s(0)=0, s'(0)=1.
double hertz_restitution_for_gamma(double gamma);

}  // namespace arkdem
