// The number types the contact laws are written for: double (one contact) and packs of 2, 4 or 8 doubles (as many
// contacts at once, GCC vector extensions: one SSE2, AVX or AVX-512 register). A law written once as a template over
// T runs on any of them; branches become select() so that every lane follows the same instructions. Each lane
// computes exactly what the scalar code computes (IEEE operations lane by lane; the library is compiled with
// -ffp-contract=off so that no path fuses multiply-adds), so a vectorised sweep is bitwise the reference sweep, for
// every pack width.
#pragma once
#include <bit>
#include <cmath>
#include <type_traits>

// Everything a pack passes through is force-inlined: a 32-byte pack passed to or returned from an out-of-line
// function is passed differently with and without AVX, and the portable build's AVX2 kernel calls these templates
// (an -O2 sanitizer build left two of them out of line and computed garbage). Also keeps -O0 builds inlined.
#define ARKDEM_INLINE [[gnu::always_inline]] inline

namespace arkdem {

using Pack2 = double __attribute__((vector_size(2 * sizeof(double))));
using Pack4 = double __attribute__((vector_size(4 * sizeof(double))));
using Pack8 = double __attribute__((vector_size(8 * sizeof(double))));
template <class P>
concept PackType = std::is_same_v<P, Pack2> || std::is_same_v<P, Pack4> || std::is_same_v<P, Pack8>;
template <class P> inline constexpr int lanes_of = sizeof(P) / sizeof(double);

// The widest pack this build's instruction set holds in one register (a wider generic vector than the hardware was
// measured no faster than scalar code). A portable build may still run 4-lane code where the processor has AVX2:
// see the sweep's dispatch in src/rhs.cpp.
#if defined(__AVX512F__)
using NativePack = Pack8;
#elif defined(__AVX__)
using NativePack = Pack4;
#else
using NativePack = Pack2;
#endif

template <class T> struct MaskOf { using type = bool; };
template <PackType P> struct MaskOf<P> { using type = decltype(P{} > P{}); };  // lanes of all ones or zeros
template <class T> using Mask = typename MaskOf<T>::type;                     // what a comparison of two T gives

ARKDEM_INLINE double vsqrt(double a) { return std::sqrt(a); }
template <PackType P> ARKDEM_INLINE P vsqrt(P a) {
  P r;
  for (int k = 0; k < lanes_of<P>; ++k) r[k] = std::sqrt(a[k]);  // one sqrtpd per register (needs -fno-math-errno)
  return r;
}
ARKDEM_INLINE double select(bool m, double a, double b) { return m ? a : b; }
// As bit operations on the lanes (a mask lane is all ones or all zeros, so each lane is a's or b's exactly): GCC 12
// compiles `m ? a : b` on 8-lane packs in AVX-512 code to a branch and an extraction per lane.
template <PackType P> ARKDEM_INLINE P select(Mask<P> m, P a, P b) {
  return std::bit_cast<P>((std::bit_cast<Mask<P>>(a) & m) | (std::bit_cast<Mask<P>>(b) & ~m));
}
// Whether any lane of a comparison holds (a scalar comparison: itself). Lets a law skip work that no lane needs.
ARKDEM_INLINE bool any(bool m) { return m; }
template <class M> requires(!std::is_same_v<M, bool>) ARKDEM_INLINE bool any(M m) {
  bool r = false;
  for (int k = 0; k < static_cast<int>(sizeof(M) / sizeof(m[0])); ++k) r |= m[k] != 0;
  return r;
}
// A number as a T (every lane).
template <class T> ARKDEM_INLINE constexpr T splat(double v) { if constexpr (std::is_same_v<T, double>) return v; else return T{} + v; }

}  // namespace arkdem
