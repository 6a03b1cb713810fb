#include "arkdem/neighbor/compact.hpp"

#include <immintrin.h>

#include "../simd/lanes8.hpp"

namespace arkdem {

namespace {
// One candidate: the reference's test, written once for the plain loop and the vector loop's remainder.
inline bool touches(const CompactInput& in, std::uint32_t p) {
  const std::uint32_t i = in.first[p], j = in.second[p];
  const bool periodic = in.box.any();
  const Vec3 d = periodic ? in.box.min_image(in.x[i] - in.x[j]) : in.x[i] - in.x[j];
  const double rsum = in.radius[i] + in.radius[j];
  return in.active[i] & in.active[j] & (in.bonded ? !in.bonded[p] : true) & (norm2(d) < rsum * rsum);
}

// The plain loop over candidates [p0, p1) with the test `touches(p)`. Everything it writes goes through restrict
// pointers and its count is a local: a store through an unqualified byte pointer (the touch flags) may alias
// anything, and the compiler reloaded every array's address after it, for each candidate. The stores are
// unconditional (whether a candidate touches is as good as random in a dense bed: a branch on it mispredicted).
template <class Test>
std::uint32_t plain_loop(const Test& touches, std::uint32_t p0, std::uint32_t p1, const CompactOutput& out) {
  std::uint32_t* __restrict ct = out.contacts;
  std::uint8_t* __restrict touch = out.touch;
  Vec3* __restrict hist = out.history;
  Vec3* __restrict rate = out.rate;
  std::uint32_t nc = 0;
  if (hist && out.in_place) {
    for (std::uint32_t p = p0; p < p1; ++p) {
      const bool t = touches(p);
      const bool was = touch[p] != 0;
      touch[p] = t;
      ct[nc] = p;
      nc += t;
      if (was && !t) hist[p] = {};  // (a contact that opened: rare, a predictable branch)
    }
    return nc;
  }
  for (std::uint32_t p = p0; p < p1; ++p) {
    const bool t = touches(p);
    touch[p] = t;
    ct[nc] = p;
    nc += t;
    if (hist) { hist[p] = {}; if (rate) rate[p] = {}; }
  }
  return nc;
}
std::uint32_t compact_loop(const CompactInput& in, std::uint32_t p0, std::uint32_t p1, const CompactOutput& out) {
  return plain_loop([&in](std::uint32_t p) { return touches(in, p); }, p0, p1, out);
}
// A wall candidate: the particle active and its centre closer to the plane than its radius.
std::uint32_t wall_loop(const WallCompactInput& in, std::uint32_t q0, std::uint32_t q1, const CompactOutput& out) {
  return plain_loop([&in](std::uint32_t q) {
    const std::uint32_t i = in.particle[q];
    const PositionRadius& p = in.wall_records[2 * in.wall[q]];
    const PositionRadius& n = in.wall_records[2 * in.wall[q] + 1];
    return in.active[i] && !(dot(in.x[i] - Vec3{p.x, p.y, p.z}, Vec3{n.x, n.y, n.z}) >= in.radius[i]);
  }, q0, q1, out);
}

// What the 8-candidate loops write for candidates p .. p + 7 whose touches are the bits of t: the touch flags, the
// touching candidates' indices packed into the contact list at ct[nc] with a compress in a register (a compress
// straight to memory is microcoded on AMD Zen 4) and an ordinary store, and the histories (and rates, where
// the outputs have them) zeroed; returns the new count.
[[gnu::target("avx512f,avx512dq,avx512vl"), gnu::always_inline]] inline std::uint32_t
pack8(__mmask8 t, std::uint32_t p, std::uint32_t nc, const CompactOutput& out) {
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m512d zero = _mm512_setzero_pd();
  if (out.history && out.in_place) {
    // the candidates that touched at the last evaluation (flags not yet overwritten) and touch no more
    const __m128i was = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(out.touch + p));
    const unsigned opened = static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpgt_epi8(was, _mm_setzero_si128()))) & 0xFFu & ~t;
    for (unsigned bits = opened; bits; bits &= bits - 1) out.history[p + static_cast<unsigned>(__builtin_ctz(bits))] = {};
  }
  _mm_storel_epi64(reinterpret_cast<__m128i*>(out.touch + p), _mm512_maskz_cvtepi64_epi8(0xFF, _mm512_maskz_set1_epi64(t, 1)));
  const __m256i idx = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(p)), lane);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out.contacts + nc), _mm256_maskz_compress_epi32(t, idx));
  if (out.history && !out.in_place) {
    double* h = &out.history[p].x;
    _mm512_storeu_pd(h, zero); _mm512_storeu_pd(h + 8, zero); _mm512_storeu_pd(h + 16, zero);
    if (out.rate) {
      double* r = &out.rate[p].x;
      _mm512_storeu_pd(r, zero); _mm512_storeu_pd(r + 8, zero); _mm512_storeu_pd(r + 16, zero);
    }
  }
  return nc + static_cast<std::uint32_t>(__builtin_popcount(t));
}

