// Tangential spring with history (Mindlin stiffness for Hertz, constant for linear), viscous damping and a
// Coulomb limit. The kernel is pure: it reads the committed history xi and returns the new history; it never
// writes in place, so an RK stage can evaluate it without disturbing the committed state.
//   xi' = rotate(xi onto the current tangent plane, |xi| kept) + v_t h     (h = increment time; 0 for an RK stage)
//   F_t = -k_t xi' - gamma sqrt(m* k_t) v_t;   if |F_t| > mu F_n (sliding): F_t scaled to mu F_n, xi' = -F_t / k_t
// (the spring carries the whole Coulomb force while sliding; LAMMPS keeps the damping part out of the spring
// instead, which can store more energy than the limit allows and so creates energy at the transition).
#pragma once
#include <cmath>

#include "arkdem/contact/damping.hpp"
#include "arkdem/contact/geometry.hpp"

namespace arkdem {

struct TangentialResult {
  Vec3 force;
  Vec3 history;        // new history (to commit)
  double energy;       // 1/2 k_t |xi'|^2
  double slip_loss;    // energy removed by the Coulomb limit in this evaluation
  double damping_power;  // -F_damp . v_t >= 0
};

inline TangentialResult tangential_force(const ContactGeometry& g, const Vec3& xi_old, double h, double k_t,
                                         double gamma, double mu, double f_normal) {
  TangentialResult r{};
  // Rotate the history into the current tangent plane, keeping its length.
  Vec3 xi = xi_old - dot(xi_old, g.n) * g.n;
  const double l_old = norm2(xi_old), l_new = norm2(xi);
  if (l_new > 0) xi *= std::sqrt(l_old / l_new);
  const Vec3 xi_rot = xi, dx = g.v_t * h;
  xi += dx;
  const Vec3 f_damp = -gamma * std::sqrt(g.m_eff * k_t) * g.v_t;
  Vec3 f = -k_t * xi + f_damp;
  const double limit = mu * (f_normal > 0 ? f_normal : 0.0);
  const double fmag = norm(f);
  bool sliding = false;
  if (fmag > limit) {
    // Gross sliding: the force is the Coulomb force and the spring carries all of it (no damping while
    // sliding), so the stored energy stays 1/2 limit^2 / k_t and no energy is created by the cap.
    sliding = true;
    f *= (fmag > 0 ? limit / fmag : 0.0);
    xi = k_t > 0 ? (-1.0 / k_t) * f : Vec3{};
  }
  r.force = f;
  r.history = xi;
  r.energy = 0.5 * k_t * norm2(xi);
  // Energy lost to slip, consistent with the trapezoidal work that a kick-drift-kick step does with the old and
  // the new spring force: W = 1/2 k (xi_rot + xi') . dx, minus the change of stored energy. Zero while sticking;
  // F dx while sliding at the limit; the stored energy released when the limit drops.
  const double loss = 0.5 * k_t * dot(xi_rot + xi, dx) - (r.energy - 0.5 * k_t * norm2(xi_rot));
  r.slip_loss = loss > 0 ? loss : 0.0;
  r.damping_power = sliding ? 0.0 : -dot(f_damp, g.v_t);
  return r;
}

}  // namespace arkdem
