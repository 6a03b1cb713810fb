// Rolling resistance (constant-torque type, as MUSEN): M_i = -mu_r |F_n| R* w_rel / |w_rel|, M_j = -M_i.
// Unlike MUSEN, which uses each particle's own spin, the relative angular velocity is used, so two bodies
// rotating together feel no torque (objective). Dissipation rate -M_i . w_rel >= 0.
#pragma once
#include <cmath>

#include "arkdem/contact/geometry.hpp"

namespace arkdem {

template <class T>
ARKDEM_INLINE Vec3T<T> rolling_torque(const ContactGeometryT<T>& g, double mu_r, T f_normal) {
  if (mu_r <= 0) return {};
  const T w = norm(g.w_rel);
  const T s = select((w > 0) & (f_normal > 0), -mu_r * f_normal * g.r_eff / w, T{});  // no spin or no load: none
  return s * g.w_rel;
}

}  // namespace arkdem
