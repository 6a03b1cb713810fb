// Internal to the library: eight records of up to four doubles, one per contact or candidate, as four 8-lane AVX-512
// registers (one per field), for the sweep's loops that read a few numbers per particle at random positions. A
// record is one 32-byte load (a 3-vector's a masked one: nothing past it is read), and the transposition is twelve
// shuffles; gathering the same numbers element by element costs a load each (measured on the compaction: 16 loads
// per eight candidates in place of 64 gathered ones, 0.705 -> 0.596 s on the 1e4 lattice).
// Only for functions compiled for AVX-512 (F, DQ, VL): everything here is force-inlined into them.
#pragma once
#include <immintrin.h>

#include <cstdint>

#include "arkdem/neighbor/compact.hpp"
#include "arkdem/neighbor/periodic.hpp"
#include "arkdem/vec3.hpp"

#define ARKDEM_AVX512 [[gnu::target("avx512f,avx512dq,avx512vl"), gnu::always_inline]] inline

namespace arkdem::lanes8 {

struct Lanes { __m512d x, y, z, r; };  // field k of the eight records (r: the fourth, where there is one)

// The shuffles are GCC vector shuffles, not intrinsics: GCC 12's headers give the intrinsics an undefined start
// value and warn.
ARKDEM_AVX512 __m512d two(__m256d lo, __m256d hi) { return __builtin_shufflevector(lo, hi, 0, 1, 2, 3, 4, 5, 6, 7); }
// rows[l] = record l -> lanes
ARKDEM_AVX512 Lanes transpose(const __m256d (&rows)[8]) {
  const __m512d a0 = two(rows[0], rows[4]), a1 = two(rows[1], rows[5]);  // [record a | record a + 4]
  const __m512d a2 = two(rows[2], rows[6]), a3 = two(rows[3], rows[7]);
  // per 128-bit lane: lo = (x x | z z) of two records, hi = (y y | r r)
  const __m512d l01 = __builtin_shufflevector(a0, a1, 0, 8, 2, 10, 4, 12, 6, 14), h01 = __builtin_shufflevector(a0, a1, 1, 9, 3, 11, 5, 13, 7, 15);
  const __m512d l23 = __builtin_shufflevector(a2, a3, 0, 8, 2, 10, 4, 12, 6, 14), h23 = __builtin_shufflevector(a2, a3, 1, 9, 3, 11, 5, 13, 7, 15);
  return {__builtin_shufflevector(l01, l23, 0, 1, 8, 9, 4, 5, 12, 13), __builtin_shufflevector(h01, h23, 0, 1, 8, 9, 4, 5, 12, 13),
          __builtin_shufflevector(l01, l23, 2, 3, 10, 11, 6, 7, 14, 15), __builtin_shufflevector(h01, h23, 2, 3, 10, 11, 6, 7, 14, 15)};
}
// The records of particles k[0..7] (aligned 32-byte loads).
ARKDEM_AVX512 Lanes records(const PositionRadius* rec, const std::uint32_t* k) {
  const __m256d rows[8] = {_mm256_load_pd(&rec[k[0]].x), _mm256_load_pd(&rec[k[1]].x), _mm256_load_pd(&rec[k[2]].x),
                           _mm256_load_pd(&rec[k[3]].x), _mm256_load_pd(&rec[k[4]].x), _mm256_load_pd(&rec[k[5]].x),
                           _mm256_load_pd(&rec[k[6]].x), _mm256_load_pd(&rec[k[7]].x)};
  return transpose(rows);
}
// The 3-vectors a[k[0..7]] (r: zero).
ARKDEM_AVX512 __m256d load3(const Vec3& a) { return _mm256_maskz_loadu_pd(0x7, &a.x); }
ARKDEM_AVX512 Lanes vectors(const Vec3* a, const std::uint32_t* k) {
  const __m256d rows[8] = {load3(a[k[0]]), load3(a[k[1]]), load3(a[k[2]]), load3(a[k[3]]),
                           load3(a[k[4]]), load3(a[k[5]]), load3(a[k[6]]), load3(a[k[7]])};
  return transpose(rows);
}
// Fields x, y, z of the lanes to three rows of eight (64-byte aligned).
ARKDEM_AVX512 void store3(double* x, double* y, double* z, const Lanes& q) {
  _mm512_store_pd(x, q.x); _mm512_store_pd(y, q.y); _mm512_store_pd(z, q.z);
}
// The signed distance of the points a from the planes through p with unit normals n, lane by lane, as the plain
// loops' dot(x - point, normal): ((dx nx + dy ny) + dz nz), no fused multiply-adds (the wall compaction and the wall
// contacts' gather; their tests compare it bitwise with the plain loops').
ARKDEM_AVX512 __m512d plane_distance(const Lanes& a, const Lanes& p, const Lanes& n) {
  return _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(_mm512_sub_pd(a.x, p.x), n.x), _mm512_mul_pd(_mm512_sub_pd(a.y, p.y), n.y)),
                       _mm512_mul_pd(_mm512_sub_pd(a.z, p.z), n.z));
}
// d - L nearbyint(d / L), lane by lane: PeriodicBox::min_image on one axis (round to nearest, ties to even, as
// nearbyint in the default rounding mode).
ARKDEM_AVX512 __m512d min_image(__m512d d, double length) {
  const __m512d l = _mm512_set1_pd(length);
  const __m512d r = _mm512_maskz_roundscale_pd(0xFF, _mm512_div_pd(d, l), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  return _mm512_sub_pd(d, _mm512_mul_pd(l, r));
}
// a - b with the minimum image on the box's periodic axes
ARKDEM_AVX512 Lanes separation(const Lanes& a, const Lanes& b, const PeriodicBox& box) {
  Lanes d{_mm512_sub_pd(a.x, b.x), _mm512_sub_pd(a.y, b.y), _mm512_sub_pd(a.z, b.z), _mm512_setzero_pd()};
  if (box.periodic[0]) d.x = min_image(d.x, box.length.x);
  if (box.periodic[1]) d.y = min_image(d.y, box.length.y);
  if (box.periodic[2]) d.z = min_image(d.z, box.length.z);
  return d;
}

}  // namespace arkdem::lanes8

#undef ARKDEM_AVX512
