// The sweep's compaction (neighbor/compact.hpp): which candidate pairs touch. The plain loop against the definition
// written out here (both particles active, not bonded, minimum-image distance below the sum of the radii), and the
// 8-candidate AVX-512 loop against the plain loop: the same contact list in the same order, the same touch flags,
// histories and rates zeroed on every candidate of the range and nothing written outside it. Random polydisperse
// particles with inactive ones, bonded pairs, periodic axes, distances on the boundary (touching exactly at the
// radius sum: not a contact), and ranges that neither start nor end on a multiple of eight.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "arkdem/neighbor/compact.hpp"

namespace arkdem {
namespace {

struct Candidates {
  std::vector<Vec3> x;
  std::vector<double> radius;
  std::vector<std::uint8_t> active, bonded;
  std::vector<PositionRadius> records;
  std::vector<std::uint32_t> first, second;
  PeriodicBox box;

  // `base` particles spread at random, and for each candidate a particle of its own placed near one of them.
  Candidates(std::size_t base, std::size_t pairs, bool periodic, unsigned seed) {
    const std::size_t n = base + pairs;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double side = 0.02;
    if (periodic) {
      box.periodic[0] = box.periodic[2] = true;
      box.lo = {0, 0, 0};
      box.length = {side, side, side};
    }
    for (std::size_t i = 0; i < n; ++i) {
      x.push_back({side * u(rng), side * u(rng), side * u(rng)});
      radius.push_back(1e-3 * (0.2 + 1.8 * u(rng)));  // a radius ratio of up to 10
      active.push_back(u(rng) < 0.9);
    }
    // Candidate pairs (i, base + p), sorted by first as the list is; most at a random distance around contact.
    for (std::size_t p = 0; p < pairs; ++p) {
      const std::uint32_t i = static_cast<std::uint32_t>(u(rng) * static_cast<double>(base));
      const std::uint32_t j = static_cast<std::uint32_t>(base + p);
      if (p % 5 != 4) {  // (the others stay where they were put: mostly far)
        const double rsum = radius[i] + radius[j];
        const double d = rsum * (0.7 + 0.6 * u(rng));
        const double th = std::acos(2 * u(rng) - 1), ph = 2 * 3.141592653589793 * u(rng);
        Vec3 e{std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)};
        x[j] = x[i] + d * e;
        if (periodic && p % 3 == 0) x[j].x += side;  // a contact only through the periodic image
      }
      if (p % 17 == 8) {  // exactly at the radius sum along an axis: d^2 == rsum^2 is not a contact
        radius[j] = 1.25e-3 - radius[i];
        x[j] = x[i] + Vec3{0.0, 0.0, radius[i] + radius[j]};
      }
      first.push_back(i);
      second.push_back(j);
    }
    std::vector<std::size_t> order(pairs);
    for (std::size_t p = 0; p < pairs; ++p) order[p] = p;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return first[a] < first[b]; });
    std::vector<std::uint32_t> f(pairs), s(pairs);
    for (std::size_t p = 0; p < pairs; ++p) { f[p] = first[order[p]]; s[p] = second[order[p]]; }
    first = f; second = s;
    for (std::size_t p = 0; p < pairs; ++p) bonded.push_back(p % 11 == 3);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t i = 0; i < n; ++i) records.push_back({x[i].x, x[i].y, x[i].z, active[i] ? radius[i] : nan});
  }
  CompactInput input(bool with_bonds) const {
    return {first.data(), second.data(), x.data(), radius.data(), active.data(), records.data(),
            with_bonds ? bonded.data() : nullptr, box};
  }
};

struct Outputs {
  std::vector<std::uint32_t> contacts;
  std::vector<std::uint8_t> touch;
  std::vector<Vec3> history, rate;
  explicit Outputs(std::size_t pairs) : contacts(pairs, 7u), touch(pairs, 9), history(pairs, Vec3{1, 2, 3}), rate(pairs, Vec3{4, 5, 6}) {}
  CompactOutput output(bool hist, bool rates) {
    return {contacts.data(), touch.data(), hist ? history.data() : nullptr, rates ? rate.data() : nullptr};
  }
};

