// Energy conservation and balance, domain exit, instability detection.
#include <gtest/gtest.h>

#include <limits>

#include <cmath>
#include <cstring>
#include <omp.h>
#include <set>
#include <string>
#include <vector>

#include "arkdem/simulator.hpp"
#include "arkdem/timestep.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {
json box_walls(double lx, double ly, double lz, const std::string& mat = "rigid") {
  json w = json::array();
  w.push_back({{"type", "plane"}, {"point", {0, 0, 0}}, {"normal", {1, 0, 0}}, {"material", mat}});
  w.push_back({{"type", "plane"}, {"point", {lx, 0, 0}}, {"normal", {-1, 0, 0}}, {"material", mat}});
  w.push_back({{"type", "plane"}, {"point", {0, 0, 0}}, {"normal", {0, 1, 0}}, {"material", mat}});
  w.push_back({{"type", "plane"}, {"point", {0, ly, 0}}, {"normal", {0, -1, 0}}, {"material", mat}});
  w.push_back({{"type", "plane"}, {"point", {0, 0, 0}}, {"normal", {0, 0, 1}}, {"material", mat}});
  w.push_back({{"type", "plane"}, {"point", {0, 0, lz}}, {"normal", {0, 0, -1}}, {"material", mat}});
  return w;
}
// 6x6x6 particles of r = 1 mm on a 2.4 mm lattice in a closed box, random velocities of 0.5 m/s.
json gas_in_a_box(const json& interactions, json sim) {
  return json{{"materials", {material("m", 2500, 1e7, 0.3)}},
              {"interactions", interactions},
              {"generators", {{{"type", "lattice"}, {"packing", "sc"}, {"counts", {6, 6, 6}}, {"spacing", 2.4e-3},
                               {"origin", {1.2e-3, 1.2e-3, 1.2e-3}}, {"radius", 1e-3}, {"material", "m"},
                               {"random_velocity", {{"amplitude", 0.5}, {"seed", 7}}}}}},
              {"walls", box_walls(14.4e-3, 14.4e-3, 14.4e-3)},
              {"simulator", sim}};
}
}  // namespace

namespace {
// Largest |E(t) - E0| / E0 over the run of the elastic, frictionless gas at dt = fraction x T_Rayleigh.
double worst_energy_error(double fraction) {
  json sim = simulator(0, 1e-3, 0.05);
  sim["simulation_step"] = {{"fraction_of_recommended", fraction}};
  Simulator s(make_scene(gas_in_a_box({hertz("m", "m", 1.0), hertz("m", "rigid", 1.0)}, sim)));
  const double e0 = s.system().initial_energy();
  EXPECT_GT(e0, 0);
  double worst = 0;
  std::size_t contacts = 0;
  while (!s.finished()) {
    EXPECT_FALSE(s.step());
    contacts = std::max(contacts, s.system().forces().touching);
    const Energies e = s.system().energies();
    worst = std::max(worst, std::fabs(e.mechanical() - e0) / e0);
    EXPECT_EQ(e.dissipated, 0.0);
  }
  EXPECT_GT(contacts, 5u);
  return worst;
}
}  // namespace

TEST(Energy, ElasticFrictionlessBoxConservesEnergy) {
  // Hertz, e = 1, mu = 0, no gravity: the only error is the integrator's. Velocity Verlet's energy error is
  // bounded and second order in dt: measured 2.6e-4 at 0.1 T_Rayleigh and 5.2e-5 at 0.05 T_Rayleigh (the worst
  // point over every step, so the ratio scatters around 4). Tolerances: 5e-4 at 0.1 T_Rayleigh, and halving the
  // step must divide the error by 3 to 6 (first order would give 2, third order 8).
  const double coarse = worst_energy_error(0.1), fine = worst_energy_error(0.05);
  EXPECT_LT(coarse, 5e-4);
  EXPECT_GT(coarse / fine, 3.0);
  EXPECT_LT(coarse / fine, 6.0);
}

