// Linear spring: F = k_n d, U = k_n d^2 / 2, constant tangential spring k_t.
#pragma once
#include "arkdem/contact/hertz.hpp"  // NormalResult

namespace arkdem {

struct LinearNormal {
  static NormalResult eval(const PairParams& p, double overlap, double /*r_eff*/) {
    return {p.kn * overlap, p.kn, 0.5 * p.kn * overlap * overlap, p.kt};
  }
};

}  // namespace arkdem
