// Tangential spring with history (Mindlin stiffness for Hertz, constant for linear), viscous damping and a
// Coulomb limit. The kernel is pure: it reads the committed history xi and returns the new history; it never
// writes in place, so an RK stage can evaluate it without disturbing the committed state.
//   xi' = rotate(xi onto the current tangent plane, |xi| kept) + v_t h     (h = increment time; 0 for an RK stage)
//   F_t = -k_t xi' - c_t v_t  (c_t = gamma sqrt(m* k_t), damping.hpp);   if |F_t| > mu F_n (sliding): F_t scaled to mu F_n and the spring
//   shortened to at most the limit, |k_t xi'| <= mu F_n. (LAMMPS sets xi' = -(F_t - F_damp)/k_t instead, which can
//   store more energy than the limit allows and so creates energy at the onset of sliding.)
#pragma once
#include <cmath>

#include "arkdem/contact/damping.hpp"
#include "arkdem/contact/geometry.hpp"

namespace arkdem {

template <class T>
struct TangentialResultT {
  Vec3T<T> force;
  Vec3T<T> history;        // new history (to commit)
  T energy;                // 1/2 k_t |xi'|^2
  T slip_loss;             // energy removed by the Coulomb limit in this evaluation
  Vec3T<T> damping_force;  // the viscous part of `force` (what it holds beyond the spring)
  T slip_power;            // rate of frictional dissipation while sliding, -(spring force) . v_t (0 while sticking)
  Mask<T> shortened;       // the Coulomb limit shortened the spring in this evaluation
};
using TangentialResult = TangentialResultT<double>;

template <class T>
ARKDEM_INLINE TangentialResultT<T> tangential_force(const ContactGeometryT<T>& g, const Vec3T<T>& xi_old, double h, T k_t,
                                             T c_t, double mu, T f_normal) {
  TangentialResultT<T> r;  // every field set below
  // Rotate the history into the current tangent plane, keeping its length.
  Vec3T<T> xi = rotate_into_plane(xi_old, g.n);
  const Vec3T<T> xi_rot = xi, dx = g.v_t * h;
  xi += dx;
  const Vec3T<T> f_damp = -c_t * g.v_t;
  Vec3T<T> f = -k_t * xi + f_damp;
  const T limit = mu * select(f_normal > 0, f_normal, T{});
  // Gross sliding (|f| > limit): the total force is the Coulomb force. The spring keeps its trial extension unless
  // that alone exceeds the limit, then it is shortened to the limit; whatever the force holds beyond the spring is
  // viscous. So the spring never stores more than 1/2 limit^2 / k_t, nor more than the relative displacement put
  // into it, and the cap cannot create energy. (Written with selects: every lane of a pack runs the same code; the
  // square roots and divisions of sliding are skipped when no lane slides, as most contacts of a bed stick.)
  const auto sliding = norm2(f) > limit * limit;
  Mask<T> shortened{};
  if (any(sliding)) {
    const T fmag = norm(f);
    f = select(sliding, f * select(fmag > 0, limit / fmag, T{}), f);
    const T spring = k_t * vsqrt(norm2(xi));
    shortened = sliding & (spring > limit);
    xi = select(shortened, xi * (limit / spring), xi);
  }
  r.force = f;
  r.history = xi;
  r.energy = 0.5 * k_t * norm2(xi);
  // Energy lost to slip, consistent with the trapezoidal work that a kick-drift-kick step does with the old and
  // the new spring force, W = 1/2 k (xi_rot + xi') . dx, minus the change of stored energy: zero while sticking,
  // F dx while sliding at the limit, and the stored energy released when the limit drops.
  r.slip_loss = 0.5 * k_t * dot(xi_rot + xi, dx) - (r.energy - 0.5 * k_t * norm2(xi_rot));
  r.damping_force = select(sliding, f + k_t * xi, f_damp);
  r.slip_power = select(sliding, dot(k_t * xi, g.v_t), T{});
  r.shortened = shortened;
  return r;
}

}  // namespace arkdem