TEST(Energy, BalanceClosesWithDampingFrictionAndGravity) {
  // Linear springs with damping, sliding friction and gravity: kinetic + elastic + dissipated equals the initial
  // energy plus the work of gravity. The dissipation is booked as the work of the viscous forces over each kick
  // and the slip loss of each evaluation, so the balance closes to the integrator's error (tolerance 1e-3 of the
  // energy that flowed; measured 2.5e-4, the Verlet error of the collisions at this step).
  json sim = simulator(2e-5, 1e-3, 0.05, {0, 0, -9.81});
  Simulator s(make_scene(gas_in_a_box({linear("m", "m", 100, 80, 0.5, 0.5), linear("m", "rigid", 100, 80, 0.5, 0.5)}, sim)));
  while (!s.finished()) ASSERT_FALSE(s.step());
  const Energies e = s.system().energies();
  const double flow = s.system().initial_energy() + std::fabs(e.external_work) + e.dissipated;
  EXPECT_GT(e.dissipated, 0.3 * flow);  // the test must exercise dissipation
  EXPECT_NEAR(e.excess(s.system().initial_energy()), 0.0, 1e-3 * flow);
  std::printf("balance residual %.3e of the energy that flowed\n", e.excess(s.system().initial_energy()) / flow);
}

TEST(Energy, HertzMindlinBalanceWithinStatedBound) {
  // Hertz-Mindlin: the tangential stiffness 8 G* sqrt(R* d) changes with the overlap while the spring is
  // stretched, which the model does not pay for, so the balance closes only to a few per cent (documented in
  // docs/physics.md). Bound 5 % of the energy that flowed; measured 3.3 %.
  json sim = simulator(0, 1e-3, 0.05, {0, 0, -9.81});
  sim["simulation_step"] = {{"fraction_of_recommended", 0.2}};
  Simulator s(make_scene(gas_in_a_box({hertz("m", "m", 0.5, 0.5, 0.02), hertz("m", "rigid", 0.5, 0.5, 0.02)}, sim)));
  while (!s.finished()) ASSERT_FALSE(s.step());
  const Energies e = s.system().energies();
  const double flow = s.system().initial_energy() + std::fabs(e.external_work) + e.dissipated;
  EXPECT_NEAR(e.excess(s.system().initial_energy()), 0.0, 0.05 * flow);
  std::printf("balance residual %.3e of the energy that flowed\n", e.excess(s.system().initial_energy()) / flow);
}

TEST(Domain, ParticleLeavingBecomesInactiveAndFrozen) {
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "m", 1.0)}},
         {"particles", {particle(0, 0, 0, 1.0, 0, 0, 1e-3, "m"), particle(-5e-3, 0, 0, 1.0, 0, 0, 1e-3, "m"),
                        particle(0, 5e-3, 0, 0, 0, 0, 1e-3, "m")}},
         {"simulator", simulator(1e-4, 1e-3, 0.02)}};
  j["simulator"]["simulation_domain"] = {{"min", {-0.01, -0.01, -0.01}}, {"max", {0.01055, 0.01, 0.01}}};
  Simulator s(make_scene(j));
  // Particle 0 crosses x = 0.01055 between the steps at t = 0.0105 and 0.0106; particle 1 between 0.0155 and 0.0156.
  while (!s.finished()) {
    ASSERT_FALSE(s.step());
    const double t = s.time();
    const auto& st = s.system().state();
    EXPECT_EQ(st.active[0] != 0, t < 0.01055) << t;
    EXPECT_EQ(st.active[1] != 0, t < 0.01555) << t;
    EXPECT_TRUE(st.active[2]);
    for (std::size_t p = 0; p < s.system().pairs().size(); ++p) {
      if (!st.active[0]) EXPECT_NE(s.system().pairs().first[p], 0u);
    }
  }
  // Frozen where it left: particle 1 stopped just outside and particle 0 is not dragged along.
  const auto& st = s.system().state();
  EXPECT_NEAR(st.x[0].x, 0.0106, 1e-12);
  EXPECT_NEAR(st.x[1].x, 0.0106, 1e-12);  // -5e-3 + 0.0156
  // Both would now overlap completely, but inactive particles never interact.
  EXPECT_EQ(norm(s.system().forces().force[0]), 0.0);
  EXPECT_GT(s.system().energies().removed, 0.0);
}

