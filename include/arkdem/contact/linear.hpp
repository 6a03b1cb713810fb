// Linear spring: F = k_n d, U = k_n d^2 / 2, constant tangential spring k_t.
#pragma once
#include "arkdem/contact/hertz.hpp"  // NormalResult

namespace arkdem {

struct LinearNormal {
  template <class T>
  [[gnu::always_inline]] static NormalResultT<T> eval(const PairParams& p, T overlap, T /*r_eff*/) {
    return {p.kn * overlap, splat<T>(p.kn), 0.5 * p.kn * overlap * overlap, splat<T>(p.kt)};
  }
};

}  // namespace arkdem
