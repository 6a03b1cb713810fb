// A plain 3-vector of doubles. Arrays of Vec3 are contiguous doubles (x0 y0 z0 x1 ...),
// so a state array can be handed to a C integrator as double* without copying.
#pragma once
#include <cmath>

namespace arkdem {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  constexpr Vec3() = default;
  constexpr Vec3(double a, double b, double c) : x(a), y(b), z(c) {}
  constexpr double& operator[](int k) { return k == 0 ? x : (k == 1 ? y : z); }
  constexpr double operator[](int k) const { return k == 0 ? x : (k == 1 ? y : z); }
  constexpr Vec3& operator+=(const Vec3& o) { x += o.x; y += o.y; z += o.z; return *this; }
  constexpr Vec3& operator-=(const Vec3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
  constexpr Vec3& operator*=(double s) { x *= s; y *= s; z *= s; return *this; }
};

constexpr Vec3 operator+(Vec3 a, const Vec3& b) { return a += b; }
constexpr Vec3 operator-(Vec3 a, const Vec3& b) { return a -= b; }
constexpr Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
constexpr Vec3 operator*(Vec3 a, double s) { return a *= s; }
constexpr Vec3 operator*(double s, Vec3 a) { return a *= s; }
constexpr double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
constexpr double norm2(const Vec3& a) { return dot(a, a); }
// Positions stored in single precision where only a distance bound is needed (the neighbour-list displacement test).
struct Vec3f {
  float x = 0, y = 0, z = 0;
};
inline Vec3f to_float(const Vec3& a) { return {static_cast<float>(a.x), static_cast<float>(a.y), static_cast<float>(a.z)}; }
constexpr Vec3 operator-(const Vec3& a, const Vec3f& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }

inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
// `a` projected onto the plane normal to the unit vector `n`, its length kept: how stored tangential quantities
// (a contact's spring history, a bond's shear force and bending moment) follow a turning normal.
inline Vec3 rotate_into_plane(const Vec3& a, const Vec3& n) {
  Vec3 b = a - dot(a, n) * n;
  const double l_old = dot(a, a), l_new = dot(b, b);
  if (l_new > 0) b *= std::sqrt(l_old / l_new);
  return b;
}
inline bool isfinite(const Vec3& a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

}  // namespace arkdem
