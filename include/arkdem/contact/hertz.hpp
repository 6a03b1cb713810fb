// Hertz normal law: F = 4/3 E* sqrt(R*) d^{3/2}, U = 8/15 E* sqrt(R*) d^{5/2}.
// Contact stiffness K_n = dF/dd = 2 E* sqrt(R* d); Mindlin tangential stiffness K_t = 8 G* sqrt(R* d).
#pragma once
#include <cmath>

#include "arkdem/contact/pair_params.hpp"
#include "arkdem/vec3.hpp"

namespace arkdem {

template <class T>
struct NormalResultT {
  T force;      // elastic, repulsive > 0
  T stiffness;  // K_n used by the damping law
  T energy;     // elastic energy stored
  T k_t;        // tangential spring stiffness at this overlap
};
using NormalResult = NormalResultT<double>;

struct HertzNormal {
  template <class T>
  [[gnu::always_inline]] static NormalResultT<T> eval(const PairParams& p, T overlap, T r_eff) {
    const T a = vsqrt(r_eff * overlap);  // contact radius
    const T kn = 2.0 * p.e_star * a;
    return {kn * overlap * (2.0 / 3.0), kn, kn * overlap * overlap * (4.0 / 15.0), 8.0 * p.g_star * a};
  }
};

}  // namespace arkdem
