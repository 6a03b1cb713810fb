// Contact geometry, computed once per contact and handed to every sub-law (normal, damping, tangential,
// rolling). n points from body j to body i: the normal force on i is +F_n n.
#pragma once
#include "arkdem/vec3.hpp"

namespace arkdem {

// Arms from each centre to the contact point, which lies at the middle of the overlap: n points from j to i.
template <class T> ARKDEM_INLINE Vec3T<T> arm_of_first(T r_i, T overlap, const Vec3T<T>& n) { return -(r_i - 0.5 * overlap) * n; }
template <class T> ARKDEM_INLINE Vec3T<T> arm_of_second(T r_j, T overlap, const Vec3T<T>& n) { return (r_j - 0.5 * overlap) * n; }

template <class T>
struct ContactGeometryT {
  Vec3T<T> n;       // unit normal, from j to i
  T overlap;        // > 0 when touching
  T r_eff;          // R* = Ri Rj / (Ri + Rj); Ri for a wall
  T m_eff;          // m* likewise
  // Lever arms: the contact point lies at -lever_i n from centre i and at +lever_j n from centre j (lever_j = 0 for
  // a wall). Kept as lengths along n: a torque arm x F is then -lever (n x F), one cross product for both bodies.
  T lever_i, lever_j;
  Vec3T<T> v_rel;   // velocity of i relative to j at the contact point
  T v_n;            // v_rel . n  (< 0 approaching)
  Vec3T<T> v_t;     // tangential part of v_rel
  Vec3T<T> w_rel;   // angular velocity of i relative to j (rolling)
};
using ContactGeometry = ContactGeometryT<double>;

// The geometry of two touching spheres from d = x_i - x_j (minimum image), radii, masses and velocities; w_i, w_j
// only read with rotation. The one place where a particle pair's contact geometry is formed.
template <bool Rot, class T>
ARKDEM_INLINE ContactGeometryT<T> pair_geometry(const Vec3T<T>& d, T r_i, T r_j, T m_i, T m_j, const Vec3T<T>& v_i,
                                         const Vec3T<T>& v_j, const Vec3T<T>& w_i, const Vec3T<T>& w_j) {
  ContactGeometryT<T> g;
  const T rsum = r_i + r_j, msum = m_i + m_j;
  const T dist = vsqrt(norm2(d));
  g.n = d * (1.0 / dist);
  g.overlap = rsum - dist;
  // R* = Ri Rj / (Ri + Rj) and m* = mi mj / (mi + mj) through one division (the divider is the kernel's bottleneck)
  const T inv = 1.0 / (rsum * msum);
  g.r_eff = r_i * r_j * (msum * inv);
  g.m_eff = m_i * m_j * (rsum * inv);
  g.v_rel = v_i - v_j;
  if constexpr (Rot) {
    g.lever_i = r_i - 0.5 * g.overlap;
    g.lever_j = r_j - 0.5 * g.overlap;
    // w_i x arm_i - w_j x arm_j = n x (lever_i w_i + lever_j w_j)
    g.v_rel += cross(g.n, g.lever_i * w_i + g.lever_j * w_j);
    g.w_rel = w_i - w_j;
  }
  g.v_n = dot(g.v_rel, g.n);
  g.v_t = g.v_rel - g.v_n * g.n;
  return g;
}

// The geometry of a sphere of radius r and mass m whose centre lies at `dist` from a plane wall of unit normal n
// (pointing to the sphere), touching it; the wall is at rest. The one place where a wall contact's geometry is formed.
template <bool Rot, class T>
ARKDEM_INLINE ContactGeometryT<T> wall_geometry(const Vec3T<T>& n, T dist, T r, T m, const Vec3T<T>& v,
                                                const Vec3T<T>& w) {
  ContactGeometryT<T> g;
  g.n = n;
  g.overlap = r - dist;
  g.r_eff = r;
  g.m_eff = m;
  g.v_rel = v;
  if constexpr (Rot) {
    g.lever_i = dist;  // the contact point on the wall plane
    g.lever_j = T{};
    g.v_rel += cross(g.n, dist * w);
    g.w_rel = w;
  }
  g.v_n = dot(g.v_rel, g.n);
  g.v_t = g.v_rel - g.v_n * g.n;
  return g;
}

}  // namespace arkdem
