// Rolling resistance (constant-torque type, as MUSEN): M_i = -mu_r |F_n| R* w_rel / |w_rel|, M_j = -M_i.
// Unlike MUSEN, which uses each particle's own spin, the relative angular velocity is used, so two bodies
// rotating together feel no torque (objective). Dissipation rate -M_i . w_rel >= 0.
#pragma once
#include <cmath>

#include "arkdem/contact/geometry.hpp"

namespace arkdem {

inline Vec3 rolling_torque(const ContactGeometry& g, double mu_r, double f_normal) {
  const double w = norm(g.w_rel);
  if (mu_r <= 0 || w <= 0 || f_normal <= 0) return {};
  return (-mu_r * f_normal * g.r_eff / w) * g.w_rel;
}

}  // namespace arkdem
