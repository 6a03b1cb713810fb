// Velocity Verlet's kick and drift (integrators/kick.hpp): the 4-particle AVX2 loop against the plain loop, on
// random particles with inactive ones and ranges that do not end on a multiple of four. The new x, v and w must be
// bitwise the plain loop's (the same IEEE operations per element); the three sums (dissipative work, largest squared
// displacement, field work) are added in another order, so they agree to rounding (the maximum exactly).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "arkdem/integrators/kick.hpp"

namespace arkdem {
namespace {

struct Particles {
  std::vector<double> x, v, w, f, t, fd, td, inv_mass, inv_inertia, mass;
  std::vector<float> x_build;
  std::vector<std::uint8_t> active;
  Particles(std::size_t n, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    auto fill = [&](std::vector<double>& a, std::size_t m, double scale) {
      a.resize(m);
      for (double& e : a) e = scale * u(rng);
    };
    fill(x, 3 * n, 0.1); fill(v, 3 * n, 0.5); fill(w, 3 * n, 20.0);
    fill(f, 3 * n, 1e-2); fill(t, 3 * n, 1e-6); fill(fd, 3 * n, 1e-3); fill(td, 3 * n, 1e-7);
    mass.resize(n); inv_mass.resize(n); inv_inertia.resize(n); active.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      mass[i] = 1e-5 * (1.5 + u(rng));
      inv_mass[i] = i % 13 == 5 ? 0.0 : 1.0 / mass[i];  // a few fixed particles
      inv_inertia[i] = inv_mass[i] / (0.4 * 1e-6);
      active[i] = i % 7 == 3 ? 0 : 1;  // inactive ones inside groups of four
    }
    x_build.resize(3 * n);
    for (std::size_t k = 0; k < 3 * n; ++k) x_build[k] = static_cast<float>(x[k] + 1e-4 * u(rng));
  }
  KickArrays arrays(bool rot) {
    return {x.data(), v.data(), rot ? w.data() : nullptr, f.data(), rot ? t.data() : nullptr, fd.data(),
            rot ? td.data() : nullptr, inv_mass.data(), inv_inertia.data(), mass.data(), x_build.data(),
            active.data(), Vec3{0.3, -0.2, -9.81}, centre};
  }
  // the displacement measure's centre (KickArrays::centre), of the size of the displacements (1e-4)
  Vec3 centre{4e-5, -3e-5, 2e-5};
};

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(Kick, FourAtATimeIsThePlainLoop) {
  if (!kick_vectorised()) GTEST_SKIP() << "no AVX2 on this processor: kick() is the plain loop";
  const std::size_t n = 203;
  for (bool rot : {false, true})
    for (double drift : {0.0, 1.7e-5})
      for (std::size_t k0 : {0u, 1u, 6u})
        for (std::size_t k1 : {n, n - 2, std::size_t{10}}) {
          Particles a(n, 42), b(n, 42);
          const KickSums r = kick_reference(a.arrays(rot), 0.5 * 1.7e-5, drift, k0, k1);
          const KickSums s = kick(b.arrays(rot), 0.5 * 1.7e-5, drift, k0, k1);
          const std::string tag = std::string(rot ? "rot" : "no rot") + (drift ? ", drift" : "") + " [" +
                                  std::to_string(k0) + ", " + std::to_string(k1) + ")";
          EXPECT_TRUE(same_bits(a.v, b.v)) << tag;
          EXPECT_TRUE(same_bits(a.w, b.w)) << tag;
          EXPECT_TRUE(same_bits(a.x, b.x)) << tag;
          // sums in another order: agreement to rounding of the largest term's size
          EXPECT_NEAR(s.work, r.work, 1e-13 * (std::fabs(r.work) + 1e-12)) << tag;
          EXPECT_EQ(s.max_d2, r.max_d2) << tag;
          EXPECT_NEAR(s.field, r.field, 1e-13 * (std::fabs(r.field) + 1e-15)) << tag;
          for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(s.mass_dx[k], r.mass_dx[k], 1e-13 * (std::fabs(r.mass_dx[k]) + 1e-18)) << tag;
          if (drift) EXPECT_GT(r.max_d2, 0) << tag;
          EXPECT_NE(r.work, 0) << tag;
        }
}

// Both kicks of a promised step in one pass (kick_twice: a closing kick, then each chunk's opening kick and drift)
// against the separate calls: every x, v, w and every sum bitwise, with inactive particles in groups of four and
// ranges whose last chunk is partial and does not end on a multiple of four.
TEST(Kick, TwoKicksInOnePassAreTheSeparateCalls) {
  const std::size_t n = 203, chunk = 16;
  const double c1 = 0.5 * 1.7e-5, c2 = 0.5 * 1.3e-5, drift = 1.3e-5;
  for (bool rot : {false, true})
    for (std::size_t k0 : {0u, 4u, 32u})
      for (std::size_t k1 : {n, n - 2, std::size_t{64}}) {
        Particles a(n, 9), b(n, 9);
        const KickSums first = kick(a.arrays(rot), c1, 0, k0, k1);
        std::vector<double> parts_a, parts_b(kKickParts * ((k1 - k0 + chunk - 1) / chunk), -1.0);
        for (std::size_t c0 = k0; c0 < k1; c0 += chunk) {
          const KickSums s = kick(a.arrays(rot), c2, drift, c0, std::min(k1, c0 + chunk));
          parts_a.insert(parts_a.end(), {s.work, s.max_d2, s.field, s.mass_dx.x, s.mass_dx.y, s.mass_dx.z});
        }
        const KickSums both = kick_twice(b.arrays(rot), c1, c2, drift, k0, k1, chunk, parts_b.data());
        const std::string tag = std::string(rot ? "rot" : "no rot") + " [" + std::to_string(k0) + ", " +
                                std::to_string(k1) + ")";
        EXPECT_TRUE(same_bits(a.v, b.v)) << tag;
        EXPECT_TRUE(same_bits(a.w, b.w)) << tag;
        EXPECT_TRUE(same_bits(a.x, b.x)) << tag;
        EXPECT_TRUE(same_bits(parts_a, parts_b)) << tag;
        EXPECT_EQ(std::memcmp(&first.work, &both.work, sizeof(double)), 0) << tag << ": " << first.work << " " << both.work;
        EXPECT_NE(first.work, 0) << tag;
      }
}

// With a limit on the squared displacements (the neighbour list's rebuild test), kick_twice may give a chunk a bound
// in place of its exact largest squared displacement, but only a bound that stays within the limit: a chunk whose
// exact value exceeds the limit gets the exact value, and every other chunk a number from its exact value up to the
// limit. So "is any displacement beyond the limit?" has the same answer. Limits below, between and above the
// chunks' exact values (both branches taken); everything else bitwise as without the limit.
TEST(Kick, TwoKicksInOnePassBoundOnlyBelowTheLimit) {
  const std::size_t n = 203, chunk = 16;
  const double c1 = 0.5 * 1.7e-5, c2 = 0.5 * 1.3e-5, drift = 1.3e-5;
  const std::size_t nc = (n + chunk - 1) / chunk;
  for (bool rot : {false, true}) {
    Particles a(n, 9);
    std::vector<double> exact(kKickParts * nc);
    kick_twice(a.arrays(rot), c1, c2, drift, 0, n, chunk, exact.data(), -1.0);
    std::vector<double> d2;
    for (std::size_t k = 0; k < nc; ++k) d2.push_back(exact[kKickParts * k + 1]);
    std::sort(d2.begin(), d2.end());
    ASSERT_LT(d2.front(), d2.back());
    int bounded = 0, measured = 0;
    for (double limit : {0.5 * d2.front(), d2[nc / 2], 2.0 * d2.back()}) {
      Particles b(n, 9);
      std::vector<double> parts(kKickParts * nc);
      kick_twice(b.arrays(rot), c1, c2, drift, 0, n, chunk, parts.data(), limit);
      Particles c(n, 9);
      std::vector<double> plain(kKickParts * nc);
      kick_twice(c.arrays(rot), c1, c2, drift, 0, n, chunk, plain.data(), -1.0);
      EXPECT_TRUE(same_bits(b.x, c.x) && same_bits(b.v, c.v) && same_bits(b.w, c.w));
      for (std::size_t k = 0; k < nc; ++k) {
        const double* p = &parts[kKickParts * k];
        const double e = exact[kKickParts * k + 1], got = p[1];
        EXPECT_EQ(std::memcmp(p, &plain[kKickParts * k], sizeof(double)), 0);  // work
        EXPECT_EQ(std::memcmp(p + 2, &plain[kKickParts * k + 2], 4 * sizeof(double)), 0);  // field, mass_dx
        if (e > limit) {
          EXPECT_EQ(got, e) << "chunk " << k << ", limit " << limit;
        } else {
          EXPECT_GE(got, e) << "chunk " << k;
          EXPECT_LE(got, limit) << "chunk " << k;
        }
        bounded += got != e;
        measured += e > limit;
      }
    }
    EXPECT_GT(bounded, 0);
    EXPECT_GT(measured, 0);
  }
}

// kick_twice vouches for the finiteness of the new x and w (the force sweep then skips its own check): a NaN or an
// infinity in any array it reads, for an active particle in a group of four, in a group with an inactive particle
// or in the range's tail, makes `finite` false; one in an inactive particle does not.
TEST(Kick, TwoKicksInOnePassFindNonFiniteValues) {
  const std::size_t n = 203, chunk = 16;
  const double c1 = 0.5 * 1.7e-5, c2 = 0.5 * 1.3e-5, drift = 1.3e-5;
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  auto finite_after = [&](bool rot, auto&& spoil) {
    Particles a(n, 9);
    spoil(a);
    std::vector<double> parts(kKickParts * ((n + chunk - 1) / chunk));
    return kick_twice(a.arrays(rot), c1, c2, drift, 0, n, chunk, parts.data()).finite;
  };
  for (bool rot : {false, true}) {
    EXPECT_TRUE(finite_after(rot, [](Particles&) {}));
    // particles 40 and 43: the first and last of a group of four active ones (their components in the first and the
    // last of its three registers); 2: its group holds inactive 3; 201: the tail (203 = 50 * 4 + 3)
    for (std::size_t i : {std::size_t{40}, std::size_t{43}, std::size_t{2}, std::size_t{201}}) {
      const std::string tag = std::string(rot ? "rot" : "no rot") + ", particle " + std::to_string(i);
      EXPECT_FALSE(finite_after(rot, [i, nan](Particles& a) { a.x[3 * i + 1] = nan; })) << tag;
      EXPECT_FALSE(finite_after(rot, [i, inf](Particles& a) { a.v[3 * i + 2] = inf; })) << tag;
      EXPECT_FALSE(finite_after(rot, [i, nan](Particles& a) { a.f[3 * i] = nan; })) << tag;
      if (rot) {
        EXPECT_FALSE(finite_after(rot, [i, nan](Particles& a) { a.w[3 * i] = nan; })) << tag;
        EXPECT_FALSE(finite_after(rot, [i, inf](Particles& a) { a.t[3 * i + 1] = -inf; })) << tag;
      }
    }
    EXPECT_FALSE(finite_after(rot, [inf](Particles& a) { a.f[3 * 18] = inf; a.inv_mass[18] = 0; }));  // 0 inf: NaN
    EXPECT_TRUE(finite_after(rot, [nan](Particles& a) { a.v[3 * 3] = nan; a.x[3 * 10] = nan; }));  // 3, 10: inactive
  }
}

// The plain loop itself against the formulas written out for one particle (the reference the fast loop is held to).
TEST(Kick, PlainLoopDoesWhatItSays) {
  Particles a(5, 7);
  a.active.assign(5, 1);
  const Particles before = a;
  const double c = 0.25, drift = 0.5;
  const KickSums r = kick_reference(a.arrays(true), c, drift, 2, 3);
  for (int k = 0; k < 3; ++k) {
    const double v_new = before.v[6 + k] + c * before.inv_mass[2] * before.f[6 + k];
    EXPECT_DOUBLE_EQ(a.v[6 + k], v_new);
    EXPECT_DOUBLE_EQ(a.w[6 + k], before.w[6 + k] + c * before.inv_inertia[2] * before.t[6 + k]);
    EXPECT_DOUBLE_EQ(a.x[6 + k], before.x[6 + k] + drift * v_new);
    EXPECT_EQ(a.v[3 + k], before.v[3 + k]);  // outside the range: untouched
  }
  double work = 0, rel = 0;
  const double g[3] = {0.3, -0.2, -9.81};
  double field = 0;
  Vec3 moved{};
  for (int k = 0; k < 3; ++k) {
    work += before.fd[6 + k] * (before.v[6 + k] + a.v[6 + k]) + before.td[6 + k] * (before.w[6 + k] + a.w[6 + k]);
    const double e = a.x[6 + k] - static_cast<double>(before.x_build[6 + k]);
    rel += (e - a.centre[k]) * (e - a.centre[k]);
    field += before.mass[2] * g[k] * (a.x[6 + k] - before.x[6 + k]);
    moved[k] = before.mass[2] * (a.x[6 + k] - before.x[6 + k]);
  }
  EXPECT_NEAR(r.work, work, 1e-12 * std::fabs(work));
  EXPECT_NEAR(r.max_d2, rel, 1e-12 * rel);  // the measure |e - u|^2 (KickSums::max_d2)
  EXPECT_NEAR(r.field, field, 1e-9 * std::fabs(field));
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.mass_dx[k], moved[k], 1e-9 * std::fabs(moved[k]));
}

}  // namespace
}  // namespace arkdem