// A particle that leaves the domain while it still touches another stops acting at once, not only at the next
// neighbour-list build: its pair stays in the list, and the sweep's position records give an inactive particle a
// NaN radius, so the pair never counts as touching. Two spheres pressed together (overlap 0.02 r) push each other
// apart; the leaving one's centre crosses the domain's edge at x = 1.985 r while they still overlap by 0.01 r.
TEST(Domain, ParticleLeavingWhileTouchingStopsPushingAtOnce) {
  const double r = 1e-3;
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "m", 1.0)}},
         {"particles", {particle(1.98 * r, 0, 0, 0, 0, 0, r, "m"), particle(0, 0, 0, 0, 0, 0, r, "m")}},
         {"simulator", simulator(1e-7, 1e-3, 1e-3)}};
  j["simulator"]["simulation_domain"] = {{"min", {-0.01, -0.01, -0.01}}, {"max", {1.985 * r, 0.01, 0.01}}};
  // and nine spheres at rest in a row nearby (2.2 r apart: candidates that never touch), so that the block has
  // eight candidates and the vector compaction runs
  for (int k = 0; k < 9; ++k) j["particles"].push_back(particle(-5 * r, 0, (-9 + 2.2 * k) * r, 0, 0, 0, r, "m"));
  Simulator s(make_scene(j));
  while (!s.finished() && s.system().state().active[0]) ASSERT_FALSE(s.step());
  ASSERT_FALSE(s.system().state().active[0]);
  const auto& st = s.system().state();
  ASSERT_LT(norm(st.x[1] - st.x[0]), 2 * r);  // still overlapping
  const std::size_t builds = s.system().rebuilds();
  ASSERT_EQ(s.system().pairs().size(), 9u);  // the pair is still a candidate (and the row's eight)
  ASSERT_EQ(s.system().pairs().first[0], 0u);
  ASSERT_EQ(s.system().pairs().second[0], 1u);
  const Vec3 v1 = st.v[1];
  EXPECT_LT(v1.x, 0.0);  // pushed away from the leaving sphere
  for (int k = 0; k < 20; ++k) {
    ASSERT_FALSE(s.step());
    EXPECT_EQ(norm(s.system().forces().force[1]), 0.0) << k;
    EXPECT_EQ(s.system().forces().touching, 0u) << k;
  }
  EXPECT_EQ(s.system().rebuilds(), builds);  // no list build removed the pair meanwhile
  EXPECT_EQ(s.system().state().v[1].x, v1.x);  // nothing acted on the other sphere since
}

TEST(Instability, LargeStepIsDetectedByOverlap) {
  // 5 T_Rayleigh: a wall impact overshoots far into the wall within one step.
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "rigid", 1.0)}},
         {"particles", {particle(0, 0, 1.05e-3, 0, 0, -5.0, 1e-3, "m")}},
         {"walls", {floor_wall()}},
         {"simulator", simulator(0, 1e-3, 1e-2)}};
  j["simulator"]["simulation_step"] = {{"fraction_of_recommended", 5.0}};
  Simulator s(make_scene(j));
  std::optional<Instability> bad;
  while (!s.finished() && !(bad = s.step())) {}
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->particle, 0);
  EXPECT_NE(bad->cause.find("overlap"), std::string::npos) << bad->cause;
}