bool same(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

TEST(Compaction, PlainLoopIsTheDefinition) {
  for (bool periodic : {false, true}) {
    const Candidates c(300, 1000, periodic, periodic ? 7u : 3u);
    Outputs o(c.first.size());
    const std::uint32_t p0 = 13, p1 = 990;
    const std::uint32_t nc = compact_reference(c.input(true), p0, p1, o.output(true, true));
    std::vector<std::uint32_t> expect;
    std::size_t through_image = 0;
    for (std::uint32_t p = p0; p < p1; ++p) {
      const std::uint32_t i = c.first[p], j = c.second[p];
      Vec3 d = c.x[i] - c.x[j];
      if (periodic) {  // the nearest image, written out (x and z periodic)
        const double l = 0.02;
        d.x -= l * std::round(d.x / l); d.z -= l * std::round(d.z / l);
      }
      const double rsum = c.radius[i] + c.radius[j];
      const bool t = c.active[i] && c.active[j] && !c.bonded[p] && norm2(d) < rsum * rsum;
      if (t) expect.push_back(p);
      if (t && norm2(c.x[i] - c.x[j]) >= rsum * rsum) ++through_image;
      EXPECT_EQ(o.touch[p], t ? 1 : 0) << p;
      EXPECT_TRUE(same(o.history[p], Vec3{}) && same(o.rate[p], Vec3{})) << p;
    }
    ASSERT_EQ(nc, expect.size());
    EXPECT_TRUE(std::equal(expect.begin(), expect.end(), o.contacts.begin()));
    // the scene exercises what it should: many contacts and many non-contacts, contacts through an image
    EXPECT_GT(nc, 200u);
    EXPECT_LT(nc, 800u);
    if (periodic) EXPECT_GT(through_image, 20u);
    // nothing outside the range
    for (std::uint32_t p = 0; p < p0; ++p) EXPECT_EQ(o.touch[p], 9);
    for (std::uint32_t p = p1; p < c.first.size(); ++p) EXPECT_TRUE(same(o.history[p], Vec3{1, 2, 3}));
  }
}

TEST(Compaction, EightAtATimeIsThePlainLoop) {
  if (!compact_vectorised()) GTEST_SKIP() << "no AVX-512 on this processor: compact() is the plain loop";
  for (bool periodic : {false, true})
    for (bool bonds : {false, true})
      for (int outputs = 0; outputs < 3; ++outputs)
        for (auto [p0, p1] : {std::pair<std::uint32_t, std::uint32_t>{0, 2000}, {5, 1999}, {37, 44}, {3, 9}, {100, 100}}) {
          const Candidates c(500, 2000, periodic, 11u + (periodic ? 1u : 0u));
          Outputs a(c.first.size()), b(c.first.size());
          const bool hist = outputs > 0, rates = outputs > 1;
          const std::uint32_t na = compact_reference(c.input(bonds), p0, p1, a.output(hist, rates));
          const std::uint32_t nb = compact(c.input(bonds), p0, p1, b.output(hist, rates));
          ASSERT_EQ(na, nb) << periodic << bonds << outputs << " " << p0 << " " << p1;
          EXPECT_TRUE(std::equal(a.contacts.begin(), a.contacts.begin() + na, b.contacts.begin()));
          EXPECT_EQ(a.touch, b.touch);
          for (std::size_t p = 0; p < c.first.size(); ++p)
            ASSERT_TRUE(same(a.history[p], b.history[p]) && same(a.rate[p], b.rate[p])) << p;
          if (p1 - p0 > 1000) EXPECT_GT(na, 500u);
        }
}

// The wall list's compaction (compact_walls): particles in a box near five planes (axis-aligned and tilted), some
// inactive, some exactly at their radius from a plane (not a contact), ranges off multiples of eight.
struct WallCandidates {
  std::vector<Vec3> x, point, normal;
  std::vector<double> radius;
  std::vector<std::uint8_t> active;
  std::vector<PositionRadius> records, wall_records;
  std::vector<std::uint32_t> particle, wall;
  explicit WallCandidates(std::size_t n, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double side = 0.02, c = 1.0 / std::sqrt(1.04);
    point = {{0, 0, 0}, {side, 0, 0}, {0, 0, 0}, {0, side, 0}, {0, 0, 0}};
    normal = {{1, 0, 0}, {-1, 0, 0}, {0, 0, 1}, {0, -1, 0}, {c, 0, 0.2 * c}};
    for (std::size_t k = 0; k < point.size(); ++k) {
      wall_records.push_back({point[k].x, point[k].y, point[k].z, 0.0});
      wall_records.push_back({normal[k].x, normal[k].y, normal[k].z, 0.0});
    }
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t k = static_cast<std::uint32_t>(u(rng) * static_cast<double>(point.size()));
      const double r = 1e-3 * (0.2 + 1.8 * u(rng));
      // a point of the plane, moved along the normal by 0.5 r .. 1.5 r (or by exactly r)
      const Vec3 e1 = std::fabs(normal[k].x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
      const Vec3 t1 = cross(normal[k], e1), t2 = cross(normal[k], t1);
      const double h = i % 13 == 6 ? r : r * (0.5 + u(rng));
      Vec3 p = point[k] + (side * u(rng)) * t1 + (side * u(rng)) * t2 + h * normal[k];
      if (i % 13 == 6) p = point[k] + h * normal[k];  // on the plane's point: the distance is exactly r
      x.push_back(p);
      radius.push_back(r);
      active.push_back(u(rng) < 0.9);
      particle.push_back(static_cast<std::uint32_t>(i));
      wall.push_back(k);
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t i = 0; i < n; ++i) records.push_back({x[i].x, x[i].y, x[i].z, active[i] ? radius[i] : nan});
  }
  WallCompactInput input() const {
    return {particle.data(), wall.data(), x.data(), radius.data(), active.data(), wall_records.data(), records.data()};
  }
};

TEST(Compaction, WallsPlainLoopIsTheDefinition) {
  const WallCandidates c(1000, 5u);
  Outputs o(c.particle.size());
  const std::uint32_t q0 = 13, q1 = 990;
  const std::uint32_t nc = compact_walls_reference(c.input(), q0, q1, o.output(true, true));
  std::vector<std::uint32_t> expect;
  std::size_t exact = 0;
  for (std::uint32_t q = q0; q < q1; ++q) {
    const std::uint32_t i = c.particle[q], k = c.wall[q];
    const Vec3 d = c.x[i] - c.point[k];
    const double dist = d.x * c.normal[k].x + d.y * c.normal[k].y + d.z * c.normal[k].z;
    const bool t = c.active[i] && dist < c.radius[i];
    if (t) expect.push_back(q);
    exact += c.active[i] && dist == c.radius[i];
    EXPECT_EQ(o.touch[q], t ? 1 : 0) << q;
    EXPECT_TRUE(same(o.history[q], Vec3{}) && same(o.rate[q], Vec3{})) << q;
  }
  ASSERT_EQ(nc, expect.size());
  EXPECT_TRUE(std::equal(expect.begin(), expect.end(), o.contacts.begin()));
  EXPECT_GT(nc, 300u);
  EXPECT_LT(nc, 700u);
  EXPECT_GT(exact, 20u);  // at exactly the radius: not a contact
  for (std::uint32_t q = 0; q < q0; ++q) EXPECT_EQ(o.touch[q], 9);
  for (std::uint32_t q = q1; q < c.particle.size(); ++q) EXPECT_TRUE(same(o.history[q], Vec3{1, 2, 3}));
}

TEST(Compaction, WallsEightAtATimeIsThePlainLoop) {
  if (!compact_vectorised()) GTEST_SKIP() << "no AVX-512 on this processor: compact_walls() is the plain loop";
  for (int outputs = 0; outputs < 3; ++outputs)
    for (auto [q0, q1] : {std::pair<std::uint32_t, std::uint32_t>{0, 2000}, {5, 1999}, {37, 44}, {3, 9}, {100, 100}}) {
      const WallCandidates c(2000, 9u);
      Outputs a(c.particle.size()), b(c.particle.size());
      const bool hist = outputs > 0, rates = outputs > 1;
      const std::uint32_t na = compact_walls_reference(c.input(), q0, q1, a.output(hist, rates));
      const std::uint32_t nb = compact_walls(c.input(), q0, q1, b.output(hist, rates));
      ASSERT_EQ(na, nb) << outputs << " " << q0 << " " << q1;
      EXPECT_TRUE(std::equal(a.contacts.begin(), a.contacts.begin() + na, b.contacts.begin()));
      EXPECT_EQ(a.touch, b.touch);
      for (std::size_t q = 0; q < c.particle.size(); ++q)
        ASSERT_TRUE(same(a.history[q], b.history[q]) && same(a.rate[q], b.rate[q])) << q;
      if (q1 - q0 > 1000) EXPECT_GT(na, 700u);
    }
}

}  // namespace
}  // namespace arkdem
