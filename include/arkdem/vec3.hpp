// A plain 3-vector of doubles. Arrays of Vec3 are contiguous doubles (x0 y0 z0 x1 ...),
// so a state array can be handed to a C integrator as double* without copying.
#pragma once
#include <cmath>
#include <type_traits>

#include "arkdem/simd.hpp"

namespace arkdem {

// Vec3T<T>: the same vector over a pack of doubles (arkdem/simd.hpp), for the vectorised contact kernel.
template <class T>
struct Vec3T {
  T x{}, y{}, z{};
  constexpr Vec3T() = default;
  ARKDEM_INLINE constexpr Vec3T(T a, T b, T c) : x(a), y(b), z(c) {}
  ARKDEM_INLINE constexpr T& operator[](int k) { return k == 0 ? x : (k == 1 ? y : z); }
  ARKDEM_INLINE constexpr T operator[](int k) const { return k == 0 ? x : (k == 1 ? y : z); }
  ARKDEM_INLINE constexpr Vec3T& operator+=(const Vec3T& o) { x += o.x; y += o.y; z += o.z; return *this; }
  ARKDEM_INLINE constexpr Vec3T& operator-=(const Vec3T& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
  ARKDEM_INLINE constexpr Vec3T& operator*=(T s) { x *= s; y *= s; z *= s; return *this; }
};
using Vec3 = Vec3T<double>;

template <class T> ARKDEM_INLINE constexpr Vec3T<T> operator+(Vec3T<T> a, const Vec3T<T>& b) { return a += b; }
template <class T> ARKDEM_INLINE constexpr Vec3T<T> operator-(Vec3T<T> a, const Vec3T<T>& b) { return a -= b; }
template <class T> ARKDEM_INLINE constexpr Vec3T<T> operator-(const Vec3T<T>& a) { return {-a.x, -a.y, -a.z}; }
template <class T> ARKDEM_INLINE constexpr Vec3T<T> operator*(Vec3T<T> a, std::type_identity_t<T> s) { return a *= s; }
template <class T> ARKDEM_INLINE constexpr Vec3T<T> operator*(std::type_identity_t<T> s, Vec3T<T> a) { return a *= s; }
// a pack vector scaled by one number for every lane (a time step, a constant)
template <class T> requires(!std::is_same_v<T, double>) ARKDEM_INLINE constexpr Vec3T<T> operator*(const Vec3T<T>& a, double s) {
  return {a.x * s, a.y * s, a.z * s};
}
template <class T> requires(!std::is_same_v<T, double>) ARKDEM_INLINE constexpr Vec3T<T> operator*(double s, const Vec3T<T>& a) {
  return {s * a.x, s * a.y, s * a.z};
}
template <class T> ARKDEM_INLINE constexpr T dot(const Vec3T<T>& a, const Vec3T<T>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <class T> ARKDEM_INLINE constexpr Vec3T<T> cross(const Vec3T<T>& a, const Vec3T<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T> ARKDEM_INLINE constexpr T norm2(const Vec3T<T>& a) { return dot(a, a); }
template <class T, class M> ARKDEM_INLINE constexpr Vec3T<T> select(M m, const Vec3T<T>& a, const Vec3T<T>& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}
// Positions stored in single precision where only a distance bound is needed (the neighbour-list displacement test).
struct Vec3f {
  float x = 0, y = 0, z = 0;
};
inline Vec3f to_float(const Vec3& a) { return {static_cast<float>(a.x), static_cast<float>(a.y), static_cast<float>(a.z)}; }
constexpr Vec3 operator-(const Vec3& a, const Vec3f& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }

template <class T> ARKDEM_INLINE T norm(const Vec3T<T>& a) { return vsqrt(dot(a, a)); }
// `a` projected onto the plane normal to the unit vector `n`, its length kept: how stored tangential quantities
// (a contact's spring history, a bond's shear force and bending moment) follow a turning normal.
template <class T> ARKDEM_INLINE Vec3T<T> rotate_into_plane(const Vec3T<T>& a, const Vec3T<T>& n) {
  const Vec3T<T> b = a - dot(a, n) * n;
  const T l_old = dot(a, a), l_new = dot(b, b);
  return b * select(l_new > 0, vsqrt(l_old / l_new), splat<T>(1.0));  // a zero projection stays zero
}
inline bool isfinite(const Vec3& a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

}  // namespace arkdem