TEST(Instability, NonFiniteValuesAreDetected) {
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "m", 1.0)}},
         {"particles", {particle(0, 0, 0, 0, 0, 0, 1e-3, "m"), particle(1, 0, 0, 1e308, 0, 0, 1e-3, "m"),
                        particle(2, 0, 0, 1e308, 0, 0, 1e-3, "m")}},
         {"simulator", simulator(10.0, 10.0, 100.0)}};
  Simulator s(make_scene(j));
  auto bad = s.step();  // x = 1 + 1e308 * 10 overflows
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->particle, 1);  // the lowest-numbered particle with a non-finite value
  EXPECT_NE(bad->cause.find("non-finite"), std::string::npos);
}

// Each checked array on its own, in a system of several sweep blocks (the block check runs eight numbers at a time
// where it can, then the particles of a failing block one by one): a NaN angular velocity, an infinite velocity
// and a NaN position of particles without contacts, at places that are not multiples of four, are each found, the
// lowest-numbered first; an inactive particle's values do not count.
TEST(Instability, NonFiniteValueOfEachArrayIsFound) {
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "m", 0.5, 0.3)}},
         {"generators", {{{"type", "lattice"}, {"packing", "sc"}, {"counts", {15, 15, 14}}, {"spacing", 3e-3},
                          {"origin", {2e-3, 2e-3, 2e-3}}, {"radius", 1e-3}, {"material", "m"}}}},
         {"simulator", simulator(0, 1e-3, 1e-3)}};
  j["simulator"]["simulation_step"] = {{"fraction_of_recommended", 0.2}};
  Simulator s(make_scene(j));
  DemSystem& sys = s.system();
  ASSERT_GE(sys.state().size(), 3 * sys.block_size());
  ASSERT_FALSE(sys.state().w.empty());
  auto found = [&sys] { sys.compute_forces(0.0); return sys.forces().nonfinite_particle; };
  EXPECT_EQ(found(), -1);
  sys.state().w[2051].y = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(found(), 2051);
  sys.state().v[1027].z = std::numeric_limits<double>::infinity();
  EXPECT_EQ(found(), 1027);
  sys.state().x[3001].x = std::numeric_limits<double>::quiet_NaN();
  sys.state().w[2051].y = 0;
  sys.state().v[1027].z = 0;
  EXPECT_EQ(found(), 3001);
  sys.state().active[3001] = 0;
  EXPECT_EQ(found(), -1);
}

TEST(Instability, EnergyGrowthOfAnUnstableStepIsDetected) {
  // A particle resting on a linear spring under gravity, integrated at h w0 = 2.2 > 2 (velocity Verlet's
  // stability limit): the oscillation grows by about 2.6x per step. The overlap limit is raised so that the energy
  // criterion must see it first.
  const double kn = 1e4, r = 1e-3, m = 4.0 / 3.0 * M_PI * r * r * r * 2500, w0 = std::sqrt(kn / m), h = 2.2 / w0;
  const double rest = m * 9.81 / kn;
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {linear("m", "rigid", kn, 0, 1.0)}},
         {"particles", {particle(0, 0, r - 1.01 * rest, 0, 0, 0, r, "m")}},
         {"walls", {floor_wall()}},
         {"simulator", simulator(h, h, 1000 * h, {0, 0, -9.81})}};
  j["simulator"]["instability"] = {{"max_overlap_fraction", 1.0}};
  Simulator s(make_scene(j));
  std::optional<Instability> bad;
  while (!s.finished() && !(bad = s.step()) && !(bad = s.check_energy())) {}
  ASSERT_TRUE(bad);
  EXPECT_NE(bad->cause.find("energy"), std::string::npos) << bad->cause;
  EXPECT_LT(s.steps_done(), 40u);
}

class Periodic : public ::testing::TestWithParam<std::string> {};

