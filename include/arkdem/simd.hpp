// The two number types the contact laws are written for: double (one contact) and Pack (kLanes contacts at once,
// a GCC vector extension: one SSE2 register on a portable build, an AVX or AVX-512 one with -march=native). A law written once
// as a template over T runs on either; branches become select() so that every lane follows the same instructions.
// Each lane computes exactly what the scalar code computes (IEEE operations lane by lane; the library is compiled
// with -ffp-contract=off so neither path fuses multiply-adds), so the vector sweep is bitwise the reference sweep.
#pragma once
#include <cmath>

namespace arkdem {

// One hardware register: 8 lanes with AVX-512, 4 with AVX, 2 with SSE2 (wider generic vectors than the hardware
// were measured no faster than scalar code). Results do not depend on it: lanes compute what the scalar code does.
#if defined(__AVX512F__)
inline constexpr int kLanes = 8;
#elif defined(__AVX__)
inline constexpr int kLanes = 4;
#else
inline constexpr int kLanes = 2;
#endif
using Pack = double __attribute__((vector_size(kLanes * sizeof(double))));
using PackMask = decltype(Pack{} > Pack{});  // lanes of all ones (true) or zeros

template <class T> struct MaskOf { using type = bool; };
template <> struct MaskOf<Pack> { using type = PackMask; };
template <class T> using Mask = typename MaskOf<T>::type;  // what a comparison of two T gives

inline double vsqrt(double a) { return std::sqrt(a); }
inline Pack vsqrt(Pack a) {
  Pack r;
  for (int k = 0; k < kLanes; ++k) r[k] = std::sqrt(a[k]);  // one sqrtpd per register (needs -fno-math-errno)
  return r;
}
inline double select(bool m, double a, double b) { return m ? a : b; }
inline Pack select(PackMask m, Pack a, Pack b) { return m ? a : b; }
// A number as a T (every lane).
template <class T> constexpr T splat(double v) { if constexpr (sizeof(T) == sizeof(double)) return v; else return T{} + v; }

}  // namespace arkdem