// Eight candidates per iteration: both particles' records loaded and transposed into lanes (16 loads where gathers
// of the coordinates and radii made 64: 0.705 -> 0.596 s on the 1e4 lattice), inactive particles excluded through
// their radius (NaN: no comparison with it holds).
[[gnu::target("avx512f,avx512dq,avx512vl")]] std::uint32_t compact8(const CompactInput& in, std::uint32_t p0,
                                                                   std::uint32_t p1, const CompactOutput& out) {
  std::uint32_t nc = 0;
  std::uint32_t p = p0;
  for (; p + 8 <= p1; p += 8) {
    const lanes8::Lanes a = lanes8::records(in.position_radius, in.first + p);
    const lanes8::Lanes b = lanes8::records(in.position_radius, in.second + p);
    const lanes8::Lanes d = lanes8::separation(a, b, in.box);
    const __m512d dx = d.x, dy = d.y, dz = d.z;
    // the reference's (dx dx + dy dy) + dz dz and (r_i + r_j)^2, without fused multiply-adds
    const __m512d d2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
    const __m512d rsum = _mm512_add_pd(a.r, b.r);
    __mmask8 t = _mm512_cmp_pd_mask(d2, _mm512_mul_pd(rsum, rsum), _CMP_LT_OQ);
    if (in.bonded) {
      const __m128i b = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(in.bonded + p));
      t &= _mm512_testn_epi64_mask(_mm512_maskz_cvtepu8_epi64(0xFF, b), _mm512_maskz_cvtepu8_epi64(0xFF, b));
    }
    nc = pack8(t, p, nc, out);
  }
  CompactOutput rest = out;
  rest.contacts = out.contacts + nc;
  return nc + compact_loop(in, p, p1, rest);
}

// Eight wall candidates per iteration: the particles' records and the walls' two records transposed into lanes
// (an inactive particle's NaN radius: no comparison with it holds), the distance as the plain loop's
// ((dx nx + dy ny) + dz nz) without fused multiply-adds.
[[gnu::target("avx512f,avx512dq,avx512vl")]] std::uint32_t walls8(const WallCompactInput& in, std::uint32_t q0,
                                                                 std::uint32_t q1, const CompactOutput& out) {
  std::uint32_t nc = 0;
  std::uint32_t q = q0;
  for (; q + 8 <= q1; q += 8) {
    alignas(32) std::uint32_t pk[8], nk[8];
    for (int l = 0; l < 8; ++l) { pk[l] = 2 * in.wall[q + l]; nk[l] = pk[l] + 1; }
    const lanes8::Lanes a = lanes8::records(in.position_radius, in.particle + q);
    const lanes8::Lanes p = lanes8::records(in.wall_records, pk), n = lanes8::records(in.wall_records, nk);
    const __m512d dist = lanes8::plane_distance(a, p, n);
    // active (radius not NaN) and not dist >= r (a NaN distance touches, as in the plain loop)
    const __mmask8 t = _mm512_cmp_pd_mask(a.r, a.r, _CMP_ORD_Q) & _mm512_cmp_pd_mask(dist, a.r, _CMP_NGE_UQ);
    nc = pack8(t, q, nc, out);
  }
  CompactOutput rest = out;
  rest.contacts = out.contacts + nc;
  return nc + wall_loop(in, q, q1, rest);
}
}  // namespace

std::uint32_t compact_walls_reference(const WallCompactInput& in, std::uint32_t q0, std::uint32_t q1,
                                      const CompactOutput& out) {
  return wall_loop(in, q0, q1, out);
}

std::uint32_t compact_walls(const WallCompactInput& in, std::uint32_t q0, std::uint32_t q1, const CompactOutput& out) {
  if (compact_vectorised() && in.position_radius) return walls8(in, q0, q1, out);
  return wall_loop(in, q0, q1, out);
}

bool compact_vectorised() {
#if defined(__OPTIMIZE__)
  static const bool yes = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                          __builtin_cpu_supports("avx512vl");
#else
  static const bool yes = false;  // no inlining at -O0: the helpers would be calls
#endif
  return yes;
}

std::uint32_t compact_reference(const CompactInput& in, std::uint32_t p0, std::uint32_t p1, const CompactOutput& out) {
  return compact_loop(in, p0, p1, out);
}

std::uint32_t compact(const CompactInput& in, std::uint32_t p0, std::uint32_t p1, const CompactOutput& out) {
  if (compact_vectorised() && in.position_radius) return compact8(in, p0, p1, out);
  return compact_loop(in, p0, p1, out);
}

}  // namespace arkdem