TEST_P(Periodic, ElasticLatticeConservesMomentumAndEnergy) {
  // An fcc lattice filling a fully periodic box (an infinite lattice), pre-compressed by 0.5 %, random velocities
  // plus a drift that carries every particle across the boundaries several times. Frictionless Hertz, e = 1.
  // Momentum: pair forces are equal and opposite, so the total is conserved to round-off (tolerance 1e-12 of
  // sum m |v|). Energy: velocity Verlet's bounded error, 1e-4 of the initial energy at 0.05 T_Rayleigh (measured
  // 9.1e-6; momentum drift measured 7e-16).
  const double s = 1.99e-3, a = s * std::sqrt(2.0), L = 4 * a;
  json gen{{"type", "lattice"}, {"packing", "fcc"}, {"counts", {4, 4, 4}}, {"spacing", s}, {"origin", {0.1e-3, 0.1e-3, 0.1e-3}},
           {"radius", 1e-3}, {"material", "m"}, {"velocity", {2.0, 1.0, 0.5}},
           {"random_velocity", {{"amplitude", 0.2}, {"seed", 9}}}};
  json sim = simulator(0, 1e-3, 0.01);
  sim["simulation_step"] = {{"fraction_of_recommended", 0.05}};
  sim["simulation_domain"] = {{"min", {0, 0, 0}}, {"max", {L, L, L}}, {"periodic", {true, true, true}}};
  sim["integrator"] = GetParam();
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}}, {"interactions", {hertz("m", "m", 1.0)}},
         {"generators", {gen}}, {"simulator", sim}};
  Simulator sm(make_scene(j));
  auto momentum = [&] {
    Vec3 p{};
    double scale = 0;
    for (std::size_t i = 0; i < sm.system().state().size(); ++i) {
      p += sm.system().props().mass[i] * sm.system().state().v[i];
      scale += sm.system().props().mass[i] * norm(sm.system().state().v[i]);
    }
    return std::pair{p, scale};
  };
  const auto [p0, scale] = momentum();
  const double e0 = sm.system().initial_energy();
  const std::vector<Vec3> x_start = sm.system().state().x;
  double worst = 0;
  std::size_t most = 0;
  while (!sm.finished()) {
    ASSERT_FALSE(sm.step());
    worst = std::max(worst, std::fabs(sm.system().energies().mechanical() - e0) / e0);
    most = std::max(most, sm.system().forces().touching);
  }
  EXPECT_GE(most, 256u * 6);  // every lattice bond touches, across the boundaries too (12 neighbours, half counted)
  const auto [p1, _] = momentum();
  EXPECT_LT(norm(p1 - p0), 1e-12 * scale);
  EXPECT_LT(worst, 1e-4);
  std::printf("periodic lattice: momentum drift %.3e of sum m|v|, worst energy error %.3e\n", norm(p1 - p0) / scale, worst);
  // Every particle crossed the box (drift 2 m/s x 0.01 s = 20 mm = 1.78 L along x) and is still active.
  for (std::size_t i = 0; i < sm.system().state().size(); ++i) {
    EXPECT_TRUE(sm.system().state().active[i]);
    EXPECT_GT(sm.system().unwrapped(i).x - x_start[i].x, 1.5 * L);
  }
  // Rebuilds as the lattice crosses the box, its positions wrapped at each build (with velocity Verlet too, whose
  // test measures the pairs from the common drift: a periodic box keeps the positions within a skin of it).
  EXPECT_GT(sm.system().rebuilds(), 10u);
}

INSTANTIATE_TEST_SUITE_P(Integrators, Periodic, ::testing::Values("verlet", "arkode:RK4"),
                         [](const auto& info) { return info.param == "verlet" ? std::string("verlet") : std::string("rk4"); });

class RollingSphere : public ::testing::TestWithParam<std::string> {};

