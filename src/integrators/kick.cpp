#include "arkdem/integrators/kick.hpp"

#include <algorithm>
#include <cstring>

#include "arkdem/field.hpp"
#include "arkdem/simd.hpp"

namespace arkdem {

namespace {
// The plain loop: one particle at a time. Work = false (no damping forces: a.fd and a.td null): no work summed.
template <bool Rot, bool Drift, bool Work>
KickSums kick_loop(const KickArrays& a, double c, double drift, std::size_t k0, std::size_t k1) {
  double* __restrict x = a.x; double* __restrict v = a.v; double* __restrict w = a.w;
  const double* __restrict f = a.f; const double* __restrict t = a.t;
  const double* __restrict fd = a.fd; const double* __restrict td = a.td;
  double work = 0, d2 = 0, fw = 0;
  Vec3 mdx{};
  for (std::size_t i = k0; i < k1; ++i) {
    if (!a.active[i]) continue;
    const double cm = c * a.inv_mass[i];
    double wk = 0;
    for (int k = 0; k < 3; ++k) {
      const double v_old = v[3 * i + k], v_new = v_old + cm * f[3 * i + k];
      v[3 * i + k] = v_new;
      if constexpr (Work) wk += fd[3 * i + k] * (v_old + v_new);
    }
    if constexpr (Rot) {
      const double ci = c * a.inv_inertia[i];
      for (int k = 0; k < 3; ++k) {
        const double w_old = w[3 * i + k], w_new = w_old + ci * t[3 * i + k];
        w[3 * i + k] = w_new;
        if constexpr (Work) wk += td[3 * i + k] * (w_old + w_new);
      }
    }
    work += wk;
    if constexpr (Drift) {
      double r2 = 0;
      Vec3 dx;
      for (int k = 0; k < 3; ++k) {
        dx[k] = drift * v[3 * i + k];
        const double xn = x[3 * i + k] + dx[k];
        x[3 * i + k] = xn;
        const double d = (xn - static_cast<double>(a.x_build[3 * i + k])) - a.centre[k];
        r2 += d * d;
      }
      d2 = std::max(d2, r2);
      fw += field_work(a.mass[i], a.field, dx);
      for (int k = 0; k < 3; ++k) mdx[k] += a.mass[i] * dx[k];
    }
  }
  return {work, d2, fw, mdx};
}

// Whether the active particles of [k0, k1) have a finite x and w (0 * a is 0 for a finite a, NaN otherwise).
bool finite_xw(const KickArrays& a, std::size_t k0, std::size_t k1) {
  for (std::size_t i = k0; i < k1; ++i) {
    double z = 0;
    for (int k = 0; k < 3; ++k) z += 0.0 * a.x[3 * i + k] + (a.w ? 0.0 * a.w[3 * i + k] : 0.0);
    if (!(z == 0) && a.active[i]) return false;
  }
  return true;
}

template <bool Work>
KickSums dispatch_loop_with(const KickArrays& a, double c, double drift, std::size_t k0, std::size_t k1) {
  const bool rot = a.w != nullptr;
  if (drift != 0)
    return rot ? kick_loop<true, true, Work>(a, c, drift, k0, k1) : kick_loop<false, true, Work>(a, c, drift, k0, k1);
  return rot ? kick_loop<true, false, Work>(a, c, 0, k0, k1) : kick_loop<false, false, Work>(a, c, 0, k0, k1);
}
KickSums dispatch_loop(const KickArrays& a, double c, double drift, std::size_t k0, std::size_t k1) {
  return a.fd ? dispatch_loop_with<true>(a, c, drift, k0, k1) : dispatch_loop_with<false>(a, c, drift, k0, k1);
}

// Four particles at a time: each array's 12 doubles of four particles are three 4-lane registers (x0 y0 z0 x1 |
// y1 z1 x2 y2 | z2 x3 y3 z3); a per-particle number is spread over them as (0 0 0 1 | 1 1 2 2 | 2 3 3 3); the
// squared displacements and the field's work need the components of a particle together, so those registers are
// transposed to x x x x | y y y y | z z z z first. The helpers share the loop's target so that no 32-byte vector
// crosses a call between AVX2 and default-target code (see the contact kernel's dispatch in src/rhs.cpp).
using Index4 = long long __attribute__((vector_size(32)));
using Float4 = float __attribute__((vector_size(16)));
#define ARKDEM_AVX2 [[gnu::target("avx2"), gnu::always_inline]] inline

ARKDEM_AVX2 Pack4 load4(const double* p) { Pack4 r; std::memcpy(&r, p, sizeof r); return r; }
ARKDEM_AVX2 void store4(double* p, Pack4 a) { std::memcpy(p, &a, sizeof a); }
ARKDEM_AVX2 Pack4 load4f(const float* p) { Float4 r; std::memcpy(&r, p, sizeof r); return __builtin_convertvector(r, Pack4); }
struct Spread { Pack4 a, b, c; };
ARKDEM_AVX2 Spread spread(Pack4 s) {
  return {__builtin_shuffle(s, Index4{0, 0, 0, 1}), __builtin_shuffle(s, Index4{1, 1, 2, 2}),
          __builtin_shuffle(s, Index4{2, 3, 3, 3})};
}
struct Soa { Pack4 x, y, z; };
ARKDEM_AVX2 Soa transpose(Pack4 a0, Pack4 a1, Pack4 a2) {
  const Pack4 tx = __builtin_shuffle(a0, a1, Index4{0, 3, 6, 7});  // x0 x1 x2 y2
  const Pack4 ty = __builtin_shuffle(a0, a1, Index4{1, 4, 7, 0});  // y0 y1 y2 x0
  const Pack4 tz = __builtin_shuffle(a0, a1, Index4{2, 5, 0, 0});  // z0 z1 . .
  return {__builtin_shuffle(tx, a2, Index4{0, 1, 2, 5}), __builtin_shuffle(ty, a2, Index4{0, 1, 2, 6}),
          __builtin_shuffle(tz, a2, Index4{0, 1, 4, 7})};
}
ARKDEM_AVX2 double hsum(Pack4 s) { return (s[0] + s[1]) + (s[2] + s[3]); }
// u += s g for four particles' 12 components (s: one number per particle), work += d . (u_old + u_new); returns the
// new u as its three registers (x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3, not transposed).
struct Aos { Pack4 r0, r1, r2; };
template <bool Work>
ARKDEM_AVX2 Aos kick12(double* u, const double* g, const double* d, Pack4 s4, Pack4& work) {
  const Spread s = spread(s4);
  const Pack4 u0 = load4(u), u1 = load4(u + 4), u2 = load4(u + 8);
  const Pack4 n0 = u0 + s.a * load4(g), n1 = u1 + s.b * load4(g + 4), n2 = u2 + s.c * load4(g + 8);
  store4(u, n0); store4(u + 4, n1); store4(u + 8, n2);
  if constexpr (Work) work += load4(d) * (u0 + n0) + load4(d + 4) * (u1 + n1) + load4(d + 8) * (u2 + n2);
  return {n0, n1, n2};
}

// The field's work over four particles' drifts, m g . dx summed over particles, is g . (sum of m dx): the sum of
// m dx is kept in the registers' own layout (lanes x y z x | y z x y | z x y z), so that no transposition is needed,
// and its components are gathered once, at the end of the range.
ARKDEM_AVX2 void add_mass_dx(Aos& s, Pack4 m4, Pack4 dx0, Pack4 dx1, Pack4 dx2) {
  const Spread m = spread(m4);
  s.r0 += m.a * dx0; s.r1 += m.b * dx1; s.r2 += m.c * dx2;
}
ARKDEM_AVX2 Vec3 mass_dx_of(const Aos& s) {
  return {(s.r0[0] + s.r0[3]) + (s.r1[2] + s.r2[1]), (s.r0[1] + s.r1[0]) + (s.r1[3] + s.r2[2]),
          (s.r0[2] + s.r1[1]) + (s.r2[0] + s.r2[3])};
}
ARKDEM_AVX2 double field_of(const Vec3& g, const Aos& s) { return field_work(1.0, g, mass_dx_of(s)); }
// The measure's centre u in the registers' layout (x y z x | y z x y | z x y z).
ARKDEM_AVX2 Aos centre_lanes(const Vec3& u) {
  return {Pack4{u.x, u.y, u.z, u.x}, Pack4{u.y, u.z, u.x, u.y}, Pack4{u.z, u.x, u.y, u.z}};
}
ARKDEM_AVX2 Pack4 larger(Pack4 a, Pack4 b) { return a < b ? b : a; }  // (the first where b is NaN)
// The displacement measure of four particles bounded without a transposition: each component's square is at most
// their largest, q, so (d_x^2 + d_y^2) + d_z^2 <= 3 q, rounding included (rounding is monotonic).
ARKDEM_AVX2 Pack4 largest_square(Pack4 q0, Pack4 q1, Pack4 q2) { return larger(larger(q0, q1), q2); }
// The exact measure |e - u|^2 of four particles whose e are the three registers.
ARKDEM_AVX2 Pack4 measure4(Pack4 e0, Pack4 e1, Pack4 e2, const Aos& u) {
  const Pack4 d0 = e0 - u.r0, d1 = e1 - u.r1, d2 = e2 - u.r2;
  const Soa r = transpose(d0 * d0, d1 * d1, d2 * d2);
  return (r.x + r.y) + r.z;  // the loop's ((0 + d_x^2) + d_y^2) + d_z^2
}
// The exact measure over the active particles of [k0, k1) (k1 - k0 a multiple of 4; groups with an inactive particle
// left out: the plain loop has their numbers), as kick4 forms it.
ARKDEM_AVX2 Pack4 exact_d2(const KickArrays& a, std::size_t k0, std::size_t k1) {
  const Aos u = centre_lanes(a.centre);
  Pack4 d2 = {};
  for (std::size_t i = k0; i + 4 <= k1; i += 4) {
    if (!(a.active[i] & a.active[i + 1] & a.active[i + 2] & a.active[i + 3])) continue;
    const std::size_t q = 3 * i;
    const Pack4 e0 = load4(a.x + q) - load4f(a.x_build + q), e1 = load4(a.x + q + 4) - load4f(a.x_build + q + 4),
                e2 = load4(a.x + q + 8) - load4f(a.x_build + q + 8);
    d2 = larger(d2, measure4(e0, e1, e2, u));
  }
  return d2;
}

template <bool Rot, bool Drift, bool Work>
[[gnu::target("avx2")]] KickSums kick4(const KickArrays& a, double c, double drift, std::size_t k0, std::size_t k1) {
  double* __restrict x = a.x; double* __restrict v = a.v; double* __restrict w = a.w;
  const double* __restrict f = a.f; const double* __restrict t = a.t;
  const double* __restrict fd = a.fd; const double* __restrict td = a.td;
  const Pack4 cv = splat<Pack4>(c), dv = splat<Pack4>(drift);
  Pack4 work = {}, d2 = {};
  Aos mdx{};  // sum of m dx, by register lane (mass_dx_of)
  const Aos u = centre_lanes(a.centre);
  KickSums tail{};
  std::size_t i = k0;
  for (; i + 4 <= k1; i += 4) {
    if (!(a.active[i] & a.active[i + 1] & a.active[i + 2] & a.active[i + 3])) {  // rare: one at a time
      const KickSums s = kick_loop<Rot, Drift, Work>(a, c, drift, i, i + 4);
      tail.work += s.work; tail.max_d2 = std::max(tail.max_d2, s.max_d2); tail.field += s.field;
      tail.mass_dx += s.mass_dx;
      continue;
    }
    const std::size_t q = 3 * i;
    const Aos nv = kick12<Work>(v + q, f + q, Work ? fd + q : nullptr, cv * load4(a.inv_mass + i), work);
    if constexpr (Rot) kick12<Work>(w + q, t + q, Work ? td + q : nullptr, cv * load4(a.inv_inertia + i), work);
    if constexpr (Drift) {
      const Pack4 n0 = nv.r0, n1 = nv.r1, n2 = nv.r2;
      const Pack4 dx0 = dv * n0, dx1 = dv * n1, dx2 = dv * n2;
      const Pack4 x0 = load4(x + q) + dx0, x1 = load4(x + q + 4) + dx1, x2 = load4(x + q + 8) + dx2;
      store4(x + q, x0); store4(x + q + 4, x1); store4(x + q + 8, x2);
      const Pack4 e0 = x0 - load4f(a.x_build + q), e1 = x1 - load4f(a.x_build + q + 4), e2 = x2 - load4f(a.x_build + q + 8);
      d2 = larger(d2, measure4(e0, e1, e2, u));
      add_mass_dx(mdx, load4(a.mass + i), dx0, dx1, dx2);
    }
  }
  const KickSums rest = kick_loop<Rot, Drift, Work>(a, c, drift, i, k1);
  KickSums out;
  out.work = hsum(work) + tail.work + rest.work;
  out.max_d2 = std::max({d2[0], d2[1], d2[2], d2[3], tail.max_d2, rest.max_d2});
  out.field = field_of(a.field, mdx) + tail.field + rest.field;
  out.mass_dx = mass_dx_of(mdx) + tail.mass_dx + rest.mass_dx;
  return out;
}
// kick4<Rot, false> over [k0, k1) with c1 and kick4<Rot, true> with c2 and the drift over each chunk, group of four
// by group of four: per group the first kick's new velocities stay in registers for the second. The groups and
// their lanes are those of the separate calls (chunks start at k0 + a multiple of 4), and so are the fallbacks: a
// group with an inactive particle and the range's last k1 - k0 mod 4 particles go through the plain loop, once for
// each kick.
template <bool Rot, bool Work>
[[gnu::target("avx2")]] KickSums kick4_twice(const KickArrays& a, double c1, double c2, double drift, std::size_t k0,
                                             std::size_t k1, std::size_t chunk, double* parts, double d2_limit) {
  double* __restrict x = a.x; double* __restrict v = a.v; double* __restrict w = a.w;
  const double* __restrict f = a.f; const double* __restrict t = a.t;
  const double* __restrict fd = a.fd; const double* __restrict td = a.td;
  const Pack4 cv1 = splat<Pack4>(c1), cv2 = splat<Pack4>(c2), dv = splat<Pack4>(drift);
  const Aos u = centre_lanes(a.centre);
  Pack4 work1 = {};
  Pack4 bad = {};  // u - u of the new x and w: 0 while they are finite, NaN from the first that is not
  bool finite = true;  // the same for the particles through the plain loop
  KickSums tail1{}, rest1{};
  std::size_t i = k0;
  for (std::size_t c0 = k0; c0 < k1; c0 += chunk) {
    const std::size_t c_end = std::min(k1, c0 + chunk);
    Pack4 work2 = {}, sq = {};  // the largest squared component of e - u, lane by lane
    Aos mdx{};
    KickSums tail2{};
    for (i = c0; i + 4 <= c_end; i += 4) {
      if (!(a.active[i] & a.active[i + 1] & a.active[i + 2] & a.active[i + 3])) {
        const KickSums s1 = kick_loop<Rot, false, Work>(a, c1, 0, i, i + 4);
        tail1.work += s1.work;
        const KickSums s2 = kick_loop<Rot, true, Work>(a, c2, drift, i, i + 4);
        tail2.work += s2.work; tail2.max_d2 = std::max(tail2.max_d2, s2.max_d2); tail2.field += s2.field;
        tail2.mass_dx += s2.mass_dx;
        finite = finite && finite_xw(a, i, i + 4);
        continue;
      }
      const std::size_t q = 3 * i;
      const Pack4 im = load4(a.inv_mass + i);
      const double* fdq = Work ? fd + q : nullptr;
      kick12<Work>(v + q, f + q, fdq, cv1 * im, work1);
      const Aos nv = kick12<Work>(v + q, f + q, fdq, cv2 * im, work2);
      if constexpr (Rot) {
        const Pack4 ii = load4(a.inv_inertia + i);
        const double* tdq = Work ? td + q : nullptr;
        kick12<Work>(w + q, t + q, tdq, cv1 * ii, work1);
        const Aos nw = kick12<Work>(w + q, t + q, tdq, cv2 * ii, work2);
        bad += (nw.r0 - nw.r0) + (nw.r1 - nw.r1) + (nw.r2 - nw.r2);
      }
      const Pack4 n0 = nv.r0, n1 = nv.r1, n2 = nv.r2;
      const Pack4 dx0 = dv * n0, dx1 = dv * n1, dx2 = dv * n2;
      const Pack4 x0 = load4(x + q) + dx0, x1 = load4(x + q + 4) + dx1, x2 = load4(x + q + 8) + dx2;
      store4(x + q, x0); store4(x + q + 4, x1); store4(x + q + 8, x2);
      bad += (x0 - x0) + (x1 - x1) + (x2 - x2);
      const Pack4 e0 = x0 - load4f(a.x_build + q), e1 = x1 - load4f(a.x_build + q + 4), e2 = x2 - load4f(a.x_build + q + 8);
      const Pack4 d0 = e0 - u.r0, d1 = e1 - u.r1, d2 = e2 - u.r2;
      sq = larger(sq, largest_square(d0 * d0, d1 * d1, d2 * d2));
      add_mass_dx(mdx, load4(a.mass + i), dx0, dx1, dx2);
    }
    // (i < c_end only in the range's last chunk: its last particles, as each kick's own remainder loop)
    if (i < c_end) rest1 = kick_loop<Rot, false, Work>(a, c1, 0, i, c_end);
    const KickSums rest2 = kick_loop<Rot, true, Work>(a, c2, drift, i, c_end);
    finite = finite && finite_xw(a, i, c_end);
    double* part = parts + kKickParts * ((c0 - k0) / chunk);
    part[0] = hsum(work2) + tail2.work + rest2.work;
    // The groups' measure: its bound where that cannot exceed d2_limit, otherwise (rarer: only as the
    // displacements near the skin's half) measured again over the chunk's groups, exactly.
    double groups = 3.0 * std::max({sq[0], sq[1], sq[2], sq[3]});
    if (!(groups <= d2_limit)) {
      const Pack4 d2 = exact_d2(a, c0, i);
      groups = std::max({d2[0], d2[1], d2[2], d2[3]});
    }
    part[1] = std::max({groups, tail2.max_d2, rest2.max_d2});
    part[2] = field_of(a.field, mdx) + tail2.field + rest2.field;
    const Vec3 moved = mass_dx_of(mdx) + tail2.mass_dx + rest2.mass_dx;
    part[3] = moved.x; part[4] = moved.y; part[5] = moved.z;
  }
  KickSums out{hsum(work1) + tail1.work + rest1.work, 0, 0};
  out.finite = finite && bad[0] == 0 && bad[1] == 0 && bad[2] == 0 && bad[3] == 0;
  return out;
}
#undef ARKDEM_AVX2
}  // namespace

bool kick_vectorised() {
#if defined(__OPTIMIZE__)
  static const bool yes = __builtin_cpu_supports("avx2");
#else
  static const bool yes = false;  // no inlining at -O0: the AVX2 helpers would be calls
#endif
  return yes;
}

KickSums kick_reference(const KickArrays& a, double c, double drift, std::size_t k0, std::size_t k1) {
  return dispatch_loop(a, c, drift, k0, k1);
}

KickSums kick_twice(const KickArrays& a, double c1, double c2, double drift, std::size_t k0, std::size_t k1,
                    std::size_t chunk, double* parts, double d2_limit) {
  if (!kick_vectorised() || chunk % 4 != 0) {
    const KickSums first = kick(a, c1, 0, k0, k1);
    for (std::size_t c0 = k0; c0 < k1; c0 += chunk) {
      const KickSums s = kick(a, c2, drift, c0, std::min(k1, c0 + chunk));
      double* part = parts + kKickParts * ((c0 - k0) / chunk);
      part[0] = s.work; part[1] = s.max_d2; part[2] = s.field;
      part[3] = s.mass_dx.x; part[4] = s.mass_dx.y; part[5] = s.mass_dx.z;
    }
    KickSums out = first;
    out.finite = finite_xw(a, k0, k1);
    return out;
  }
  const bool rot = a.w != nullptr;
  if (a.fd) return rot ? kick4_twice<true, true>(a, c1, c2, drift, k0, k1, chunk, parts, d2_limit)
                       : kick4_twice<false, true>(a, c1, c2, drift, k0, k1, chunk, parts, d2_limit);
  return rot ? kick4_twice<true, false>(a, c1, c2, drift, k0, k1, chunk, parts, d2_limit)
             : kick4_twice<false, false>(a, c1, c2, drift, k0, k1, chunk, parts, d2_limit);
}

namespace {
template <bool Work>
KickSums kick4_with(const KickArrays& a, double c, double drift, std::size_t k0, std::size_t k1) {
  const bool rot = a.w != nullptr;
  if (drift != 0)
    return rot ? kick4<true, true, Work>(a, c, drift, k0, k1) : kick4<false, true, Work>(a, c, drift, k0, k1);
  return rot ? kick4<true, false, Work>(a, c, 0, k0, k1) : kick4<false, false, Work>(a, c, 0, k0, k1);
}
}  // namespace

KickSums kick(const KickArrays& a, double c, double drift, std::size_t k0, std::size_t k1) {
  if (!kick_vectorised()) return dispatch_loop(a, c, drift, k0, k1);
  return a.fd ? kick4_with<true>(a, c, drift, k0, k1) : kick4_with<false>(a, c, drift, k0, k1);
}

}  // namespace arkdem