TEST_P(RollingSphere, RollsDownAnInclineAtFiveSevenths) {
  // A solid sphere on an incline (gravity tilted by 20 deg) with mu = 0.5 > (2/7) tan 20 deg rolls without slipping:
  // a = (5/7) g sin(theta) (rigid-body mechanics, I = 2/5 m R^2); frictionless sliding would give g sin(theta).
  // The sphere travels ~3 mm, many times the 0.5 mm skin: the wall contact and its history are carried through ~18
  // neighbour rebuilds with RK4 (and resizes of y), 9 with velocity Verlet (its test measures a lone particle from its
  // own drift, so only the walls' bound rebuilds: every skin travelled instead of every half skin). Measured a = 2.3961 against 2.3966 with both integrators;
  // tolerance 1 %. (This checks the rolling physics, not history transfer itself: a reset spring reloads within a
  // few steps here, so the transfer is tested directly in Neighbor.WallCandidatesAndHistoryTransfer.)
  const double theta = 20.0 * M_PI / 180, g = 9.81, r = 1e-3;
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "rigid", 0.5, 0.5)}},
         {"particles", {particle(0, 0, r - 1e-6, 0, 0, 0, r, "m")}},
         {"walls", {floor_wall()}},
         {"simulator", simulator(1e-6, 1e-3, 0.06, {g * std::sin(theta), 0, -g * std::cos(theta)})}};
  j["simulator"]["integrator"] = GetParam();
  Simulator s(make_scene(j));
  // Fit x(t) = x0 + v0 t + a t^2 / 2 over t in [0.01, 0.06] s (after the normal oscillation has died out).
  double sx = 0, st = 0, st2 = 0, st3 = 0, st4 = 0, sxt = 0, sxt2 = 0;
  int n = 0;
  while (!s.finished()) {
    ASSERT_FALSE(s.step());
    const double t = s.time();
    if (t < 0.01 || s.steps_done() % 100) continue;
    const double x = s.system().state().x[0].x;
    sx += x; st += t; st2 += t * t; st3 += t * t * t; st4 += t * t * t * t; sxt += x * t; sxt2 += x * t * t;
    ++n;
  }
  // Normal equations of the quadratic least-squares fit, solved by Cramer's rule.
  const double m[3][3] = {{double(n), st, st2}, {st, st2, st3}, {st2, st3, st4}}, b[3] = {sx, sxt, sxt2};
  auto det = [](const double a[3][3]) {
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  };
  double m2[3][3];
  std::memcpy(m2, m, sizeof m);
  for (int k = 0; k < 3; ++k) m2[k][2] = b[k];
  const double a_fit = 2 * det(m2) / det(m);
  const double a_roll = 5.0 / 7.0 * g * std::sin(theta);
  std::printf("%s: fitted a = %.5f m/s^2, rolling closed form %.5f, %zu rebuilds\n", GetParam().c_str(), a_fit, a_roll,
              s.system().rebuilds());
  EXPECT_NEAR(a_fit, a_roll, 0.01 * a_roll);
  EXPECT_GT(s.system().rebuilds(), GetParam() == "verlet" ? 5u : 10u);
  EXPECT_GT(s.system().state().w[0].y, 0.0);  // rolling in the +x direction spins about +y
}

INSTANTIATE_TEST_SUITE_P(Integrators, RollingSphere, ::testing::Values("verlet", "arkode:RK4"),
                         [](const auto& info) { return info.param == "verlet" ? std::string("verlet") : std::string("rk4"); });

namespace {
struct BalanceRun {
  State state;
  Energies energies;
  std::size_t touching = 0;
};
// `scene` with the energy balance on or off, stepped to its end on `threads` threads with the contact kernel at most
// `lanes` wide; begun: every step but the last two promised (velocity Verlet then kicks twice in one pass inside
// the sweep).
BalanceRun run_balance(json scene, bool balance, int threads, bool begun, int lanes) {
  scene["simulator"]["energy_balance"] = balance;
  const int before = omp_get_max_threads();
  omp_set_num_threads(threads);
  Simulator s(make_scene(scene));
  s.system().limit_kernel_lanes(lanes);
  BalanceRun r;
  while (!s.finished()) {
    if (begun) s.integrator().promise_next(s.steps_done() + 2 < s.total_steps() ? s.step_from(s.steps_done() + 1) : 0.0);
    EXPECT_FALSE(s.step());
    r.touching = std::max(r.touching, s.system().forces().touching);
  }
  omp_set_num_threads(before);
  r.state = s.system().state();
  r.energies = s.system().energies();
  return r;
}
bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0);
}
// On 1 and 2 threads, with and without begun steps, and at every kernel width this machine runs (the build's own,
// and the 4- and 8-lane code a portable build dispatches to: each has its own pushes and totals).
void expect_same_trajectory_without_balance(const json& scene, std::size_t min_contacts) {
  std::set<int> widths;
  {
    Simulator probe(make_scene(scene));
    for (int limit : {2, 4, 8}) {
      probe.system().limit_kernel_lanes(limit);
      widths.insert(probe.system().kernel_lanes());
    }
  }
  for (int lanes : widths)
    for (int threads : {1, 2})
      for (bool begun : {false, true}) {
        SCOPED_TRACE(std::to_string(threads) + " thread(s), begun steps " + (begun ? "on" : "off") + ", lanes " +
                     std::to_string(lanes));
        const BalanceRun on = run_balance(scene, true, threads, begun, lanes),
                         off = run_balance(scene, false, threads, begun, lanes);
        EXPECT_GT(on.touching, min_contacts);
        EXPECT_EQ(on.touching, off.touching);
        EXPECT_TRUE(same_bits(on.state.x, off.state.x));
        EXPECT_TRUE(same_bits(on.state.v, off.state.v));
        EXPECT_TRUE(same_bits(on.state.w, off.state.w));
        EXPECT_EQ(on.energies.kinetic_translational, off.energies.kinetic_translational);
        EXPECT_EQ(on.energies.external_work, off.energies.external_work);
        // booked with the balance (damped contacts dissipate), not booked without it
        EXPECT_GT(on.energies.dissipated, 0.0);
        EXPECT_TRUE(std::isfinite(on.energies.elastic));
        EXPECT_TRUE(std::isnan(off.energies.dissipated));
        EXPECT_TRUE(std::isnan(off.energies.elastic));
      }
}
}  // namespace

// Without the energy balance the vector kernel, the pushes and the kicks skip the damping forces and the energies:
// the forces, torques and histories, and so the trajectory, are bitwise those of the run that books them, on 1 and 2
// threads, with and without begun steps, at every kernel width. A frictional, rolling, walled scene of several sweep blocks
// (tests/support/scenes.hpp: the vector wall kernel and the cross-block queue run) ...
TEST(EnergyBalance, OffLeavesTheFrictionalTrajectoryBitwiseTheSame) {
  expect_same_trajectory_without_balance(frictional_walled_lattices(3, 4, 120), 10000);
}
// ... and a damped frictionless gas (translation only: no torques in the pushes).
TEST(EnergyBalance, OffLeavesTheFrictionlessTrajectoryBitwiseTheSame) {
  expect_same_trajectory_without_balance(
      gas_in_a_box({hertz("m", "m", 0.5), hertz("m", "rigid", 0.5)}, simulator(2e-6, 1e-3, 4e-3)), 5);
}

// The energy-growth check is off without the balance (nothing booked to check), and the critical-step search books
// the energies whatever the scene says (its criterion).
TEST(EnergyBalance, OffDisablesTheEnergyCheckOnly) {
  json j = gas_in_a_box({hertz("m", "m", 0.5), hertz("m", "rigid", 0.5)}, simulator(2e-6, 1e-3, 1e-3));
  j["simulator"]["energy_balance"] = false;
  Simulator s(make_scene(j));
  EXPECT_TRUE(std::isnan(s.system().initial_energy()));
  while (!s.finished()) ASSERT_FALSE(s.step());
  EXPECT_FALSE(s.check_energy());
}
